"""Crops for marking a person by hand: each frame's region around a person's box, zoomed, with a grid.

    python scripts/mark_walker_crops.py VIDEO BOXES.json FRAMES OUT.png [--zoom 5] [--first 0]

``BOXES.json``: ``{"boxes": {frame: [x0, y0, x1, y1]}}`` (e.g. a ``vid2gait people -o`` track's boxes);
``FRAMES``: comma-separated frames of VIDEO. Each tile is 70x120 input px around the box's centre,
zoomed ``--zoom`` times, with lines every 5 px (every 10 px brighter, labelled in input px) and its
origin written at the bottom: a point at tile pixel (sx, sy) is input pixel (x0 + sx / zoom,
y0 + sy / zoom). Made for ``fixtures/people/vtest_walker_marks.json`` (zoom 5; the repeat marks: 4).
"""

from __future__ import annotations

import argparse
import json

import cv2
import numpy as np

#: the tile's size in input px (a 60-110 px person with room around)
TILE_W, TILE_H = 70, 120


def tile(frame: np.ndarray, box: list[float], zoom: int) -> tuple[np.ndarray, tuple[int, int]]:
    """One zoomed, gridded tile around ``box``, and its origin (input px)."""
    cx, cy = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
    x0, y0 = max(int(cx - TILE_W / 2) // 10 * 10, 0), max(int(cy - TILE_H / 2) // 10 * 10, 0)
    crop = frame[y0:y0 + TILE_H, x0:x0 + TILE_W]
    img = cv2.resize(crop, (crop.shape[1] * zoom, crop.shape[0] * zoom), interpolation=cv2.INTER_CUBIC)
    for x in range(x0, x0 + TILE_W + 1, 5):
        colour = (0, 255, 255) if x % 10 == 0 else (120, 120, 120)
        cv2.line(img, ((x - x0) * zoom, 0), ((x - x0) * zoom, img.shape[0]), colour, 1)
        if x % 10 == 0:
            cv2.putText(img, str(x), ((x - x0) * zoom + 1, 10), cv2.FONT_HERSHEY_SIMPLEX, 0.3, colour, 1)
    for y in range(y0, y0 + TILE_H + 1, 5):
        colour = (0, 255, 255) if y % 10 == 0 else (120, 120, 120)
        cv2.line(img, (0, (y - y0) * zoom), (img.shape[1], (y - y0) * zoom), colour, 1)
        if y % 10 == 0:
            cv2.putText(img, str(y), (1, (y - y0) * zoom - 2), cv2.FONT_HERSHEY_SIMPLEX, 0.3, colour, 1)
    out = np.zeros((TILE_H * zoom, TILE_W * zoom, 3), np.uint8)
    out[:img.shape[0], :img.shape[1]] = img
    return out, (x0, y0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("video")
    ap.add_argument("boxes")
    ap.add_argument("frames")
    ap.add_argument("out")
    ap.add_argument("--zoom", type=int, default=5)
    args = ap.parse_args(argv)
    from vid2gait.video import read_video

    wanted = [int(f) for f in args.frames.split(",")]
    video = read_video(args.video, max_frames=max(wanted) + 1)
    boxes = json.loads(open(args.boxes).read())["boxes"]
    tiles = []
    for f in wanted:
        img, (x0, y0) = tile(video.frames[f], boxes[str(f)], args.zoom)
        cv2.putText(img, f"f{f} x0={x0} y0={y0}", (5, img.shape[0] - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.55,
                    (0, 0, 255), 2)
        tiles.append(img)
    cv2.imwrite(args.out, np.hstack(tiles))
    print(f"{len(tiles)} tiles -> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
