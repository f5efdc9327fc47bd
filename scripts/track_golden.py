"""Golden record of the tracker's output, to show that a restructuring leaves it bit for bit the same.

Usage: ``python scripts/track_golden.py record DIR`` (on the code before the change), then
``python scripts/track_golden.py compare DIR`` (after it): every case's angles, root, keypoints,
confidence, lost flags and residuals must be identical (``np.array_equal``, NaN where NaN) and its
``info`` equal, with every timing entry (keys ending in ``seconds``) left out. ``--only NAME`` runs one
case. The cases track the committed fixture clips (``fixtures/clips``) from keypoints and automatically,
an interlaced rendering (as ``tests/track/test_interlace.py`` makes one), without the silhouette check, and
with the options that are off by default.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

_CLIPS = Path(__file__).resolve().parents[1] / "fixtures" / "clips"


def _interlaced(n: int = 40, seed: int = 1) -> tuple[np.ndarray, Any]:
    """An interlaced walk of ``n`` frames (even rows from rendering 2k, odd from 2k + 1) and the keypoints
    of frame 0 (the mean of its two fields')."""
    from vid2gait import synthetic
    from vid2gait.keypoints import Keypoints

    v = synthetic.render_gait("walk", 2 * n, fps=60.0, rng=seed)
    pairs = v.frames.reshape(n, 2, *v.frames.shape[1:])
    frames = pairs[:, 0].copy()
    frames[:, 1::2] = pairs[:, 1, 1::2]
    return frames, Keypoints(0.5 * (v.keypoints[0] + v.keypoints[1]), frame=0, facing=v.facing)


def _video(name: str) -> str:
    folder = _CLIPS / name
    return str(folder / "frames") if (folder / "frames").is_dir() else str(folder / "video.mp4")


def _keypoints(name: str) -> str:
    return str(_CLIPS / name / "keypoints.json")


def _cases() -> dict[str, tuple[Any, dict]]:
    """Case name -> (video or frames, track_video keywords)."""
    cases: dict[str, tuple[Any, dict]] = {}
    for name in ("walk_textured_side", "walk_plain_left", "run_textured_side", "run_clutter",
                 "walk_textured_320", "walk_oblique_noisy"):
        cases[f"keypoints_{name}"] = (_video(name), {"init": _keypoints(name)})
    for name in ("walk_textured_side", "run_textured_side", "walk_textured_320"):
        cases[f"auto_{name}"] = (_video(name), {})
    cases["nocheck_run_clutter"] = (_video("run_clutter"), {"init": _keypoints("run_clutter"),
                                                            "silhouette_check": False})
    cases["auto_nocheck_walk_plain_left"] = (_video("walk_plain_left"), {"silhouette_check": False})
    cases["flow_init_walk_textured_side"] = (_video("walk_textured_side"),
                                             {"init": _keypoints("walk_textured_side"), "flow_init": True})
    cases["estimate_yaw_walk_oblique_noisy"] = (
        _video("walk_oblique_noisy"), {"init": _keypoints("walk_oblique_noisy"), "estimate_yaw": True})
    cases["nofill_thick_run_textured_side"] = (
        _video("run_textured_side"), {"init": _keypoints("run_textured_side"), "fill_hidden": False,
                                      "thickness": 1.4})
    cases["reacquire_lost_run_clutter"] = (_video("run_clutter"), {"init": _keypoints("run_clutter"),
                                                                     "lost_threshold": 0.97})
    cases["reacquire_lost_walk_textured_side"] = (_video("walk_textured_side"),
                                                  {"lost_threshold": 0.97})
    return cases


def _interlaced_cases() -> dict[str, tuple[Any, dict]]:
    frames, kp = _interlaced()
    return {"interlaced_keypoints": (frames, {"init": kp, "fps": 30.0}),
            "interlaced_forced_nocheck": (frames, {"init": kp, "fps": 30.0, "deinterlace": True,
                                                   "silhouette_check": False})}


def _untimed(value: Any) -> Any:
    """``value`` (JSON-like) without the entries whose key ends in ``seconds``."""
    if isinstance(value, dict):
        return {k: _untimed(v) for k, v in value.items() if not str(k).endswith("seconds")}
    if isinstance(value, list | tuple):
        return [_untimed(v) for v in value]
    return value


def _run(video: Any, kwargs: dict) -> tuple[dict[str, np.ndarray], str]:
    from vid2gait.track import track_video

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = track_video(video, **kwargs)
    arrays = {"angles": np.asarray(res.angles.values), "root": np.asarray(res.angles.root),
              "confidence": np.asarray(res.angles.confidence), "keypoints": np.asarray(res.keypoints),
              "lost": np.asarray(res.lost), "residuals": np.asarray(res.residuals),
              "facing": np.array(str(res.angles.facing))}
    info = json.dumps(_untimed(res.info), sort_keys=True, default=str, allow_nan=True)
    return arrays, info


def _all_cases(only: str | None) -> dict[str, tuple[Any, dict]]:
    cases = _cases() | _interlaced_cases()
    if only:
        cases = {k: v for k, v in cases.items() if only in k}
    return cases


def record(folder: Path, only: str | None) -> int:
    folder.mkdir(parents=True, exist_ok=True)
    for name, (video, kwargs) in _all_cases(only).items():
        arrays, info = _run(video, kwargs)
        np.savez(folder / f"{name}.npz", **arrays)
        (folder / f"{name}.json").write_text(info)
        print(f"recorded {name}: {int(np.sum(~arrays['lost']))} frames tracked", flush=True)
    return 0


def compare(folder: Path, only: str | None) -> int:
    failed = 0
    for name, (video, kwargs) in _all_cases(only).items():
        arrays, info = _run(video, kwargs)
        want = np.load(folder / f"{name}.npz")
        bad = [k for k in want.files
               if want[k].shape != arrays[k].shape
               or not np.array_equal(want[k], arrays[k], equal_nan=want[k].dtype.kind == "f")]
        if info != (folder / f"{name}.json").read_text():
            bad.append("info")
        print(f"{name}: {'IDENTICAL' if not bad else 'DIFFERENT ' + ', '.join(bad)}", flush=True)
        failed += bool(bad)
    print(f"{failed} case(s) differ" if failed else "all cases identical")
    return 1 if failed else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("record", "compare"))
    parser.add_argument("folder", type=Path)
    parser.add_argument("--only", default=None, help="run the cases whose name contains this")
    args = parser.parse_args(argv)
    return (record if args.action == "record" else compare)(args.folder, args.only)


if __name__ == "__main__":
    sys.exit(main())
