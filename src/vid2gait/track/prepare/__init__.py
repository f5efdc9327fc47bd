"""prepare: part of the tracker."""
