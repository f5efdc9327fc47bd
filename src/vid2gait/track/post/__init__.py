"""post: part of the tracker."""
