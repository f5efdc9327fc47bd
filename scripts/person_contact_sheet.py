"""A contact sheet of ``render_person`` clips, to look at: one row per clip, four frames across.

Rows: the CMU walk (fixtures) facing right, the same walk in place facing left with long hair, the CMU
run at a 20-degree yaw with a second person, and (when ``../shared/data/mocap`` is present) the Bandai
Namco dataset-2 walk at 640x480 shown at half size. Each frame carries its true keypoints as dots
with ``--keypoints``.

Usage: ``python scripts/person_contact_sheet.py [-o docs/figures/render_person_sheet.png] [--keypoints]``
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

_ROOT = Path(__file__).resolve().parents[1]
_CMU = _ROOT / "fixtures" / "mocap" / "cmu"
_SHARED = next(
    (p for p in (_ROOT.parent / "shared", _ROOT.parent.parent / "shared") if p.is_dir()),
    _ROOT.parent / "shared",
)
#: Tile size on the sheet (keeps the committed PNG near 1 MB).
_TILE_W, _TILE_H = 256, 192
_BANDAI_WALK = _SHARED / "data" / "mocap" / "bandai_namco" / "dataset-2" / "dataset-2_walk_normal_002.bvh"


def main(argv: list[str] | None = None) -> int:
    import cv2

    from vid2gait.synthetic.person import render_person

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--out", type=Path, default=_ROOT / "docs" / "figures" / "render_person_sheet.png")
    ap.add_argument("--keypoints", action="store_true", help="draw the true keypoints")
    args = ap.parse_args(argv)
    clips = [
        dict(motion=_CMU / "subject16" / "16_15.amc", facing="right", rng=0),
        dict(
            motion=_CMU / "subject16" / "16_15.amc",
            facing="left",
            in_place=True,
            long_hair=True,
            rng=1,
            n_frames=60,
        ),
        dict(
            motion=_CMU / "subject09" / "09_06.amc", facing="right", yaw_deg=20.0, second_person=True, rng=2
        ),
    ]
    if _BANDAI_WALK.is_file():
        clips.append(dict(motion=_BANDAI_WALK, facing="left", size=(640, 480), rng=3, n_frames=90))
    rows = []
    for options in clips:
        video = render_person(**options)
        picks = np.linspace(0, video.n_frames - 1, 4).astype(int)
        tiles = []
        for t in picks:
            frame = video.frames[t].copy()
            if args.keypoints:
                for x, y in video.keypoints[t]:
                    cv2.circle(frame, (int(round(x)), int(round(y))), 2, (0, 255, 255), -1)
            tiles.append(cv2.resize(frame, (_TILE_W, _TILE_H), interpolation=cv2.INTER_AREA))
        rows.append(np.concatenate(tiles, axis=1))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(args.out), np.concatenate(rows, axis=0))
    print(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
