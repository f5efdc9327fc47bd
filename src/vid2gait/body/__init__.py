"""Body model: se(3) twists, the kinematic chain, the scaled orthographic camera and the gait skeleton.

Conventions: ``docs/conventions.md`` (twists translation first; body x forward, y up, z right).
"""

from __future__ import annotations

from ._chain import ROOT_JACOBIAN_COLUMNS, Camera, KinematicChain, revolute_twist
from ._skeleton import ANKLE_NAMES, DEFAULT_GEOMETRY, SEGMENT_NAMES, Pose, Skeleton, root_rotation
from ._support import render_support
from ._twist import adjoint, exp, hat, log, skew, vee

__all__ = [
    "hat", "vee", "exp", "log", "adjoint", "skew",
    "KinematicChain", "Camera", "revolute_twist", "ROOT_JACOBIAN_COLUMNS",
    "Skeleton", "Pose", "root_rotation", "DEFAULT_GEOMETRY", "SEGMENT_NAMES", "ANKLE_NAMES",
    "render_support",
]
