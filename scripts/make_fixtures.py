"""Write the tiny synthetic clips of ``fixtures/clips/`` deterministically.

Each clip is a folder with the video (``frames/`` of PNGs, lossless, or ``video.mp4``), ``angles.csv``
(the true angles and root pose), ``keypoints.json`` (frame 0) and ``render.json`` (the options used).
Run from the repository root::

    .venv/bin/python scripts/make_fixtures.py [--out fixtures/clips]

Running it again rewrites byte-identical files.
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

from vid2gait._files import atomic_write_text
from vid2gait.synthetic import render_gait

#: name -> (frame_folder, options of render_gait)
CLIPS: dict[str, tuple[bool, dict]] = {
    "walk_textured_side": (True, {"gait": "walk", "n_frames": 60, "rng": 101, "size": (160, 120)}),
    "walk_plain_left": (
        True,
        {"gait": "walk", "n_frames": 60, "rng": 102, "size": (160, 120), "facing": "left",
         "texture": "plain"},
    ),
    "run_clutter": (
        False,
        {"gait": "run", "n_frames": 60, "rng": 103, "size": (160, 120), "background": "clutter"},
    ),
    "run_textured_side": (True, {"gait": "run", "n_frames": 60, "rng": 105, "size": (160, 120)}),
    "walk_textured_320": (False, {"gait": "walk", "n_frames": 90, "rng": 106, "size": (320, 240)}),
    "walk_oblique_noisy": (
        False,
        {"gait": "walk", "n_frames": 60, "rng": 104, "size": (160, 120), "yaw_deg": 30.0,
         "background": "texture", "noise_sigma": 3.0, "blur_sigma": 0.7},
    ),
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="fixtures/clips", help="output folder (default fixtures/clips)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    log = logging.getLogger("make_fixtures")
    out = Path(args.out)
    for name, (frame_folder, options) in CLIPS.items():
        video = render_gait(**options)
        folder = video.save(out / name, frame_folder=frame_folder)
        doc = {"function": "vid2gait.synthetic.render_gait", "frame_folder": frame_folder,
               "options": {k: list(v) if isinstance(v, tuple) else v for k, v in options.items()}}
        atomic_write_text(folder / "render.json", json.dumps(doc, indent=1, sort_keys=True) + "\n")
        size = sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())
        log.info("%s: %d frames, %.0f kB", folder, video.n_frames, size / 1e3)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
