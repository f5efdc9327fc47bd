"""The batch's distance matrix for ``index.html`` (issue 16): done videos only, files written, a
failure noted and not raised. The end-to-end run is in tests/test_pipeline.py (resume test)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from vid2gait.pipeline._distances import DISTANCES_CSV, DISTANCES_PNG, batch_distance_section

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "clips"
#: rendered clips' true angles (60-90 frames at 30 fps): two runs and four walks
CLIPS = ("run_clutter", "run_textured_side", "walk_oblique_noisy", "walk_plain_left", "walk_textured_320",
         "walk_textured_side")


def _batch(out: Path, statuses: dict[str, str]) -> list[dict]:
    """Video records as in summary.json, each done one with the clip's true angles as its angles.csv."""
    videos = []
    for name, status in statuses.items():
        rec = {"name": name, "status": status}
        if status != "failed":
            (out / name).mkdir(parents=True)
            shutil.copy(FIXTURES / name / "angles.csv", out / name / "angles.csv")
            rec["output"] = name
        videos.append(rec)
    return videos


def _read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    rows = [line.split(",") for line in path.read_text().splitlines()]
    return [r[0] for r in rows[1:]], np.array([[float(x) for x in r[1:]] for r in rows[1:]])


def test_done_and_suspect_videos_compared_failed_left_out(tmp_path):
    statuses = {n: ("suspect" if n == "walk_plain_left" else "ok") for n in CLIPS}
    videos = _batch(tmp_path, statuses) + [{"name": "broken", "status": "failed", "reason": "no frames"}]
    frag = batch_distance_section(tmp_path, videos)
    assert (tmp_path / DISTANCES_PNG).stat().st_size > 1000
    names, d = _read_csv(tmp_path / DISTANCES_CSV)
    assert names == list(CLIPS)  # the suspect one included, the failed one not
    assert f'src="{DISTANCES_PNG}"' in frag and f'href="{DISTANCES_CSV}"' in frag and "broken" not in frag
    np.testing.assert_allclose(d, d.T, atol=1e-5)
    assert np.all(np.diag(d) < 1e-3) and np.all(d[~np.eye(len(d), dtype=bool)] > 0.1)
    # on the true angles every walk's nearest gait is a walk and every run's a run (measured 6/6;
    # the nearest other gait is 0.7-0.9 times as far as the nearest of the other gait)
    np.fill_diagonal(d, np.inf)
    gait = np.array([n.split("_")[0] for n in names])
    assert np.all(gait[np.argmin(d, axis=1)] == gait)


def test_one_done_video_has_no_matrix_and_stale_files_go(tmp_path):
    (tmp_path / DISTANCES_PNG).write_bytes(b"an earlier batch's")
    (tmp_path / DISTANCES_CSV).write_text("name\n")
    videos = _batch(tmp_path, {"walk_plain_left": "ok"}) + [{"name": "x", "status": "failed"}]
    assert batch_distance_section(tmp_path, videos) == ""
    assert not (tmp_path / DISTANCES_PNG).exists() and not (tmp_path / DISTANCES_CSV).exists()


def test_a_failure_is_noted_not_raised(tmp_path, caplog):
    videos = _batch(tmp_path, {"walk_plain_left": "ok", "run_clutter": "ok"})
    lines = (tmp_path / "run_clutter" / "angles.csv").read_text().splitlines()
    (tmp_path / "run_clutter" / "angles.csv").write_text("\n".join(lines[:4]) + "\n")  # 3 frames
    frag = batch_distance_section(tmp_path, videos)
    assert "not computed" in frag and "run_clutter" in frag
    assert "could not be made" in caplog.text
    assert not (tmp_path / DISTANCES_CSV).exists()
