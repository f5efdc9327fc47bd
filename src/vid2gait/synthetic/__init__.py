"""Synthetic gaits with known angles: walking/running angle generators and a stick-figure renderer.

The renderer's frames come with their ground truth (angles, root pose, keypoints), so every later stage
can be measured against it. See ``docs/conventions.md`` for the angle conventions.
"""

from __future__ import annotations

from ._figure import GEOMETRY, RADII, SEGMENT_NAMES
from ._gait import GAIT_DEFAULTS, ROOT_MOTION_COLUMNS, gait_angles, run_angles, walk_angles
from ._render import BODY_COLOURS, SCALE_PER_HEIGHT, StickVideo, render_gait, render_stick

__all__ = [
    "BODY_COLOURS",
    "GAIT_DEFAULTS",
    "GEOMETRY",
    "RADII",
    "ROOT_MOTION_COLUMNS",
    "SCALE_PER_HEIGHT",
    "SEGMENT_NAMES",
    "StickVideo",
    "gait_angles",
    "render_gait",
    "render_stick",
    "run_angles",
    "walk_angles",
]
