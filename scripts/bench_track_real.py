"""The tracker on real footage against a learned reference (MediaPipe Pose), and that reference's own error.

    python scripts/bench_track_real.py [--reference-python .venv-reference/bin/python] [--clips vtest_walker]
        [--variants "base:fit.root_box_sigma=0;new:"]

Real clips have no ground truth. For each clip (a segment of ``../shared/data/video``), the person to
analyse is chosen (``vid2gait.people``), MediaPipe Pose runs on crops around that person's boxes in the
separate reference environment (``scripts/make_reference_env.sh``), and the tracker's keypoints are
compared with it (:func:`vid2gait.evaluate.keypoint_agreement`): on the person (pelvis within 0.2 of the
height), confidently wrong (reported while off), image-plane angles. The reference's own error is
measured the same way on ``render-person`` clips, whose truth is known. A firmer reference where there
is one: the walker marked by hand (``fixtures/people/vtest_walker_marks.json``: box and pelvis on 23
frames of vtest.avi 440-578, gone from view 582-619), compared by :func:`hand_agreement`; with
``--legs``, her legs marked by hand on the same frames (``fixtures/people/vtest_walker_legs.json``),
compared by :func:`vid2gait.evaluate._legmarks.leg_agreement` for the tracker and for MediaPipe (the
reference's own error on this walker). ``--save DIR``: each variant's track written there (to look at
or re-judge without tracking again). Figures: ``docs/benchmarks_real.md``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _shared_data import SHARED  # noqa: E402
from _variants import parse_variants, track_options  # noqa: E402
from vid2gait.conventions import KEYPOINT_NAMES  # noqa: E402
from vid2gait.evaluate import keypoint_agreement  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MARKS = ROOT / "fixtures" / "people" / "vtest_walker_marks.json"
LEG_MARKS = ROOT / "fixtures" / "people" / "vtest_walker_legs.json"
#: the pelvis within this share of the person's (marked) height is on the person (issue 13's measure)
ON_SHARE = 0.2
#: (name, file under data/video, first frame, end frame): the vtest.avi walker that vid2gait.people
#: chooses (a woman crossing left, frames 480-579) with some lead-in, and a stretch of the whole clip
CLIPS = (("vtest_walker", "opencv_vtest/vtest.avi", 440, 620),
         ("vtest_start", "opencv_vtest/vtest.avi", 0, 200))


def _reference(python: str, video: Path, boxes: dict[int, list[float]], n: int) -> np.ndarray | None:
    """MediaPipe keypoints (n, 15, 2) on crops around ``boxes`` (NaN where none), or None without it."""
    if not Path(python).exists():
        return None
    with tempfile.TemporaryDirectory() as tmp:
        bj, out = Path(tmp) / "boxes.json", Path(tmp) / "ref.json"
        bj.write_text(json.dumps({"boxes": {str(k): v for k, v in boxes.items()}}))
        subprocess.run([python, str(ROOT / "scripts" / "reference_mediapipe.py"), str(video), "--boxes",
                        str(bj), "-o", str(out)], check=True, capture_output=True)
        doc = json.loads(out.read_text())
    ref = np.full((n, len(KEYPOINT_NAMES), 2), np.nan)
    for f, d in doc["frames"].items():
        ref[int(f)] = [d["keypoints"][k] for k in KEYPOINT_NAMES]
    return ref


def hand_agreement(keypoints: np.ndarray, confidence: np.ndarray, first: int, marks: dict) -> dict | None:
    """The tracked pelvis against the hand marks of a clip cut from frame ``first``: on the person (within
    ``ON_SHARE`` of the marked box's height) and confidently wrong (reported, off) over the marked
    frames; reported while the person is gone (``absent_frames``). None where no marked frame is in it."""
    pelvis = KEYPOINT_NAMES.index("pelvis")
    n = len(keypoints)
    on, wrong = [], []
    for f, mark in marks["frames"].items():
        u = int(f) - first
        if mark.get("pelvis") is None or not 0 <= u < n:
            continue
        err = float(np.hypot(*(keypoints[u, pelvis] - np.asarray(mark["pelvis"]))))
        reported = bool(np.isfinite(err) and confidence[u] > 0)
        near = reported and err <= ON_SHARE * (mark["box"][3] - mark["box"][1])
        on.append(near)
        wrong.append(reported and not near)
    if not on:
        return None
    a, b = marks["absent_frames"]
    gone = np.arange(max(a - first, 0), min(b - first + 1, n))
    shown = np.isfinite(keypoints[gone, pelvis]).all(axis=1) & (confidence[gone] > 0)
    return {"frames": len(on), "on_person": round(float(np.mean(on)), 3),
            "confidently_wrong": round(float(np.mean(wrong)), 3),
            "reported_while_gone": f"{int(shown.sum())}/{len(gone)}"}


def _segment(src: Path, a: int, b: int, out: Path) -> tuple[np.ndarray, float]:
    from vid2gait.video import read_video, write_video

    v = read_video(src, max_frames=b)
    frames = np.ascontiguousarray(v.frames[a:b])
    write_video(out, frames, fps=v.fps)
    return frames, float(v.fps)


def _legs(keypoints: np.ndarray, confidence: np.ndarray, first: int, facing: str | None) -> dict | None:
    """The legs against the hand-marked legs (None without marks on the clip)."""
    from vid2gait.evaluate._legmarks import leg_agreement

    if not LEG_MARKS.exists():
        return None
    got = leg_agreement(keypoints, confidence, json.loads(LEG_MARKS.read_text()), first, facing or "left")
    return None if got is None else got.to_dict()


def real_clip(name: str, path: Path, a: int, b: int, python: str, variants: list[tuple[str, dict]],
              legs: bool = False, save: Path | None = None) -> list[dict]:
    """One row per variant: the verdict, the share reported, against MediaPipe and the hand marks (and
    the hand-marked legs with ``legs``; MediaPipe's legs against them in a row of their own)."""
    from vid2gait.people import choose_person, find_people
    from vid2gait.track import track_video
    from vid2gait.track.prepare import load_clip

    marks = json.loads(MARKS.read_text()) if MARKS.exists() else None
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        seg = Path(tmp) / f"{name}.mp4"
        frames, fps = _segment(path, a, b, seg)
        clip = load_clip(seg)  # (the tracker's own reading and person finding: the same person as it tracks)
        person = choose_person(find_people(clip.frames, fps=clip.fps))
        boxes = {int(f): [float(x) for x in person.box_at(int(f))] for f in person.frames}
        ref = _reference(python, seg, boxes, len(frames))
        if legs and ref is not None and "vtest" in str(path):
            found = np.isfinite(ref[:, KEYPOINT_NAMES.index("pelvis")]).all(axis=1).astype(float)
            rows.append({"clip": name, "variant": "MediaPipe", "legs_vs_hand": _legs(ref, found, a, "left")})
        for vname, fields in variants:
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = track_video(seg, options=track_options(fields))
            seconds = time.perf_counter() - t0
            conf = np.asarray(res.angles.confidence)
            row = {"clip": name, "variant": vname, "frames": f"{a}-{b}",
                   "chosen": res.info["person"].get("chosen"),
                   "verdict": res.info["verdict"]["status"], "reasons": res.info["verdict"]["reasons"],
                   "reported": round(float(np.mean(np.isfinite(res.angles.values).all(axis=1))), 3),
                   "root_reported": round(float(np.mean(conf > 0)), 3), "reinit": res.info["reinit"],
                   "off_person_limbs": res.info["person"].get("off_person_limbs"),
                   "seconds": round(seconds, 1)}
            if ref is not None:
                agree = keypoint_agreement(res.keypoints, conf, ref, res.angles.facing)
                row["against_mediapipe"] = agree.to_dict()
            hand = hand_agreement(res.keypoints, conf, a, marks) if marks and "vtest" in str(path) else None
            if hand is not None:
                row["against_hand_marks"] = hand
            if legs and "vtest" in str(path):
                row["legs_vs_hand"] = _legs(res.keypoints, conf, a, res.angles.facing)
                row["silhouette_check"] = res.info.get("silhouette_check")
            if save is not None:
                res.save(save / f"{name}_{vname}")
            rows.append(row)
    return rows


def reference_error(python: str) -> list[dict]:
    """MediaPipe against render-person truth (crops around the true keypoints' box)."""
    from vid2gait.synthetic.person import render_person

    rows = []
    mocap = ROOT / "fixtures" / "mocap" / "cmu"
    for name, motion, kw in (("cmu_walk_in_place", mocap / "subject16" / "16_15.amc", {"in_place": True}),
                             ("cmu_walk_across", mocap / "subject16" / "16_15.amc", {})):
        v = render_person(motion, size=(320, 240), rng=0, **kw)
        with tempfile.TemporaryDirectory() as tmp:
            seg = Path(tmp) / "clip.mp4"
            from vid2gait.video import write_video

            write_video(seg, v.frames, fps=v.truth.fps)
            kp = v.keypoints
            boxes = {i: [float(np.nanmin(k[:, 0])), float(np.nanmin(k[:, 1])), float(np.nanmax(k[:, 0])),
                         float(np.nanmax(k[:, 1]))] for i, k in enumerate(kp)}
            ref = _reference(python, seg, boxes, len(kp))
        if ref is None:
            continue
        agree = keypoint_agreement(ref, np.ones(len(ref)), kp, v.truth.facing)
        rows.append({"clip": name, "mediapipe_vs_truth": agree.to_dict()})
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference-python", default=str(ROOT / ".venv-reference" / "bin" / "python"))
    ap.add_argument("--clips", default="", help="only these clips (comma-separated names of CLIPS)")
    ap.add_argument("--variants", default="default:",
                    help="name:stage.field=value,...;name2:... (TrackOptions changes; a bare field is fit's)")
    ap.add_argument("--no-reference-error", action="store_true", help="skip MediaPipe against render-person")
    ap.add_argument("--legs", action="store_true", help="the legs against the hand-marked legs (vtest)")
    ap.add_argument("--save", type=Path, default=None, help="write each track into DIR/CLIP_VARIANT")
    args = ap.parse_args(argv)
    variants = parse_variants(args.variants)
    only = set(filter(None, args.clips.split(",")))
    video_root = SHARED / "data" / "video"
    if not video_root.is_dir():
        print("../shared/data/video is not here: nothing to measure")
        return 0
    for name, rel, a, b in CLIPS:
        if only and name not in only:
            continue
        for row in real_clip(name, video_root / rel, a, b, args.reference_python, variants, args.legs,
                             args.save):
            print(json.dumps(row), flush=True)
    if not args.no_reference_error:
        for row in reference_error(args.reference_python):
            print(json.dumps(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
