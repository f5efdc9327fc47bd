"""init: part of the tracker."""
