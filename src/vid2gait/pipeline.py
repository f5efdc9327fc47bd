"""One video to all outputs; a folder of videos to a batch (resume, parallel workers, per-video status).

Outputs (DESIGN.md): per video ``OUT/<name>/`` with ``angles.csv``, ``track.json``, ``tracked.mp4``,
``models/<kind>/``, ``scores.json``, ``synth/<kind>.csv`` and ``.bvh``, ``synth_overlay.mp4``,
``synth_strip.png``, ``plots/*.png``, ``report.html`` and ``result.json`` (written last); per batch
``OUT/summary.json`` and ``OUT/index.html``.

Examples
--------
>>> from vid2gait.pipeline import run_folder
>>> batch = run_folder("videos/", "out/", init_dir="keypoints/", jobs=2)  # doctest: +SKIP
>>> batch.exit_code  # doctest: +SKIP
0
"""

from __future__ import annotations

from ._batch import find_videos, run_folder, versions, video_seed
from ._demo_data import make_demo_folder, run_demo
from ._pipeline_results import BatchResult, VideoResult
from ._pipeline_video import is_done, process_video, shutdown_plotter

__all__ = ["process_video", "run_folder", "VideoResult", "BatchResult", "find_videos", "video_seed",
           "versions", "is_done", "make_demo_folder", "run_demo", "shutdown_plotter"]
