"""A learned reference for real footage: MediaPipe Pose keypoints per frame, in vid2gait's 15 keypoints.

Runs in the separate environment of ``scripts/make_reference_env.sh`` (MediaPipe is never a dependency of
vid2gait; this script imports only MediaPipe, OpenCV and NumPy). Real clips have no ground truth; this
detector is one reference, and its own error is stated where it is used (``docs/benchmarks_real.md``).

    .venv-reference/bin/python scripts/reference_mediapipe.py VIDEO -o ref.json [--boxes people.json]

With ``--boxes`` (a JSON ``{"boxes": {frame: [x0, y0, x1, y1]}}`` in input pixels, e.g. a person track
of ``vid2gait people``), each frame is cropped around that person's box (a margin of
``CROP_MARGIN`` of its height) and enlarged so the person is ``CROP_HEIGHT_PX`` tall: MediaPipe finds small
people (60-110 px in ``vtest.avi``) only in such crops. Output: ``{"source", "fps", "frames": {frame:
{"keypoints": {name: [x, y]}, "visibility": {name: v}}}}`` in input pixels; frames where MediaPipe found
nobody are absent.
"""

from __future__ import annotations

import argparse
import json
import sys

import cv2
import numpy as np

#: vid2gait's keypoints from MediaPipe Pose's 33 landmarks (pairs are averaged): nose for the head,
#: shoulder and hip midpoints for neck and pelvis
_LANDMARKS = {
    "head": (0,), "neck": (11, 12), "pelvis": (23, 24),
    "left_shoulder": (11,), "left_elbow": (13,), "left_wrist": (15,),
    "left_hip": (23,), "left_knee": (25,), "left_ankle": (27,),
    "right_shoulder": (12,), "right_elbow": (14,), "right_wrist": (16,),
    "right_hip": (24,), "right_knee": (26,), "right_ankle": (28,),
}
#: margin around a person's box, a share of its height (MediaPipe wants the whole body with some room)
CROP_MARGIN = 0.25
#: the person's height in an enlarged crop (MediaPipe's input is 256 px; smaller people lose limbs)
CROP_HEIGHT_PX = 360.0


def _crop(frame: np.ndarray, box) -> tuple[np.ndarray, float, float, float]:
    """The crop around ``box`` scaled so the person is CROP_HEIGHT_PX tall; its origin and scale."""
    x0, y0, x1, y1 = box
    h = max(y1 - y0, 8.0)
    m = CROP_MARGIN * h
    cx = 0.5 * (x0 + x1)
    half = 0.5 * (h + 2 * m)  # a square crop: MediaPipe's ROI is square
    a, b = int(max(cx - half, 0)), int(max(y0 - m, 0))
    c, d = int(min(cx + half, frame.shape[1])), int(min(y1 + m, frame.shape[0]))
    scale = CROP_HEIGHT_PX / h
    crop = cv2.resize(frame[b:d, a:c], None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
    return crop, float(a), float(b), scale


def _detect(pose, image: np.ndarray, ox: float, oy: float, scale: float) -> dict | None:
    res = pose.process(cv2.cvtColor(image, cv2.COLOR_BGR2RGB))
    if res.pose_landmarks is None:
        return None
    h, w = image.shape[:2]
    lm = res.pose_landmarks.landmark
    kps, vis = {}, {}
    for name, ids in _LANDMARKS.items():
        x = np.mean([lm[i].x for i in ids]) * w / scale + ox
        y = np.mean([lm[i].y for i in ids]) * h / scale + oy
        kps[name] = [round(float(x), 2), round(float(y), 2)]
        vis[name] = round(float(min(lm[i].visibility for i in ids)), 3)
    return {"keypoints": kps, "visibility": vis}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("video")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--boxes", help="JSON with per-frame person boxes to crop around")
    ap.add_argument("--every", type=int, default=1, help="every Nth frame")
    args = ap.parse_args(argv)
    import mediapipe as mp

    boxes = {}
    if args.boxes:
        with open(args.boxes) as fh:
            boxes = {int(k): v for k, v in json.load(fh)["boxes"].items()}
    cap = cv2.VideoCapture(args.video)
    if not cap.isOpened():
        print(f"error: cannot open {args.video}", file=sys.stderr)
        return 1
    fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
    out: dict = {"source": args.video, "fps": fps, "detector": "mediapipe-pose complexity 1", "frames": {}}
    with mp.solutions.pose.Pose(static_image_mode=True, model_complexity=1) as pose:
        i = 0
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            if i % args.every == 0 and (not boxes or i in boxes):
                if boxes:
                    image, ox, oy, s = _crop(frame, boxes[i])
                else:
                    image, ox, oy, s = frame, 0.0, 0.0, 1.0
                found = _detect(pose, image, ox, oy, s)
                if found is not None:
                    out["frames"][str(i)] = found
            i += 1
    with open(args.output, "w") as fh:
        json.dump(out, fh)
    print(f"{len(out['frames'])} of {i} frames with a person -> {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
