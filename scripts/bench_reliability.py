"""Issues 13 and 14 on footage-like renders: does the tracker stay on the person, and say so when not?

Per clip (``render-person`` of the CMU walk 16_15, walking across the frame through sun and shade, by
default with a second person; seeds give a new outfit, photograph and light) and per tracker variant
(``--variants 'name:field=value,...;...'``, ``FitOptions`` fields unless ``stage.field``), tracked from
the true keypoints of frame 0 or automatically: the share of frames whose tracked pelvis is within 0.2
of the person's height of the true one ("on"), the share reported (not lost) while further off
("wrong": confidently wrong), the frames lost, the legs' and near arm's worst per-joint RMSE where
reported and their share reported. Errors count from frame 0 (keypoints) or from frame 30 (automatic).
Nothing is asserted; figures go to ``docs/benchmarks_person.md``.

Usage: ``python scripts/bench_reliability.py [--frames 90] [--seeds 0,1,2] [--inits keypoints]
[--second 0,1] [--variants "base:;lik:likelihood_reliability=true"]``
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np

from _variants import parse_variants, track_options

_ROOT = Path(__file__).resolve().parents[1]
_WALK = _ROOT / "fixtures" / "mocap" / "cmu" / "subject16" / "16_15.amc"
_PELVIS = 2  # KEYPOINT_NAMES index
_ON_PERSON = 0.2  # of the person's height (issue 13's measure)


def measure(video, init: str, fields: dict) -> dict:
    """Track ``video`` (a :class:`PersonVideo`) and score it against its truth (module docstring)."""
    from vid2gait.conventions import JOINT_NAMES
    from vid2gait.track import track_video

    kp = video.keypoints_at(0) if init == "keypoints" else None
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = track_video(video.frames, init=kp, fps=video.fps, options=track_options(fields))
    seconds = time.perf_counter() - t0
    first = 0 if init == "keypoints" else min(30, video.n_frames // 3)
    truth = video.keypoints[first:]
    height = np.ptp(truth[:, :, 1], axis=1)
    off = np.linalg.norm(res.keypoints[first:, _PELVIS] - truth[:, _PELVIS], axis=1) / height
    on = off <= _ON_PERSON  # (NaN: not on)
    reported = ~res.lost[first:] & np.isfinite(off)
    far = "left" if video.facing == "right" else "right"
    main = np.array([not j.startswith((f"{far}_shoulder", f"{far}_elbow")) for j in JOINT_NAMES])
    est = res.angles.values[first:][:, main]
    err = np.degrees(est - video.truth.values[first:][:, main])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        rmse = np.sqrt(np.nanmean(err ** 2, axis=0))
    return {"on": float(np.mean(on)), "wrong": float(np.mean(reported & ~on)),
            "lost": int(res.lost.sum()), "worst": float(np.max(np.nan_to_num(rmse, nan=90.0))),
            "median": float(np.median(np.nan_to_num(rmse, nan=90.0))),
            "reported": float(np.mean(np.isfinite(est))), "fps": video.n_frames / seconds}


def main(argv: list[str] | None = None) -> int:
    from vid2gait.synthetic.person import render_person

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=90)
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--inits", default="keypoints")
    ap.add_argument("--second", default="0,1", help="without (0) and with (1) a second person")
    ap.add_argument("--variants", default="base:;lik:likelihood_reliability=true")
    args = ap.parse_args(argv)
    variants = parse_variants(args.variants)
    rows = []
    print(f"{'seed':>4s} {'2nd':>3s} {'init':9s} {'variant':10s} {'on %':>6s} {'wrong %':>7s} {'lost':>4s} "
          f"{'worst':>6s} {'median':>6s} {'rep %':>6s} {'fps':>5s}", flush=True)
    for seed in (int(s) for s in args.seeds.split(",")):
        for second in (bool(int(s)) for s in args.second.split(",")):
            video = render_person(_WALK, size=(320, 240), facing=("right", "left")[seed % 2],
                                  n_frames=args.frames, gait="walk", rng=seed, second_person=second)
            for init in args.inits.split(","):
                for name, fields in variants:
                    m = measure(video, init, fields)
                    m.update(seed=seed, second=second, init=init, variant=name)
                    rows.append(m)
                    print(f"{seed:4d} {int(second):3d} {init:9s} {name[:10]:10s} {100 * m['on']:6.1f} "
                          f"{100 * m['wrong']:7.1f} {m['lost']:4d} {m['worst']:6.1f} {m['median']:6.1f} "
                          f"{100 * m['reported']:6.1f} {m['fps']:5.1f}", flush=True)
    print("\nper variant and init (mean over clips):")
    for init in args.inits.split(","):
        for name, _ in variants:
            sel = [r for r in rows if r["variant"] == name and r["init"] == init]
            agg = {k: float(np.mean([r[k] for r in sel])) for k in ("on", "wrong", "lost", "worst", "median",
                                                                     "reported")}
            print(f"  {init:9s} {name:10s} on {100 * agg['on']:5.1f} %  wrong {100 * agg['wrong']:4.1f} %  "
                  f"lost {agg['lost']:5.1f}  worst {agg['worst']:5.1f}  median {agg['median']:5.1f} deg  "
                  f"reported {100 * agg['reported']:5.1f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
