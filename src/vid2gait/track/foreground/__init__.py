"""foreground: the background model of a clip and its foreground silhouettes at the working size."""

from ._silhouettes import Silhouettes, working_colour

__all__ = ["Silhouettes", "working_colour"]
