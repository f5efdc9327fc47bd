"""Crops for marking a person by hand: each frame's region around a person's box, zoomed, with a grid.

    python scripts/mark_walker_crops.py VIDEO BOXES.json FRAMES OUT.png [--zoom 5] [--first 0]

``BOXES.json``: ``{"boxes": {frame: [x0, y0, x1, y1]}}`` (e.g. a ``vid2gait people -o`` track's boxes)
or a marks file ``{"frames": {frame: {"box": [...]}}}``; ``FRAMES``: comma-separated frames of VIDEO.
Each tile is ``--size`` input px (70x120) around the box's centre (``--centre legs``: the lower body,
between the box's middle and its bottom), moved by ``--shift``, zoomed ``--zoom`` times, with lines
every 5 px (every 10 px brighter, labelled in input px) and its origin written at the bottom: a point
at tile pixel (sx, sy) is input pixel (x0 + sx / zoom, y0 + sy / zoom). Made for
``fixtures/people/vtest_walker_marks.json`` (zoom 5; the repeat marks: 4) and
``fixtures/people/vtest_walker_legs.json`` (``--centre legs --size 50x60 --zoom 8``; the repeat marks:
``--zoom 6 --shift 7,-3``). ``--strip``: FRAMES is a range ``A-B`` of consecutive frames, every tile
cut at frame A's box (one origin, so that a planted foot stays put from row to row) and stacked
top to bottom: to follow which leg is which between marked frames.
"""

from __future__ import annotations

import argparse
import json

import cv2
import numpy as np

#: the tile's size in input px (a 60-110 px person with room around)
TILE_W, TILE_H = 70, 120
#: a black strip under each tile for its label (so that the label hides no part of the body)
FOOTER = 24


def tile(frame: np.ndarray, box: list[float], zoom: int, size: tuple[int, int] = (TILE_W, TILE_H),
         legs: bool = False, shift: tuple[int, int] = (0, 0)) -> tuple[np.ndarray, tuple[int, int]]:
    """One zoomed, gridded tile around ``box`` (its lower body with ``legs``), and its origin (input px)."""
    tw, th = size
    cx, cy = (box[0] + box[2]) / 2, ((box[1] + 4 * box[3]) / 5 if legs else (box[1] + box[3]) / 2)
    x0 = max(int(cx - tw / 2) // 10 * 10 + shift[0], 0)
    y0 = max(int(cy - th / 2) // 10 * 10 + shift[1], 0)
    crop = frame[y0:y0 + th, x0:x0 + tw]
    img = cv2.resize(crop, (crop.shape[1] * zoom, crop.shape[0] * zoom), interpolation=cv2.INTER_CUBIC)
    for x in range((x0 + 4) // 5 * 5, x0 + tw + 1, 5):
        colour = (0, 255, 255) if x % 10 == 0 else (120, 120, 120)
        cv2.line(img, ((x - x0) * zoom, 0), ((x - x0) * zoom, img.shape[0]), colour, 1)
        if x % 10 == 0:
            cv2.putText(img, str(x), ((x - x0) * zoom + 1, 10), cv2.FONT_HERSHEY_SIMPLEX, 0.3, colour, 1)
    for y in range((y0 + 4) // 5 * 5, y0 + th + 1, 5):
        colour = (0, 255, 255) if y % 10 == 0 else (120, 120, 120)
        cv2.line(img, (0, (y - y0) * zoom), (img.shape[1], (y - y0) * zoom), colour, 1)
        if y % 10 == 0:
            cv2.putText(img, str(y), (1, (y - y0) * zoom - 2), cv2.FONT_HERSHEY_SIMPLEX, 0.3, colour, 1)
    out = np.zeros((th * zoom + FOOTER, tw * zoom, 3), np.uint8)
    out[:img.shape[0], :img.shape[1]] = img
    return out, (x0, y0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("video")
    ap.add_argument("boxes")
    ap.add_argument("frames")
    ap.add_argument("out")
    ap.add_argument("--zoom", type=int, default=5)
    ap.add_argument("--size", default=f"{TILE_W}x{TILE_H}", help="tile WxH in input px")
    ap.add_argument("--centre", choices=("box", "legs"), default="box", help="the box's centre or its legs")
    ap.add_argument("--shift", default="0,0", help="dx,dy: the tile's origin moved (another origin)")
    ap.add_argument("--strip", action="store_true", help="FRAMES = A-B, one origin (frame A's), stacked")
    args = ap.parse_args(argv)
    size = tuple(int(v) for v in args.size.split("x"))
    shift = tuple(int(v) for v in args.shift.split(","))
    from vid2gait.video import read_video

    if args.strip:
        a, b = (int(v) for v in args.frames.split("-"))
        wanted = list(range(a, b + 1))
    else:
        wanted = [int(f) for f in args.frames.split(",")]
    video = read_video(args.video, max_frames=max(wanted) + 1)
    doc = json.loads(open(args.boxes).read())
    boxes = doc.get("boxes") or {f: m["box"] for f, m in doc["frames"].items() if m.get("box")}
    tiles = []
    for f in wanted:
        box = boxes[str(wanted[0] if args.strip else f)]
        img, (x0, y0) = tile(video.frames[f], box, args.zoom, size, args.centre == "legs", shift)
        cv2.putText(img, f"f{f} x0={x0} y0={y0}", (5, img.shape[0] - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.55,
                    (0, 0, 255), 2)
        tiles.append(img)
    cv2.imwrite(args.out, np.vstack(tiles) if args.strip else np.hstack(tiles))
    print(f"{len(tiles)} tiles -> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
