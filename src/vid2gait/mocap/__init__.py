"""Motion capture import (BVH, ASF/AMC) to :class:`~vid2gait.series.AngleSeries`, and BVH export.

The importers measure the eight sagittal flexion angles of ``vid2gait.conventions.JOINT_NAMES``
geometrically from forward kinematics (``docs/conventions.md``), so BVH and ASF/AMC versions of the same
take agree whatever their rest poses, Euler orders and joint names. Tracked keypoints are exported as
a CSV and as TRC markers (``_markers``).
"""

from __future__ import annotations

from ._export import DEFAULT_PROPORTIONS, write_bvh
from ._markers import write_keypoints_csv, write_track_keypoints, write_trc
from ._points import MOCAP_POINT_NAMES, MocapPoints, read_mocap_points
from ._read import load_mocap, read_asf_amc, read_bvh

__all__ = [
    "read_bvh", "read_asf_amc", "load_mocap", "write_bvh", "DEFAULT_PROPORTIONS",
    "read_mocap_points", "MocapPoints", "MOCAP_POINT_NAMES",
    "write_keypoints_csv", "write_trc", "write_track_keypoints",
]
