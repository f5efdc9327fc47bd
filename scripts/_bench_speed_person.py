"""``bench_track.py --renderer person``: the tracker's speed on footage-like renders of real motion capture.

Clips: the CMU walk 16_15 (``fixtures/mocap``) rendered by :func:`vid2gait.synthetic.person.render_person`
walking across the frame and on the spot (``in_place``), at each size, per seed (facing right for even
seeds, left for odd), at most ``frames`` frames. Each clip is tracked with ``track_video``'s defaults from
the true keypoints of frame 0 and/or automatically, ``repeat`` times (the fastest whole call is kept).

Printed per clip and initialisation:

- "loop fps": frames tracked over the frame loop's own wall time (``timing["loop_fps"]``: without
  re-acquisition, background model and levels, backward run); "whole fps": frames over the whole
  ``track_video`` call (initialisation, calibration, re-acquisitions, post stages included);
- "DIS ms": one OpenCV DIS flow per frame pair on the same (input) frames, grey, preset FAST (the preset
  of the tracker's own ``flow_init`` and of the stick-figure table; MEDIUM printed beside it); the ratios
  "loop/DIS" and "whole/DIS" are the tracker's wall time per frame over it, both measured in this run;
- "CPU ms": the process CPU time of the whole call per frame (all threads): steadier than wall time on
  a shared machine;
- the RMSE of the legs and near arm as a check that the clip was tracked ("max RMSE", degrees);
- "same": whether the track agrees to the bit with the clip's first setting's;
- "jit": with ``kernels=["on", "off"]`` (``--kernels on,off``) each clip is tracked with the
  initialisation's compiled kernels on and off, interleaved (off: their NumPy path, the same outputs:
  the before and after of 2026-12-21 in one run); ``base`` turns off only the kernels of that day's
  evening session (``_speed2_kernels``, and the grid search of before: ``_setting``; the before and
  after of ``docs/benchmarks.md``'s last section).

Then, per clip, where the whole call's time goes (``timing["parts_seconds"]``, each part's own time,
ms per frame; "rest": what no part covers) and the frame loop's per-frame stages (``stages_ms``).
"""

from __future__ import annotations

import contextlib
import os
import time
import warnings
from pathlib import Path

import numpy as np

_TAKE = Path(__file__).resolve().parents[1] / "fixtures" / "mocap" / "cmu" / "subject16" / "16_15.amc"
_CLIPS = (("walk across", False), ("walk in place", True))


def dis_ms(frames: np.ndarray, presets: tuple[str, ...] = ("FAST", "MEDIUM")) -> dict[str, float]:
    """Milliseconds of one DIS flow per frame pair (grey input frames), per preset, the best of two
    passes over the clip."""
    import cv2

    grey = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) if f.ndim == 3 else f for f in frames]
    out = {}
    for name in presets:
        dis = cv2.DISOpticalFlow_create(getattr(cv2, f"DISOPTICAL_FLOW_PRESET_{name}"))  # type: ignore[attr-defined]
        dis.calc(grey[0], grey[1], None)
        best = np.inf
        for _ in range(2):
            t0 = time.perf_counter()
            for a, b in zip(grey[:-1], grey[1:]):
                dis.calc(a, b, None)
            best = min(best, (time.perf_counter() - t0) / (len(grey) - 1))
        out[name] = 1000.0 * best
    return out


def _main_rmse(res, video) -> float:
    """Largest per-joint RMSE (degrees) over the legs and the near arm where reported."""
    from vid2gait.conventions import JOINT_NAMES

    far = "left" if video.facing == "right" else "right"
    err = np.degrees(res.angles.values - video.truth.values)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a joint never reported: NaN
        rmse = np.sqrt(np.nanmean(err**2, axis=0))
    return float(max(r for r, j in zip(rmse, JOINT_NAMES) if not j.startswith((f"{far}_shoulder",
                                                                                 f"{far}_elbow"))))


def _init_kernels() -> list:
    """The initialisation's compiled kernels (calibration, capsule fit, capsule model; 2026-12-21): with
    ``--kernels on,off`` each clip is also tracked with them off (their NumPy path, the same outputs)."""
    from vid2gait.track.init import _capsule_fit, _capsules, _corrected

    return [_corrected.frame_terms_jit, _capsule_fit._cover_residuals_jit, _capsule_fit._cover_jacobian_jit,
            _capsules._segments_jit, _capsules._axis_samples_jit]


def _speed2_kernels() -> list:
    """The kernels of the 2026-12-21 evening session (the background model's per-pixel mode, the
    foreground blobs' pixel statistics, the automatic initialisation's capsule cover): with ``--kernels
    base,on`` each clip is also tracked with only these off (the code before that session)."""
    from vid2gait.track.foreground import _background
    from vid2gait.track.init import _capsules

    return [_background._background_jit, _background._blob_stats_jit, _capsules._covered_jit]


def _off(setting: str) -> list:
    """The kernels a setting turns off: 'on' none, 'off' all of the initialisation's, 'base' this
    evening's."""
    return {"on": [], "off": _init_kernels() + _speed2_kernels(), "base": _speed2_kernels()}[setting]


def _masks_before(p, facing, chain, grid, shape, origin, step):
    """``init._posefit._masks`` before the 2026-12-21 evening session (one ``draw_capsules`` call per
    grid entry; the same masks): the 'base' setting tracks with it."""
    from vid2gait.track._shared import draw_capsules
    from vid2gait.track.init import _capsules as cap

    seg = cap.CHAIN_SEGMENTS[chain]
    i0 = {"leg_a": cap.LEG_A, "arm_a": cap.ARM_A}[chain]
    out = np.empty((len(grid), shape[0] * shape[1]), bool)
    q = p.copy()
    for g, (u, v) in enumerate(grid):
        q[i0[0]], q[i0[1]] = u, v
        ends, radii = cap.segments(q, facing)
        out[g] = draw_capsules(ends[seg], radii[seg], shape, origin=origin, step=step).ravel()
    return out


@contextlib.contextmanager
def _setting(setting: str):
    """The kernels of ``setting`` off (:func:`_off`) and, for 'base', the grid search of before (its
    masks drawn one by one, the leg search repeated from each of the three best roots)."""
    from vid2gait import _jit
    from vid2gait.track.init import _posefit

    saved = {k: _jit._COMPILED.get(k) for k in _init_kernels() + _speed2_kernels()}
    masks, search = _posefit._masks, _posefit.grid_search
    _jit._COMPILED.update(dict.fromkeys(_off(setting)))
    if setting == "base":  # one draw_capsules per grid entry, and every leg search done anew
        _posefit._masks = _masks_before
        _posefit.grid_search = lambda *args, legs=None, **kwargs: search(*args, **kwargs)
    try:
        yield
    finally:  # (a kernel not compiled before is left to compile on its first use)
        _posefit._masks, _posefit.grid_search = masks, search
        for k, v in saved.items():
            if v is None:
                _jit._COMPILED.pop(k, None)
            else:
                _jit._COMPILED[k] = v


def _track(video, init: str, repeat: int, kernels: list[str]) -> dict:
    """Per kernel setting, the fastest of ``repeat`` whole ``track_video`` calls and the least CPU seconds
    per frame (the settings interleaved)."""
    from vid2gait.track import track_video

    out: dict = {}
    for _ in range(max(repeat, 1)):
        for setting in kernels:
            kp = video.keypoints_at(0) if init == "keypoints" else None
            c0 = time.process_time()
            with _setting(setting), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = track_video(video.frames, init=kp, fps=video.fps)
            cpu = (time.process_time() - c0) / video.n_frames
            best, least = out.get(setting, (None, np.inf))
            out[setting] = (res if best is None or res.timing["seconds"] < best.timing["seconds"] else best,
                            min(least, cpu))
    return out


def person_bench(sizes, frames: int, seeds: list[int], inits: list[str], repeat: int,
                 kernels: list[str] | None = None) -> int:
    """Run and print the benchmark (see the module docstring)."""
    import cv2

    from vid2gait.errors import TrackingError
    from vid2gait.mocap import load_mocap
    from vid2gait.synthetic.person import render_person
    from vid2gait.track import track_video

    n = min(frames, load_mocap(_TAKE).n_frames)
    warm = render_person(_TAKE, n_frames=8, rng=0, codec=None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        track_video(warm.frames, init=warm.keypoints_at(0), fps=warm.fps)  # compile the kernels (cached)
    rows = []
    for clip, in_place in _CLIPS:
        for size in sizes:
            for seed in seeds:
                video = render_person(_TAKE, size=size, facing=("right", "left")[seed % 2], n_frames=n,
                                      gait="walk", rng=seed, in_place=in_place)
                for init in inits:
                    try:
                        runs = _track(video, init, repeat, kernels or ["on"])
                    except TrackingError as exc:  # (automatic init on the spot: no walker to find)
                        print(f"{clip} {size[0]}x{size[1]} seed {seed} {init}: {type(exc).__name__}: {exc}")
                        continue
                    dis = dis_ms(video.frames)
                    rows += [(clip, size, seed, init, setting, res, cpu, dis, _main_rmse(res, video))
                             for setting, (res, cpu) in runs.items()]
    load = os.getloadavg()
    print(f"render-person CMU 16_15 walk, {n} frames, best of {repeat}; cv2 threads {cv2.getNumThreads()}; "
          f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} cores")
    _print_speed(rows)
    _print_parts(rows)
    _print_parts_cpu(rows)
    _print_stages(rows)
    return 0


def _label(row) -> str:
    clip, size, seed, init, setting = row[:5]
    return f"{clip:13s} {size[0]:>4}x{size[1]:<4} {seed:>4} {init:9s} {setting:>3s}"


def _print_speed(rows) -> None:
    print(f"{'clip':13s} {'size':>9s} {'seed':>4} {'init':9s} {'jit':>3s} {'loop fps':>8} {'whole fps':>9} "
          f"{'DIS ms':>6} {'MEDIUM':>6} {'loop/DIS':>8} {'whole/DIS':>9} {'CPU ms':>7} {'reinit':>6} "
          f"{'max RMSE':>8} same")
    first: dict = {}
    for row in rows:
        res, cpu, dis, err = row[5:]
        ref = first.setdefault(row[:4], res)
        t = res.timing
        n = len(res.lost)
        whole_ms, loop_ms = 1000.0 * t["seconds"] / n, 1000.0 / t["loop_fps"]
        print(f"{_label(row)} {t['loop_fps']:>8.1f} {n / t['seconds']:>9.1f} {dis['FAST']:>6.2f} "
              f"{dis['MEDIUM']:>6.2f} {loop_ms / dis['FAST']:>8.1f} {whole_ms / dis['FAST']:>9.1f} "
              f"{1000 * cpu:>7.1f} {res.info['reinit']:>6d} {err:>8.2f} {_same(res, ref)}")


def _same(a, b) -> str:
    """'yes' where two tracks of one clip agree to the bit (angles, keypoints, residuals, lost frames,
    confidence, root), else 'NO'."""
    pairs = [(a.angles.values, b.angles.values), (a.angles.root, b.angles.root), (a.keypoints, b.keypoints),
             (a.residuals, b.residuals),
             (a.lost, b.lost), (a.confidence, b.confidence)]
    return "yes" if all(np.array_equal(x, y, equal_nan=True) for x, y in pairs) else "NO"


def _print_parts(rows) -> None:
    print("\nwhere the whole call goes: each part's own wall time, ms per frame (CPU ms in brackets for "
          "the three largest)")
    names = list(dict.fromkeys(k for row in rows for k in row[5].timing["parts_seconds"]))
    for row in rows:
        res = row[5]
        n = len(res.lost)
        wall, cpu = res.timing["parts_seconds"], res.timing["parts_cpu_seconds"]
        rest = res.timing["seconds"] - sum(wall.values())
        top = _largest(wall)
        cells = [f"{k} {1000 * wall[k] / n:.1f}" + (f" ({1000 * cpu[k] / n:.1f})" if k in top else "")
                 for k in names if k in wall and 1000 * wall[k] / n >= 0.05]
        print(f"{_label(row)} " + ", ".join(cells) + f", rest {1000 * rest / n:.1f}")


def _print_parts_cpu(rows) -> None:
    print("\neach part's own process CPU time, ms per frame ('rest': the whole call's CPU not in a part)")
    names = list(dict.fromkeys(k for row in rows for k in row[5].timing["parts_cpu_seconds"]))
    for row in rows:
        res, cpu_call = row[5], row[6]
        n = len(res.lost)
        cpu = res.timing["parts_cpu_seconds"]
        cells = [f"{k} {1000 * cpu[k] / n:.1f}" for k in names if k in cpu and 1000 * cpu[k] / n >= 0.05]
        rest = 1000 * cpu_call - 1000 * sum(cpu.values()) / n
        print(f"{_label(row)} " + ", ".join(cells) + f", rest {rest:.1f}")


def _largest(parts: dict[str, float]) -> list[str]:
    return sorted(parts, key=lambda k: -parts[k])[:3]


def _print_stages(rows) -> None:
    print("\nthe frame loop's per-frame stages, ms per frame ('other': the loop's rest, re-acquisition "
          "included)")
    names = list(dict.fromkeys(k for row in rows for k in row[5].timing.get("stages_ms", {})))
    print(f"{'':46s} " + " ".join(f"{k.split(' ')[0]:>8}" for k in names))
    for row in rows:
        st = row[5].timing.get("stages_ms", {})
        print(f"{_label(row)} " + " ".join(f"{st.get(k, 0.0):>8.2f}" for k in names))
