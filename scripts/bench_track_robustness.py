"""Benchmark of the tracker on "other renderings": how its accuracy holds up when the video departs from
the project's clean stick-figure renderings in the ways real footage does (issue 3: "It will also be
measured on videos that are not in the repository").

Usage: ``python scripts/bench_track_robustness.py [--cases NAME,...] [--auto-cases NAME,...|all]
[--gaits walk,run] [--inits keypoints,auto] [--frames N] [--seed S] [--list]``

Each case renders a walk and a run (``vid2gait.synthetic.render_gait``, 150 frames, 320x240 unless the
case changes the size) and degrades the frames: codec round trips (mp4v through ``vid2gait.video``,
JPEG blocking), flat-coloured limbs, thinner or thicker limbs, a textured background, a treadmill, the
person facing left, brightness flicker and a slow brightness ramp, camera shake, motion blur (a 1/30 s
shutter: three renderings at 90 fps averaged), interlaced fields (60 fields per second), a smaller
person in a larger frame, the person's shadow on the ground, and all of the footage-like degradations at
once. Every clip is tracked from
the keypoints of frame 0 (``init=video.keypoints_at(0)``) and from automatic initialisation
(``init=None``; 3-4 times the cost, so by default only for the cases of ``--auto-cases``). Measured on
2 shared cores (load 2-3): 151 s for all the keypoint rows, ~45 s per case for its automatic rows
(~4.5 min for the default six; ``--auto-cases all`` ~13 min).

Printed per row: the largest per-joint RMSE over the legs and the near arm ("main", degrees) and its
joint, the share of the legs' and near arm's angles reported ("main %": the rest unknown, lost or
blanked by the silhouette check), the far arm's largest RMSE and the share of frames where it is
reported (measured or bridged; NaN where unknown), the frames reported lost after the initialisation,
and the tracking rate (frames per second, initialisation included; the machine is shared, so rates
are indicative). Errors count only where angles are reported, so read them with "main %". For automatic
initialisation the errors count from frame 30, as issue 3's table does. Nothing is asserted here:
``tests/track/test_track_robustness.py`` holds the tested cases.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

_GAITS = ("walk", "run")
_INITS = ("keypoints", "auto")
_AUTO_CASES = ("baseline", "plain_texture", "mp4", "ramp", "smaller", "footage")


@dataclass(frozen=True)
class Clip:
    """A degraded clip and its truth: BGR frames, the keypoints of frame 0, angles (radians), facing."""

    frames: np.ndarray
    keypoints0: np.ndarray  # (15, 2) pixels
    truth: np.ndarray  # (n_frames, 8) radians, JOINT_NAMES order
    facing: str
    fps: float


def _render(gait: str, n: int, seed: int, **options) -> Clip:
    from vid2gait.synthetic import render_gait

    v = render_gait(gait, n, rng=seed, **options)
    return Clip(v.frames, v.keypoints[0].copy(), v.truth.values, v.facing, v.fps)


def _supersampled(gait: str, n: int, seed: int, k: int, **options):
    """``k`` renderings per frame (at ``k`` x 30 fps) and their truth averaged per frame."""
    from vid2gait.synthetic import render_gait

    v = render_gait(gait, k * n, fps=30.0 * k, rng=seed, **options)
    truth = v.truth.values.reshape(n, k, -1).mean(axis=1)
    return v, truth


def _photometric(frames: np.ndarray, gain: np.ndarray) -> np.ndarray:
    out = frames.astype(np.float32) * gain.astype(np.float32)[:, None, None, None]
    return np.clip(out + 0.5, 0, 255).astype(np.uint8)


# --- the cases -----------------------------------------------------------------------------------------

def baseline(gait, n, seed):
    """The clean textured side view (issue 3's first row)."""
    return _render(gait, n, seed)


def plain_texture(gait, n, seed):
    """Flat-coloured limbs (a darker rim only), as plain clothes."""
    return _render(gait, n, seed, texture="plain")


def thin_limbs(gait, n, seed):
    """Limbs 0.6 times as thick as the tracker's default skeleton."""
    return _render(gait, n, seed, limb_thickness=0.6)


def thick_limbs(gait, n, seed):
    """Limbs 1.6 times as thick as the tracker's default skeleton."""
    return _render(gait, n, seed, limb_thickness=1.6)


def textured_background(gait, n, seed):
    """A static smooth random texture behind the person."""
    return _render(gait, n, seed, background="texture")


def treadmill(gait, n, seed):
    """The pelvis stays at one image column."""
    return _render(gait, n, seed, in_place=True)


def facing_left(gait, n, seed):
    """Walking to the left (the left side near the camera)."""
    return _render(gait, n, seed, facing="left")


def _mp4_round_trip(frames: np.ndarray, fps: float) -> np.ndarray:
    from vid2gait.video import read_video, write_video

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "clip.mp4"
        write_video(path, frames, fps=fps)  # fourcc mp4v (MPEG-4 part 2), OpenCV's default bit rate
        back = read_video(path).frames
    if back.shape != frames.shape:
        raise RuntimeError(f"mp4 round trip changed the clip from {frames.shape} to {back.shape}")
    return back


def mp4(gait, n, seed):
    """Written as mp4v and read back with vid2gait.video (PSNR ~35 dB at 320x240)."""
    c = _render(gait, n, seed)
    return Clip(_mp4_round_trip(c.frames, c.fps), c.keypoints0, c.truth, c.facing, c.fps)


def jpeg_q30(gait, n, seed):
    """Each frame through JPEG at quality 30: strong 8x8 blocking, as in a low-bit-rate stream."""
    import cv2

    c = _render(gait, n, seed)
    out = np.empty_like(c.frames)
    for i, f in enumerate(c.frames):
        ok, buf = cv2.imencode(".jpg", f, [cv2.IMWRITE_JPEG_QUALITY, 30])
        out[i] = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    return Clip(out, c.keypoints0, c.truth, c.facing, c.fps)


def flicker(gait, n, seed):
    """Global brightness x (1 + u), u uniform in +-10 % independently per frame (frame 0 unchanged)."""
    c = _render(gait, n, seed)
    gain = 1.0 + np.random.default_rng(seed + 100).uniform(-0.1, 0.1, n)
    gain[0] = 1.0
    return Clip(_photometric(c.frames, gain), c.keypoints0, c.truth, c.facing, c.fps)


def ramp(gait, n, seed):
    """Global brightness rising linearly by 30 % over the clip (clouds, auto exposure)."""
    c = _render(gait, n, seed)
    gain = 1.0 + 0.3 * np.arange(n) / max(n - 1, 1)
    return Clip(_photometric(c.frames, gain), c.keypoints0, c.truth, c.facing, c.fps)


def ramp_down(gait, n, seed):
    """Global brightness falling linearly by 30 % over the clip."""
    c = _render(gait, n, seed)
    gain = 1.0 - 0.3 * np.arange(n) / max(n - 1, 1)
    return Clip(_photometric(c.frames, gain), c.keypoints0, c.truth, c.facing, c.fps)


def _shake(c: Clip, seed: int, amplitude: float, integer: bool) -> Clip:
    """Each frame translated by a random (dx, dy) within +-amplitude px (frame 0 too, keypoints with it)."""
    import cv2

    rng = np.random.default_rng(seed + 200)
    d = rng.uniform(-amplitude, amplitude, (len(c.frames), 2))
    if integer:
        d = np.round(d)
    h, w = c.frames.shape[1:3]
    out = np.empty_like(c.frames)
    for i, f in enumerate(c.frames):
        M = np.array([[1.0, 0.0, d[i, 0]], [0.0, 1.0, d[i, 1]]])
        out[i] = cv2.warpAffine(f, M, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return Clip(out, c.keypoints0 + d[0], c.truth, c.facing, c.fps)


def shake_int(gait, n, seed):
    """Camera shake: every frame translated by a random whole number of pixels within +-2."""
    return _shake(_render(gait, n, seed), seed, 2.0, integer=True)


def shake_subpixel(gait, n, seed):
    """Camera shake: every frame translated by a random subpixel amount within +-1.5 px."""
    return _shake(_render(gait, n, seed), seed, 1.5, integer=False)


def motion_blur(gait, n, seed):
    """A shutter open the whole frame: the mean of three renderings at 90 fps; truth their mean."""
    v, truth = _supersampled(gait, n, seed, 3)
    f = v.frames.reshape(n, 3, *v.frames.shape[1:]).astype(np.float32).mean(axis=1)
    return Clip(np.clip(f + 0.5, 0, 255).astype(np.uint8), v.keypoints[1].copy(), truth, v.facing, 30.0)


def interlaced(gait, n, seed):
    """Even rows from one field, odd rows from the next (60 fields per second); truth their mean."""
    v, truth = _supersampled(gait, n, seed, 2)
    pairs = v.frames.reshape(n, 2, *v.frames.shape[1:])
    out = pairs[:, 0].copy()
    out[:, 1::2] = pairs[:, 1, 1::2]
    kp = 0.5 * (v.keypoints[0] + v.keypoints[1])
    return Clip(out, kp, truth, v.facing, 30.0)


def smaller(gait, n, seed):
    """A 320x240 rendering in the middle of a 640x480 frame of the same grey: the person is half as tall
    a share of the frame (tracked at 240 rows: a ~23 px thigh)."""
    c = _render(gait, n, seed)
    h, w = c.frames.shape[1:3]
    out = np.empty((n, 2 * h, 2 * w, 3), dtype=np.uint8)
    out[:] = c.frames[:, :1, :1]  # the plain background's grey
    out[:, h // 2:h // 2 + h, w // 2:w // 2 + w] = c.frames
    return Clip(out, c.keypoints0 + [w // 2, h // 2], c.truth, c.facing, c.fps)


def shadow(gait, n, seed):
    """The person's shadow on the ground: an ellipse 70 x 10 px under the feet, following them, the plain
    background darkened to 60 % there (the person stays lit)."""
    import cv2

    from vid2gait.conventions import KEYPOINT_NAMES
    from vid2gait.synthetic import render_gait

    v = render_gait(gait, n, rng=seed)
    frames = v.frames.copy()
    ankles = [KEYPOINT_NAMES.index("left_ankle"), KEYPOINT_NAMES.index("right_ankle")]
    ground = int(np.nanmax(v.keypoints[:, ankles, 1])) + 4
    for t in range(n):
        m = np.zeros(frames.shape[1:3], np.uint8)
        cv2.ellipse(m, (int(v.keypoints[t, ankles, 0].mean()), ground), (35, 5), 0, 0, 360, 1, -1)
        on_ground = (m > 0) & np.all(frames[t] == frames[t][:1, :1], axis=-1)
        f = frames[t].astype(np.float32)
        f[on_ground] *= 0.6
        frames[t] = f.astype(np.uint8)
    return Clip(frames, v.keypoints[0].copy(), v.truth.values, v.facing, v.fps)


def footage(gait, n, seed):
    """All at once: flat limbs on a textured background, +-5 % flicker, 1 px shake, noise 3, mp4v."""
    c = _render(gait, n, seed, texture="plain", background="texture", noise_sigma=3.0)
    gain = 1.0 + np.random.default_rng(seed + 100).uniform(-0.05, 0.05, n)
    gain[0] = 1.0
    c = Clip(_photometric(c.frames, gain), c.keypoints0, c.truth, c.facing, c.fps)
    c = _shake(c, seed, 1.0, integer=False)
    return Clip(_mp4_round_trip(c.frames, c.fps), c.keypoints0, c.truth, c.facing, c.fps)


CASES: dict[str, Callable[[str, int, int], Clip]] = {
    f.__name__: f for f in (baseline, plain_texture, thin_limbs, thick_limbs, textured_background, treadmill,
                            facing_left, mp4, jpeg_q30, flicker, ramp, ramp_down, shake_int, shake_subpixel,
                            motion_blur, interlaced, smaller, shadow, footage)
}


# --- measuring -----------------------------------------------------------------------------------------

def _far_side(facing: str) -> str:
    return "left" if facing == "right" else "right"


def measure(clip: Clip, init: str, **track_options) -> dict:
    """Track ``clip`` from its frame-0 keypoints or automatically; errors per joint group (degrees)."""
    from vid2gait.conventions import JOINT_NAMES
    from vid2gait.keypoints import Keypoints
    from vid2gait.track import track_video

    kp = Keypoints(points=clip.keypoints0, frame=0, facing=clip.facing) if init == "keypoints" else None
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # lost frames are counted, not raised
        res = track_video(clip.frames, init=kp, fps=clip.fps, **track_options)
    seconds = time.perf_counter() - t0
    first = 0 if init == "keypoints" else 30
    est = res.angles.values[first:]
    err = np.degrees(est - clip.truth[first:])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a joint never reported: NaN
        rmse = np.sqrt(np.nanmean(err ** 2, axis=0))
    far = _far_side(clip.facing)
    is_far = np.array([nm.startswith((far + "_shoulder", far + "_elbow")) for nm in JOINT_NAMES])
    main = np.where(is_far, -np.inf, np.nan_to_num(rmse, nan=np.inf))
    worst = int(np.argmax(main))
    start = res.info["init_frame"]
    return {
        "main": float(main[worst]), "main_joint": JOINT_NAMES[worst],
        "far": float(np.nanmax(rmse[is_far])) if np.isfinite(rmse[is_far]).any() else math.nan,
        "far_reported": float(np.isfinite(est[:, is_far]).all(axis=1).mean()),
        "main_reported": float(np.isfinite(est[:, ~is_far]).mean()),
        "lost": int(res.lost[start:].sum()), "fps": len(clip.frames) / seconds,
        "rmse": dict(zip(JOINT_NAMES, rmse.tolist())), "result": res,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated case names (default: all)")
    ap.add_argument("--auto-cases", default=",".join(_AUTO_CASES),
                    help="the cases also tracked from automatic initialisation ('all': every case)")
    ap.add_argument("--gaits", default=",".join(_GAITS))
    ap.add_argument("--inits", default=",".join(_INITS))
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--list", action="store_true", help="list the cases and exit")
    args = ap.parse_args(argv)
    if args.list:
        for name, f in CASES.items():
            doc = (f.__doc__ or "").strip().splitlines()
            print(f"{name:>20}  {doc[0] if doc else ''}")
        return 0
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    gaits = [g.strip() for g in args.gaits.split(",") if g.strip()]
    inits = [i.strip() for i in args.inits.split(",") if i.strip()]
    auto_cases = list(CASES) if args.auto_cases == "all" else [
        c.strip() for c in args.auto_cases.split(",") if c.strip()]
    for name, pool, what in ((cases, CASES, "case"), (auto_cases, CASES, "case"), (gaits, _GAITS, "gait"),
                             (inits, _INITS, "init")):
        bad = [x for x in name if x not in pool]
        if bad:
            ap.error(f"unknown {what} {bad}; choose from {list(pool)}")
    t_all = time.perf_counter()
    load = os.getloadavg()
    print(f"{args.frames} frames, seed {args.seed}; load average {load[0]:.2f} on {os.cpu_count()} cores")
    print(f"{'case':>20} {'gait':>4} {'init':>9} {'main':>6} {'(joint)':>15} {'main %':>6} {'far arm':>7} "
          f"{'far %':>5} {'lost':>4} {'fps':>6}")
    for case in cases:
        for gait in gaits:
            clip = CASES[case](gait, args.frames, args.seed)
            for init in inits:
                if init == "auto" and case not in auto_cases:
                    continue
                m = measure(clip, init)
                print(f"{case:>20} {gait:>4} {init:>9} {m['main']:>6.2f} {m['main_joint']:>15} "
                      f"{100 * m['main_reported']:>6.1f} {m['far']:>7.2f} {100 * m['far_reported']:>5.0f} "
                      f"{m['lost']:>4d} {m['fps']:>6.1f}", flush=True)
    print(f"(total {time.perf_counter() - t_all:.0f} s; degrees RMSE, auto init from frame 30)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
