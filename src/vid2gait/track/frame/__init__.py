"""frame: the per-frame step of the tracker (predict, start, align root, search limbs, Gauss-Newton,
check, assess), the template and its references, support maps, and the compiled kernels."""

from ._gauss_newton import refine
from ._maps import SupportMaps
from ._search import limb_search, limb_support
from ._state import TrackState
from ._step import FrameFit, FrameStep

__all__ = ["FrameStep", "FrameFit", "TrackState", "SupportMaps", "refine", "limb_search", "limb_support"]
