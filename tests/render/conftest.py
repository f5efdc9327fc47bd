"""A synthetic track (skeleton posed on a known walk) shared by the render tests; no tracker needed."""

from __future__ import annotations

import numpy as np
import pytest

from vid2gait.series import AngleSeries


def walk_angles(n: int, *, fps: float = 30.0, hz: float = 1.0, phase: float = 0.0) -> np.ndarray:
    """Smooth walk-like angles (radians), JOINT_NAMES order."""
    w = 2 * np.pi * hz * np.arange(n) / fps + phase
    hip_l, hip_r = np.radians(20 * np.sin(w)), np.radians(20 * np.sin(w + np.pi))
    knee_l = np.radians(np.clip(30 + 30 * np.sin(w - 1.2), 0, None))
    knee_r = np.radians(np.clip(30 + 30 * np.sin(w + np.pi - 1.2), 0, None))
    el_l, el_r = np.radians(15 + 5 * np.sin(w)), np.radians(15 + 5 * np.sin(w + np.pi))
    return np.column_stack([-0.8 * hip_l, el_l, hip_l, knee_l, -0.8 * hip_r, el_r, hip_r, knee_r])


@pytest.fixture(scope="package")
def fake_track():
    """(frames, TrackResult, truth angles): 40 frames 160x120, frames 20-22 lost, facing right."""
    from vid2gait.body import Skeleton
    from vid2gait.track import TrackResult

    n, w, h = 40, 160, 120
    sk = Skeleton()
    a = walk_angles(n)
    root = np.column_stack([np.linspace(40, 120, n), np.full(n, 58.0), np.zeros(n), np.full(n, 22.0)])
    kp = sk.pose_keypoints(a, root, facing="right")
    lost = np.zeros(n, bool)
    lost[20:23] = True
    kp[lost] = np.nan
    conf = np.where(lost, 0.0, 0.9)
    vals = a.copy()
    vals[lost] = np.nan
    troot = np.where(lost[:, None], np.nan, root)
    series = AngleSeries(vals, 30.0, confidence=conf, root=troot, facing="right")
    track = TrackResult(angles=series, keypoints=kp, residuals=np.full(n, 2.0), lost=lost, frame_size=(w, h),
                        info={"skeleton": sk.to_dict(), "yaw_deg": 0.0})
    frames = np.full((n, h, w, 3), 60, np.uint8)
    return frames, track, a
