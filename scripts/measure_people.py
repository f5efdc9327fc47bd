"""Measures of person finding for docs/people.md: rendered two-person scenes against their truth, and
vtest.avi against boxes marked by hand (``fixtures/people/vtest_boxes.json``).

Usage: ``python scripts/measure_people.py [--seeds N] [--video PATH]`` (the video defaults to
``../shared/data/video/opencv_vtest/vtest.avi``; its part is skipped when the file is absent).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: The shared data beside the checkout (``../shared``), or the project's shared folder from a worktree.
_SHARED = next((p for p in (ROOT.parent / "shared", Path("/work/shared")) if p.is_dir()),
               ROOT.parent / "shared")
VTEST = _SHARED / "data" / "video" / "opencv_vtest" / "vtest.avi"
REFERENCE = ROOT / "fixtures" / "people" / "vtest_boxes.json"
#: IoU at which a track's box matches a reference box (the usual detection criterion, and a looser one
#: for people 20-35 px wide, where the 3 px marking error alone costs up to 0.25 IoU).
MATCH_IOU = (0.5, 0.3)
#: A chosen track's box is "on the person" when its centre and height are within this share of the
#: reference height (docs/people.md).
ON_PERSON = 0.2


def box_iou(a: np.ndarray, b: np.ndarray) -> float:
    ix = min(a[2], b[2]) - max(a[0], b[0])
    iy = min(a[3], b[3]) - max(a[1], b[1])
    if ix <= 0 or iy <= 0:
        return 0.0
    inter = ix * iy
    return float(inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter))


def on_person(est: np.ndarray, ref: np.ndarray) -> bool:
    """Centre and height of ``est`` within ``ON_PERSON`` of the reference's height."""
    h = ref[3] - ref[1]
    dc = np.hypot((est[0] + est[2] - ref[0] - ref[2]) / 2, (est[1] + est[3] - ref[1] - ref[3]) / 2)
    return bool(dc <= ON_PERSON * h and abs((est[3] - est[1]) - h) <= ON_PERSON * h)


def scenes(n_seeds: int) -> None:
    from vid2gait.people import choose_person, find_people, render_people_scene

    print("rendered scenes (320x240, 30 fps, 90 frames): walker chosen, box IoU with truth, stride")
    print(f"{'scene':>12} {'seed':>4} {'tracks':>6} {'walker?':>7} {'IoU med':>7} {'>=0.7':>6} {'min':>5} "
          f"{'on':>5} {'stride':>6} {'truth':>6}")
    for kind in ("alone", "treading", "swaying", "far_walker"):
        for seed in range(n_seeds):
            sc = render_people_scene(kind, rng=seed)
            people = find_people(sc.frames, fps=sc.fps)
            c = choose_person(people)
            est = np.full((len(sc.frames), 4), np.nan)
            est[c.frames] = c.boxes
            iou = np.array([box_iou(e, t) if np.isfinite(e).all() else 0.0
                            for e, t in zip(est, sc.boxes[0])])
            on = np.mean([np.isfinite(e).all() and on_person(e, t) for e, t in zip(est, sc.boxes[0])])
            right = bool(np.median(iou) > 0.5)
            print(f"{kind:>12} {seed:>4} {len(people):>6} {'yes' if right else 'NO':>7} "
                  f"{np.median(iou):>7.2f} {np.mean(iou >= 0.7):>6.2f} {iou.min():>5.2f} {on:>5.2f} "
                  f"{c.stride_hz:>6.2f} {sc.stride_hz[0]:>6.2f}")


def vtest(video: Path) -> None:
    from vid2gait.people import choose_person, find_people

    ref = json.loads(REFERENCE.read_text())
    people = find_people(video)
    print(f"\nvtest.avi: {len(people)} person tracks, {sum(t.is_walker for t in people.tracks)} walkers")
    for thr in MATCH_IOU:
        hits = total = kept = boxes = 0
        for frame, persons in ref["frames"].items():
            f = int(frame)
            est = [t.box_at(f) for t in people.tracks if t.box_at(f) is not None]
            refs = [np.array(p["box"], float) for p in persons]
            whole = [r for r, p in zip(refs, persons) if not p.get("cut")]
            total += len(whole)
            hits += sum(any(box_iou(e, r) >= thr for e in est) for r in whole)
            boxes += len(est)
            kept += sum(any(box_iou(e, r) >= thr for r in refs) for e in est)
        print(f"  IoU >= {thr}: recall {hits}/{total} = {hits / max(total, 1):.2f} of the people in full "
              f"view, precision {kept}/{boxes} = {kept / max(boxes, 1):.2f} of the track boxes")
    chosen = choose_person(people)
    print(f"  chosen: person {chosen.index}, frames {chosen.frames[0]}-{chosen.frames[-1]}, "
          f"{chosen.mean_height:.0f} px, facing {chosen.facing}, stride {chosen.stride_hz:.2f} Hz")
    walker = ref.get("walker")
    if walker:
        marks = {int(k): np.array(v, float) for k, v in walker["boxes"].items()}
        on = [chosen.box_at(f) is not None and on_person(chosen.box_at(f), b) for f, b in marks.items()]
        print(f"  chosen track on the reference walker ({walker['note']}): {sum(on)}/{len(on)} marked frames "
              f"within {ON_PERSON} of the height")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--video", type=Path, default=VTEST)
    ap.add_argument("--no-scenes", action="store_true")
    args = ap.parse_args(argv)
    if not args.no_scenes:
        scenes(args.seeds)
    if args.video.exists():
        vtest(args.video)
    else:
        print(f"\n{args.video} not found: the real-footage part is skipped")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
