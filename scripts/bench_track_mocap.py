"""Tracker accuracy on real human motion: motion-capture walks and runs rendered as stick figures.

Every mocap file found (``fixtures/mocap`` and, when present, ``../shared/data/mocap``: CMU ASF/AMC and
Bandai-Namco BVH) is read with :func:`vid2gait.mocap.load_mocap` at 30 Hz, trimmed to its first
``--frames`` frames without missing values, rendered by :func:`vid2gait.synthetic.render_stick` facing
right and facing left (textured limbs, plain background), and tracked from the truth keypoints of
frame 0. Per clip it prints the largest per-joint RMSE (degrees) over the legs and the near arm, the
far arm's RMSE where the tracker reports it and the fraction of frames it reports it in (a far arm held
behind the trunk for the whole clip is reported unknown, NaN), and a summary.

Usage: ``python scripts/bench_track_mocap.py [--frames 150] [--json out.json] [FILE ...]``
"""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path

import numpy as np

from _shared_data import MOCAP, mocap_takes

_ROOT = Path(__file__).resolve().parents[1]
_SEARCH = (_ROOT / "fixtures" / "mocap", MOCAP)


def _files() -> list[Path]:
    found: dict[str, Path] = {}
    for base in _SEARCH:
        if base.is_dir():
            takes = (mocap_takes(base) if base == MOCAP  # not bandai_namco/dataset-2's 399 takes
                     else sorted([*base.rglob("*.amc"), *base.rglob("*.bvh")]))
            for path in takes:
                if path.name == "16_15.bvh":  # the same take as 16_15.amc
                    continue
                found.setdefault(path.name, path)
    return list(found.values())


def _clip(path: Path, n_frames: int):
    from vid2gait.conventions import JOINT_NAMES
    from vid2gait.mocap import load_mocap

    series = load_mocap(path).select(list(JOINT_NAMES))
    ok = np.isfinite(series.values).all(axis=1)
    if not ok.any():
        return None
    start = int(np.argmax(ok))
    stop = start + int(np.argmin(ok[start:])) if not ok[start:].all() else series.n_frames
    stop = min(stop, start + n_frames)
    return series.crop(start, stop) if stop - start >= 20 else None


def _measure(series, facing: str, seed: int) -> dict:
    from vid2gait.conventions import JOINT_NAMES
    from vid2gait.synthetic import render_stick
    from vid2gait.track import track_video

    video = render_stick(series, facing=facing, rng=seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=UserWarning)  # lost frames are counted, not raised
        res = track_video(video.frames, init=video.keypoints_at(0), fps=video.fps)
    err = np.degrees(res.angles.values - video.truth.values)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=RuntimeWarning)  # an all-NaN far arm
        rmse = np.sqrt(np.nanmean(err ** 2, axis=0))
    far = "left" if facing == "right" else "right"
    far_idx = [JOINT_NAMES.index(f"{far}_shoulder"), JOINT_NAMES.index(f"{far}_elbow")]
    six = [j for j in range(len(JOINT_NAMES)) if j not in far_idx]
    reported = float(np.isfinite(res.angles.values[:, far_idx[0]]).mean())
    return {"facing": facing, "frames": int(video.n_frames), "lost": int(res.lost.sum()),
            "six_max_deg": float(np.nanmax(rmse[six])),
            "far_arm_deg": [float(rmse[j]) for j in far_idx], "far_arm_reported": reported,
            "fps": float(res.timing["fps"])}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*", type=Path, help="mocap files (default: every one found)")
    ap.add_argument("--frames", type=int, default=150, help="longest clip, frames at 30 Hz")
    ap.add_argument("--json", type=Path, help="also write the rows as JSON")
    args = ap.parse_args(argv)
    files = args.files or _files()
    if not files:
        raise SystemExit("no mocap files found under " + ", ".join(map(str, _SEARCH)))
    rows = []
    print(f"{'clip':34s} {'facing':6s} {'frames':>6s} {'lost':>4s} {'legs+near arm':>13s} "
          f"{'far arm (sh, el)':>17s} {'reported':>8s}")
    for k, path in enumerate(files):
        series = _clip(path, args.frames)
        if series is None:
            print(f"{path.name:34s} skipped: fewer than 20 frames without missing joints")
            continue
        for facing in ("right", "left"):
            row = _measure(series, facing, seed=2 + k)
            row["clip"] = path.name
            rows.append(row)
            sh, el = row["far_arm_deg"]
            far = f"{sh:7.1f} {el:7.1f}" if row["far_arm_reported"] > 0.05 else f"{'-':>7s} {'-':>7s}"
            print(f"{path.name:34s} {facing:6s} {row['frames']:6d} {row['lost']:4d} "
                  f"{row['six_max_deg']:13.2f}   {far} {row['far_arm_reported']:8.2f}", flush=True)
    six = np.array([r["six_max_deg"] for r in rows])
    far_rows = [r for r in rows if r["far_arm_reported"] > 0.05]
    far = np.array([max(r["far_arm_deg"]) for r in far_rows]) if far_rows else np.array([np.nan])
    print(f"\n{len(rows)} clips: legs+near arm max RMSE median {np.median(six):.2f} deg, "
          f"worst {six.max():.2f}, "
          f"{int(np.sum(six > 1.0))} above 1 deg; far arm reported in {len(far_rows)} clips, "
          f"median {np.nanmedian(far):.1f} deg, {int(np.sum(far > 3.0))} above 3 deg")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
