"""Baseline of issue 14: today's tracker on footage-like renders of real motion capture.

Every clip is a mocap take (CMU walk 16_15 and run 09_06 from ``fixtures/mocap``; when
``../shared/data/mocap`` is present also the Bandai Namco dataset-2 normal walk and run, read from there
and never copied) rendered by :func:`vid2gait.synthetic.person.render_person` at 320x240 and 640x480
with seeds 0, 1, 2 (facing right, left, right; a new outfit, photograph, light and shadow per seed;
sensor noise 2 grey levels and the mp4v codec), at most ``--frames`` frames, the person walking across
the frame with the take's own travel. Each clip is tracked from the true keypoints of frame 0 and from
automatic initialisation (``init=None``; its errors count from frame 30, or from a third of a shorter
clip, as ``bench_track_robustness.py`` counts them).

Printed per clip: the largest per-joint RMSE (degrees) over the legs (both sides) and the near arm where
the tracker reports them ("main") and its joint, the share of those angles reported ("main %"), the
frames reported lost, the person's height in pixels, and the tracking rate (frames per second,
initialisation included; the machine is shared, so rates are indicative). Nothing is asserted here.

Usage: ``python scripts/bench_track_person.py [--frames 150] [--sizes 320x240,640x480] [--seeds 0,1,2]
[--inits keypoints,auto] [--clean] [--in-place] [--json out.json] [--takes "cmu walk"]
[--variants "before:person_prior=1.0;after:"]``
"""

from __future__ import annotations

import argparse
import json
import math
import time
import warnings
from pathlib import Path

import numpy as np

from _variants import parse_variants, track_options

_ROOT = Path(__file__).resolve().parents[1]
_CMU = _ROOT / "fixtures" / "mocap" / "cmu"
# ../shared beside the checkout (a clone next to shared/), or beside the worktrees' parent
_SHARED = next(
    (p for p in (_ROOT.parent / "shared", _ROOT.parent.parent / "shared") if p.is_dir()),
    _ROOT.parent / "shared",
)
_BANDAI = _SHARED / "data" / "mocap" / "bandai_namco" / "dataset-2"
_TAKES = (
    ("cmu walk", "walk", _CMU / "subject16" / "16_15.amc"),
    ("cmu run", "run", _CMU / "subject09" / "09_06.amc"),
    ("bandai walk", "walk", _BANDAI / "dataset-2_walk_normal_001.bvh"),
    ("bandai run", "run", _BANDAI / "dataset-2_run_normal_001.bvh"),
)


#: Render options of ``--clean``: what is left is the clothed body and its motion.
_CLEAN = {"background": "plain", "shade": False, "shadow": False, "noise_sigma": 0.0, "codec": None}


def _size(text: str) -> tuple[int, int]:
    w, h = text.lower().split("x")
    return int(w), int(h)


def measure(video, init: str, fields: dict | None = None) -> dict:
    """Track a :class:`PersonVideo` from its frame-0 keypoints or automatically (with the options
    ``fields`` changed, as :func:`_variants.parse_variants` gives them); errors in degrees."""
    from vid2gait.conventions import JOINT_NAMES
    from vid2gait.track import track_video

    opts = track_options(fields)
    kp = video.keypoints_at(0) if init == "keypoints" else None
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # lost frames are counted, not raised
        res = track_video(video.frames, init=kp, fps=video.fps, options=opts)
    seconds = time.perf_counter() - t0
    n = video.n_frames
    first = 0 if init == "keypoints" else min(30, n // 3)
    est = res.angles.values[first:]
    err = np.degrees(est - video.truth.values[first:])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a joint never reported: NaN
        rmse = np.sqrt(np.nanmean(err**2, axis=0))
    far = "left" if video.facing == "right" else "right"
    is_far = np.array([j.startswith((f"{far}_shoulder", f"{far}_elbow")) for j in JOINT_NAMES])
    main = np.where(is_far, -np.inf, np.nan_to_num(rmse, nan=np.inf))
    worst = int(np.argmax(main))
    height = np.ptp(video.keypoints[0, :, 1])
    swapped, judged = legs_swapped(est, video.truth.values[first:])
    return {
        "legs_swapped": swapped,
        "legs_judged": judged,
        "main": float(main[worst]),
        "main_joint": JOINT_NAMES[worst],
        "main_reported": float(np.isfinite(est[:, ~is_far]).mean()),
        "lost": int(res.lost.sum()),
        "fps": n / seconds,
        "frames": n,
        "height_px": float(height),
        "rmse": dict(zip(JOINT_NAMES, [float(v) for v in rmse], strict=True)),
        "legs_rmse": _legs_rmse(err),
    }


#: legs alike within this (degrees, hip and knee differences summed) cannot be told apart: not judged
_SWAP_DISTINCT_DEG = 10.0


def legs_swapped(est: np.ndarray, truth: np.ndarray) -> tuple[float, int]:
    """The share of frames whose tracked legs match the truth better exchanged (near for far) than as
    labelled (absolute errors of both hips and knees summed), among the frames where both legs are
    reported and differ in the truth by ``_SWAP_DISTINCT_DEG``; and how many frames were judged."""
    legs, other = [2, 3, 6, 7], [6, 7, 2, 3]
    judged = np.all(np.isfinite(est[:, legs]), axis=1)
    judged &= np.degrees(np.abs(truth[:, [2, 3]] - truth[:, [6, 7]]).sum(axis=1)) > _SWAP_DISTINCT_DEG
    as_labelled = np.abs(est[:, legs] - truth[:, legs]).sum(axis=1)
    exchanged = np.abs(est[:, legs] - truth[:, other]).sum(axis=1)
    n = int(judged.sum())
    return (float(np.mean((exchanged < as_labelled)[judged])) if n else float("nan")), n


def _legs_rmse(err: np.ndarray) -> float:
    """RMSE (degrees) over both legs' hips and knees where reported (NaN if never)."""
    legs = err[:, [2, 3, 6, 7]]
    return float(np.sqrt(np.nanmean(legs**2))) if np.isfinite(legs).any() else float("nan")


def _warm_up() -> None:
    """Compile the tracker's kernels (cached by Numba) before any clip is timed."""
    from vid2gait.synthetic.person import render_person

    video = render_person(_TAKES[0][2], n_frames=8, rng=0, codec=None)
    measure(video, "keypoints")


def main(argv: list[str] | None = None) -> int:
    from vid2gait.mocap import load_mocap
    from vid2gait.synthetic.person import render_person

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=150, help="longest clip, frames at 30 Hz")
    ap.add_argument("--sizes", default="320x240,640x480")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--inits", default="keypoints,auto")
    ap.add_argument("--json", type=Path, help="also write the rows as JSON")
    ap.add_argument("--takes", default="", help="only these clips (comma-separated, e.g. 'cmu walk')")
    ap.add_argument("--variants", default="default:",
                    help="trackers compared on the same clips: 'name:field=value,...;name2:...' (FitOptions)")
    ap.add_argument(
        "--clean",
        action="store_true",
        help="diagnostic: the clothed person alone (plain grey background, no shade, shadow, noise or codec)",
    )
    ap.add_argument("--in-place", action="store_true", help="the person walks on the spot")
    args = ap.parse_args(argv)
    sizes = [_size(s) for s in args.sizes.split(",")]
    seeds = [int(s) for s in args.seeds.split(",")]
    inits = [s.strip() for s in args.inits.split(",")]
    variants = parse_variants(args.variants)
    takes = [t.strip() for t in args.takes.split(",") if t.strip()]
    rows = []
    _warm_up()
    t_all = time.perf_counter()
    print(
        f"{'clip':12s} {'size':>8s} {'seed':>4s} {'init':9s} {'variant':10s} {'frames':>6s} {'h px':>5s} "
        f"{'main':>7s} "
        f"{'joint':15s} {'main %':>6s} {'lost':>4s} {'fps':>6s} {'swap %':>6s} {'legs':>5s}",
        flush=True,
    )
    for name, gait, path in _TAKES:
        if takes and name not in takes:
            continue
        if not path.is_file():
            print(f"{name:12s} skipped: {path} not present")
            continue
        n = min(args.frames, load_mocap(path).n_frames)
        for w, h in sizes:
            for seed in seeds:
                facing = ("right", "left")[seed % 2]
                video = render_person(
                    path,
                    size=(w, h),
                    facing=facing,
                    n_frames=n,
                    gait=gait,
                    rng=seed,
                    in_place=args.in_place,
                    **(_CLEAN if args.clean else {}),
                )
                for init, (vname, fit) in ((i, v) for i in inits for v in variants):
                    m = measure(video, init, fit)
                    m.update(clip=name, size=f"{w}x{h}", seed=seed, init=init, facing=facing, variant=vname)
                    rows.append(m)
                    print(
                        f"{name:12s} {m['size']:>8s} {seed:4d} {init:9s} {vname[:10]:10s} {n:6d} "
                        f"{m['height_px']:5.0f} "
                        f"{m['main']:7.2f} {m['main_joint']:15s} {100 * m['main_reported']:6.1f} "
                        f"{m['lost']:4d} {m['fps']:6.1f} {100 * m['legs_swapped']:6.1f} "
                        f"{m['legs_rmse']:5.1f}",
                        flush=True,
                    )
    print("\nsummary (median over seeds of the worst joint, median share reported):")
    for name in dict.fromkeys(r["clip"] for r in rows):
        for size in dict.fromkeys(r["size"] for r in rows):
            for init, (vname, _) in ((i, v) for i in inits for v in variants):
                sel = [r for r in rows
                       if (r["clip"], r["size"], r["init"], r["variant"]) == (name, size, init, vname)]
                if sel:
                    main_ = np.median([r["main"] for r in sel])
                    rep = np.median([r["main_reported"] for r in sel])
                    fps = np.median([r["fps"] for r in sel])
                    txt = f"{main_:.1f}" if math.isfinite(main_) else "inf"
                    judged = sum(r["legs_judged"] for r in sel)
                    swap = sum(r["legs_swapped"] * r["legs_judged"] for r in sel if r["legs_judged"])
                    legs = np.nanmedian([r["legs_rmse"] for r in sel])
                    print(
                        f"  {name:12s} {size:>8s} {init:9s} {vname[:10]:10s} main {txt:>6s} deg, "
                        f"reported {100 * rep:5.1f} %, {fps:6.1f} fps, legs swapped "
                        f"{100 * swap / max(judged, 1):5.1f} % of {judged} frames, legs RMSE {legs:5.1f} deg"
                    )
    print(f"(total {time.perf_counter() - t_all:.0f} s)")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
