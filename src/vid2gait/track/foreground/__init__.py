"""foreground: part of the tracker."""
