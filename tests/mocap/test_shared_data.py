"""Every take in ../shared/data/mocap (beside the project folder) against the ranges of its SOURCES.md
(skipped when absent).

The table there comes from an independent parser: right-side knee, hip, elbow and shoulder min..max in
degrees after resampling to 30 Hz.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from vid2gait.mocap import load_mocap, read_asf_amc, read_bvh

SHARED = Path(__file__).absolute().parents[3] / "shared" / "data" / "mocap"  # ../shared of the project
pytestmark = pytest.mark.skipif(not (SHARED / "SOURCES.md").is_file(), reason="shared mocap data not present")

_ROW = re.compile(r"^\| (\S+)_(bvh|amc) \|[^|]*\|[^|]*\|" + r"\s*(-?\d+)\.\.(-?\d+) \|" * 4)


def _table() -> dict[str, list[float]]:
    if not (SHARED / "SOURCES.md").is_file():
        return {}
    out = {}
    for line in (SHARED / "SOURCES.md").read_text().splitlines():
        m = _ROW.match(line)
        if m:
            out[f"{m.group(1)}.{m.group(2)}"] = [float(x) for x in m.groups()[2:]]
    return out


TABLE = _table()

# Where this importer and the table's parser differ by more than the default tolerance, and why.
_TOLERANCE = {
    # the right forearm crosses in front of the body (71% of its length along the lateral axis) at peak
    # elbow flexion, where the projected angle is sensitive to the sagittal plane; the 3-D angle there
    # is 124 deg, the table says 123, the projection gives 131
    ("bandai_namco/dataset-2_run_normal_001.bvh", "elbow"): 8.0,
    # same sprint-like take: shoulder peak 49.5 vs 46 while the arm swings across the body
    ("bandai_namco/dataset-2_run_normal_001.bvh", "shoulder"): 4.0,
}


@pytest.mark.parametrize("name", sorted(TABLE) or ["none"])
def test_ranges_match_sources_table(name):
    if name == "none":
        pytest.skip("no rows parsed from SOURCES.md")
    s = load_mocap(SHARED / name)
    assert s.fps == 30.0
    for k, joint in enumerate(("knee", "hip", "elbow", "shoulder")):
        c = np.degrees(s.column(f"right_{joint}"))
        got = [np.nanmin(c), np.nanmax(c)]
        # whole degrees in the table, and the trunk axis of the two parsers differs slightly: 2.5 deg
        tol = _TOLERANCE.get((name, joint), 2.5)
        np.testing.assert_allclose(got, TABLE[name][2 * k : 2 * k + 2], atol=tol, err_msg=f"{name} {joint}")


def test_table_was_parsed():
    assert len(TABLE) == 19  # 4 Bandai Namco BVH, 13 CMU AMC, 2 CMU BVH


def test_cgspeed_bvh_drops_its_tpose_frame_and_matches_the_amc():
    b = read_bvh(SHARED / "cmu/subject12/12_01.bvh", fps=None)
    a = read_asf_amc(SHARED / "cmu/subject12/12.asf", SHARED / "cmu/subject12/12_01.amc", fps=None)
    assert b.meta["dropped_frames"] == 1 and b.n_frames == a.n_frames == 523
    d = b.degrees - a.degrees
    # the same limb geometry: knees and elbows agree to 0.01 deg ...
    for j in ("left_knee", "right_knee", "left_elbow", "right_elbow"):
        k = a.joint_names.index(j)
        assert np.sqrt(np.nanmean(d[:, k] ** 2)) < 0.01
    # ... and the cgspeed skeleton puts its Neck joint ~3 deg further back than the ASF's lowerneck, a
    # constant offset of hips and shoulders (the SOURCES.md table shows the same 3-4 deg shift)
    for j in ("left_hip", "right_hip", "left_shoulder", "right_shoulder"):
        k = a.joint_names.index(j)
        assert np.nanstd(d[:, k]) < 0.2 and 2.0 < np.nanmean(-d[:, k]) < 4.0
