"""tqdm bars for the batch commands (``run``, ``demo``): one per batch, one per video in serial runs."""

from __future__ import annotations

from typing import Any


class BatchBars:
    """Progress callbacks for :func:`vid2gait.pipeline.run_folder` drawn as tqdm bars on stderr."""

    def __init__(self, *, enabled: bool, n_videos: int | None = None) -> None:
        self.enabled = enabled
        self._batch: Any = None
        self._video: Any = None
        self._video_key: tuple[str, str] | None = None
        self._n = n_videos

    def _tqdm(self, **kw: Any) -> Any:
        from tqdm import tqdm

        return tqdm(**{"dynamic_ncols": True, "leave": False, **kw})

    def batch(self, name: str, done: int, total: int) -> None:
        """``progress`` callback: a video finished."""
        if not self.enabled:
            return
        if self._batch is None:
            self._batch = self._tqdm(total=total, desc="videos", unit="video", position=0, leave=True)
        self._batch.set_postfix_str(name, refresh=False)
        self._batch.update(done - self._batch.n)
        if self._video is not None:
            self._video.close()
            self._video = None
            self._video_key = None

    def video(self, name: str, stage: str, done: int, total: int) -> None:
        """``video_progress`` callback: a stage of one video advanced."""
        if not self.enabled:
            return
        if self._video_key != (name, stage):
            if self._video is not None:
                self._video.close()
            unit = "frame" if stage in ("track", "overlay") else "step"
            self._video = self._tqdm(total=max(total, 1), desc=f"{name}: {stage}", unit=unit, position=1)
            self._video_key = (name, stage)
        self._video.update(max(0, done - self._video.n))

    def close(self) -> None:
        for bar in (self._video, self._batch):
            if bar is not None:
                bar.close()
        self._video = self._batch = None
