"""The embedded demo: a small folder of synthetic gait videos (with keypoints) and a full run on it."""

from __future__ import annotations

import logging
import os
import shutil
from pathlib import Path

from ._options import DEFAULT_MODELS
from ._results import BatchResult

__all__ = ["make_demo_folder", "run_demo", "DEMO_CLIPS"]

logger = logging.getLogger(__name__)

#: (name, gait, background) of the demo clips: a walk on a plain background, a run on clutter.
DEMO_CLIPS: tuple[tuple[str, str, str], ...] = (
    ("walk_plain", "walk", "plain"),
    ("run_cluttered", "run", "clutter"),
)


def make_demo_folder(
    out_dir: str | os.PathLike[str],
    *,
    seconds: float = 4.5,
    size: tuple[int, int] = (320, 240),
    rng: int = 0,
) -> tuple[Path, Path]:
    """Write the demo clips: ``out_dir/videos/<name>.mp4`` and ``out_dir/keypoints/<name>.json``.

    Each clip is rendered by :func:`vid2gait.synthetic.render_gait` (textured limbs, ``seconds`` long
    at 30 fps); its ground truth goes to ``out_dir/truth/<name>.csv``. Existing clips are kept.

    Returns
    -------
    (Path, Path)
        The video folder and the keypoints folder.
    """
    from ..synthetic import render_gait

    out = Path(out_dir)
    videos, keypoints, truth = out / "videos", out / "keypoints", out / "truth"
    for d in (videos, keypoints, truth):
        d.mkdir(parents=True, exist_ok=True)
    n = int(round(seconds * 30.0))
    for k, (name, gait, background) in enumerate(DEMO_CLIPS):
        if (videos / f"{name}.mp4").is_file() and (keypoints / f"{name}.json").is_file():
            continue
        clip = render_gait(gait, n, rng=int(rng) + k, size=size, background=background)
        tmp = out / f".{name}.tmp{os.getpid()}"
        clip.save(tmp)
        os.replace(tmp / "angles.csv", truth / f"{name}.csv")
        os.replace(tmp / "keypoints.json", keypoints / f"{name}.json")
        os.replace(tmp / "video.mp4", videos / f"{name}.mp4")
        shutil.rmtree(tmp, ignore_errors=True)
        logger.info("demo clip '%s': %s, %s background, %d frames", name, gait, background, n)
    return videos, keypoints


def run_demo(
    out_dir: str | os.PathLike[str] = "demo_out",
    *,
    jobs: int = 1,
    rng: int = 0,
    models: tuple[str, ...] = DEFAULT_MODELS,
    overwrite: bool = False,
    progress=None,  # noqa: ANN001
    video_progress=None,  # noqa: ANN001
) -> BatchResult:
    """Make the demo folder in ``out_dir`` and run the whole pipeline on it into ``out_dir/results``.

    Returns
    -------
    BatchResult
        ``index_path`` is ``out_dir/results/index.html``.
    """
    from ._batch import run_folder

    videos, keypoints = make_demo_folder(out_dir, rng=rng)
    return run_folder(videos, Path(out_dir) / "results", init_dir=keypoints, jobs=jobs, rng=rng,
                      models=models, overwrite=overwrite, progress=progress, video_progress=video_progress)
