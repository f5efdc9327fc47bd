"""vid2gait: video of a walking or running person to a gait model, and new gaits from the model.

``import vid2gait`` stays light: subpackages (``track``, ``models``, ``render`` ...) load their heavy
dependencies only when they are imported.
"""

from __future__ import annotations

from .conventions import JOINT_NAMES, KEYPOINT_NAMES
from .errors import Vid2GaitError
from .keypoints import Keypoints, read_keypoints
from .series import AngleSeries

__version__ = "0.1.0"

__all__ = ["AngleSeries", "Keypoints", "read_keypoints", "JOINT_NAMES", "KEYPOINT_NAMES", "Vid2GaitError",
           "__version__"]
