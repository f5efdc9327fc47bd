"""Why the person's box as a root measurement loses render-person walkers from automatic initialisation.

Per ``bench_reliability.py`` clip (CMU 16_15, 320x240, seeds, with and without a second person),
tracked from automatic initialisation with the box on (and, for reference, off): each run's start (frame,
its pelvis's error against the renderer's true pelvis), the pelvis's offset in the box learnt at the
first run's start against the true offset there, the box measurement's error against the true pelvis
through the clip (split into the offset's error and the box's swing), and the first frame the tracked
pelvis leaves the person (beyond 0.2 heights). All errors in the person's (true) heights. Nothing is
asserted; figures go to ``docs/benchmarks_real.md``.

Usage: ``python scripts/diag_rootauto.py [--frames 90] [--seeds 0,1,2] [--second 0,1]
[--variants "box:root_box_sigma=0.04"]``
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np

from _variants import parse_variants, track_options

_ROOT = Path(__file__).resolve().parents[1]
_WALK = _ROOT / "fixtures" / "mocap" / "cmu" / "subject16" / "16_15.amc"
_PELVIS = 2  # KEYPOINT_NAMES index
_ON_PERSON = 0.2  # of the person's height (issue 13's measure)


class Recorder:
    """Wraps ``box_root`` so that every run's starts and measurements are kept (clip frames)."""

    def __init__(self) -> None:
        self.starts: list[dict] = []
        self.measures: dict[int, np.ndarray] = {}
        self.boxes: dict[int, np.ndarray] = {}
        self.offsets: list[tuple[int, np.ndarray, float, np.ndarray]] = []

    def wrap(self, box_root):
        rec = self

        def wrapped(opts, person, factor, first=0, step=1, silhouettes=None):
            br = box_root(opts, person, factor, first, step, silhouettes)
            if br is None:
                return None
            start, at = br.start, br.at

            def start_w(frame, pose):
                before = None if br._offset is None else br._offset.copy()
                start(frame, pose)
                clip = first + step * frame
                rec.starts.append({"frame": clip, "pelvis": np.asarray(pose.position) / factor,
                                   "measuring": br._measuring, "direction": step})
                if br._offset is not None and (before is None or not np.array_equal(before, br._offset)):
                    seen = br.box_at(frame)
                    h = float(seen[0][3] - seen[0][1]) * factor
                    centre = br._centre(frame, seen[0]) / factor
                    rec.offsets.append((clip, br._offset.copy(), h / factor, centre))

            def at_w(frame):
                m = at(frame)
                if m is not None:
                    rec.measures[first + step * frame] = np.asarray(m.position) / factor
                    rec.boxes[first + step * frame] = np.asarray(br.box_at(frame)[0], dtype=float)
                return m

            br.start, br.at = start_w, at_w
            br.box_centre = lambda frame, box: br._centre(frame, box)
            return br

        return wrapped


def measure(video, fields: dict) -> dict:
    """Track ``video`` from automatic initialisation with ``fields`` and diagnose it (module docstring)."""
    import vid2gait.track._tracker as tracker_mod
    import vid2gait.track.run._person as person_mod
    from vid2gait.track import track_video

    rec = Recorder()
    saved = tracker_mod.box_root, person_mod.box_root
    tracker_mod.box_root, person_mod.box_root = rec.wrap(saved[0]), rec.wrap(saved[1])
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = track_video(video.frames, init=None, fps=video.fps, options=track_options(fields))
    finally:
        tracker_mod.box_root, person_mod.box_root = saved
    truth = video.keypoints[:, _PELVIS]
    height = np.ptp(video.keypoints[:, :, 1], axis=1)
    off = np.linalg.norm(res.keypoints[:, _PELVIS] - truth, axis=1) / height
    first = min(30, video.n_frames // 3)
    on = off <= _ON_PERSON
    reported = ~res.lost
    out = {"on": float(np.mean(on[first:])), "wrong": float(np.mean((reported & ~on)[first:])),
           "lost": int(res.lost.sum()), "starts": [], "offset": None}
    for s in rec.starts:
        f = s["frame"]
        err = (s["pelvis"] - truth[f]) / height[f]
        out["starts"].append((f, s["direction"], err, s["measuring"]))
    if rec.offsets:
        f, learnt, h, centre = rec.offsets[0]
        out["offset"] = (f, learnt, (truth[f] - centre) / h, h)
    meas = sorted(rec.measures)
    if meas:
        m = np.array([rec.measures[f] for f in meas])
        err = (m - truth[meas]) / height[meas, None]
        out["measure_err"] = err
        out["measure_frames"] = np.array(meas)
        out["boxes"] = np.array([rec.boxes[f] for f in meas])
    bad = np.flatnonzero(~on & reported)
    out["first_wrong"] = int(bad[0]) if bad.size else None
    out["off"] = off
    return out


def _print_clip(seed: int, second: bool, name: str, m: dict) -> None:
    print(f"seed {seed} second {int(second)} {name}: on {100 * m['on']:.1f} % wrong {100 * m['wrong']:.1f} % "
          f"lost {m['lost']}")
    for f, d, err, meas in m["starts"]:
        print(f"   run start at {f:3d} ({'fwd' if d > 0 else 'back'}): pelvis error x {err[0]:+.3f} "
              f"y {err[1]:+.3f} heights{'' if meas else ' (no box)'}")
    if m["offset"] is not None:
        f, learnt, true, h = m["offset"]
        print(f"   offset learnt at {f}: ({learnt[0]:+.3f}, {learnt[1]:+.3f}) box heights, true there "
              f"({true[0]:+.3f}, {true[1]:+.3f}); box {h:.1f} px")
    if "measure_err" in m:
        e, fr = m["measure_err"], m["measure_frames"]
        print(f"   box measurement - true pelvis over {len(fr)} frames: x mean {np.mean(e[:, 0]):+.3f} "
              f"sd {np.std(e[:, 0]):.3f}, y mean {np.mean(e[:, 1]):+.3f} sd {np.std(e[:, 1]):.3f}; "
              f"|err| > 0.1 in {int(np.sum(np.hypot(*e.T) > 0.1))}")
        b = m["boxes"]
        h = b[:, 3] - b[:, 1]
        wide = (b[:, 2] - b[:, 0]) > 0.6 * h
        if m["offset"] is not None:
            learnt, true0 = m["offset"][1], m["offset"][2]
            print(f"     of which the offset's error at its frame: x {learnt[0] - true0[0]:+.3f} "
                  f"y {learnt[1] - true0[1]:+.3f}; the rest (the box's swing): x mean "
                  f"{np.mean(e[:, 0]) - learnt[0] + true0[0]:+.3f}; boxes wider than 0.6 heights: "
                  f"{int(wide.sum())}, x err mean there {np.mean(e[wide, 0]) if wide.any() else 0:+.3f}, "
                  f"elsewhere sd {np.std(e[~wide, 0]):.3f}")
    fw = m["first_wrong"]
    if fw is not None:
        print(f"   first reported frame off the person: {fw} (pelvis {m['off'][fw]:.2f} heights off)")


def main(argv: list[str] | None = None) -> int:
    from vid2gait.synthetic.person import render_person

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=90)
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--second", default="0,1")
    ap.add_argument("--variants", default="off:root_box_sigma=0;box:root_box_sigma=0.04")
    args = ap.parse_args(argv)
    variants = parse_variants(args.variants)
    for seed in (int(s) for s in args.seeds.split(",")):
        for second in (bool(int(s)) for s in args.second.split(",")):
            video = render_person(_WALK, size=(320, 240), facing=("right", "left")[seed % 2],
                                  n_frames=args.frames, gait="walk", rng=seed, second_person=second)
            for name, fields in variants:
                _print_clip(seed, second, name, measure(video, fields))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
