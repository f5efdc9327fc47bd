"""frame: part of the tracker."""
