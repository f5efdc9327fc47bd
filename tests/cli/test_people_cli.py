"""``vid2gait people VIDEO``: the table, the chosen mark, the JSON and contact sheet, exit codes."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from vid2gait.cli import main

CLIP = Path(__file__).resolve().parents[2] / "fixtures" / "people" / "vtest_walker.mp4"


def test_people_command_lists_and_marks_the_walker(tmp_path, capsys):
    out, png = tmp_path / "people.json", tmp_path / "people.png"
    assert main(["people", str(CLIP), "-o", str(out), "--overlay", str(png)]) == 0
    table = capsys.readouterr().out
    data = json.loads(out.read_text())
    chosen = data["chosen"]
    marked = [line for line in table.splitlines() if line.startswith("*")]
    assert len(marked) == 1 and marked[0].split()[1] == str(chosen)
    assert f"chosen: person {chosen} (--person walker), facing left" in table
    assert data["people"][chosen]["is_walker"] and png.stat().st_size > 10_000


def test_people_command_with_index_and_bad_specs(tmp_path, capsys, caplog):
    assert main(["people", str(CLIP), "--person", "0"]) == 0
    assert "chosen: person 0 (--person 0)" in capsys.readouterr().out
    with caplog.at_level(logging.ERROR):
        assert main(["people", str(CLIP), "--person", "99"]) == 1
    assert "person index 99 names no person" in caplog.text
    with caplog.at_level(logging.ERROR):
        assert main(["people", str(CLIP), "--person", "5,5@0"]) == 1
    assert "no person's box contains the point (5, 5) at frame 0" in caplog.text


def test_people_command_on_an_empty_scene(tmp_path, caplog):
    from vid2gait.video import write_video

    rng = np.random.default_rng(0)
    frames = np.clip(110 + rng.normal(0, 2, (30, 96, 128, 3)), 0, 255).astype(np.uint8)
    clip = write_video(tmp_path / "empty", frames, fps=10.0, frame_folder=True)
    out = tmp_path / "p.json"
    with caplog.at_level(logging.ERROR):
        assert main(["people", str(clip), "-o", str(out)]) == 1
    assert "no person found in the clip" in caplog.text
    assert json.loads(out.read_text())["people"] == []  # the (empty) result is still written
