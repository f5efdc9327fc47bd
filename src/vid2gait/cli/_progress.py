"""tqdm bars for the batch commands (``run``, ``demo``): one per batch, one per video being processed."""

from __future__ import annotations

from typing import Any


class BatchBars:
    """Progress callbacks for :func:`vid2gait.pipeline.run_folder` drawn as tqdm bars on stderr.

    One bar counts finished videos; each video being processed (several with ``--jobs``) has its own bar
    for the current stage (frames while tracking and drawing, steps otherwise).
    """

    def __init__(self, *, enabled: bool) -> None:
        self.enabled = enabled
        self._batch: Any = None
        self._videos: dict[str, tuple[Any, str, int]] = {}

    def _tqdm(self, **kw: Any) -> Any:
        from tqdm import tqdm

        return tqdm(**{"dynamic_ncols": True, "leave": False, **kw})

    def batch(self, name: str, done: int, total: int) -> None:
        """``progress`` callback: a video finished."""
        if not self.enabled:
            return
        if self._batch is None:
            self._batch = self._tqdm(total=total, desc="videos", unit="video", position=0, leave=True)
        if name:
            self._batch.set_postfix_str(name, refresh=False)
        self._batch.update(done - self._batch.n)
        bar = self._videos.pop(name, None)
        if bar is not None:
            bar[0].close()

    def video(self, name: str, stage: str, done: int, total: int) -> None:
        """``video_progress`` callback: a stage of one video advanced."""
        if not self.enabled:
            return
        unit = "frame" if stage in ("initialise", "track", "overlay") else "step"
        if name not in self._videos:
            used = {p for _, _, p in self._videos.values()}
            pos = next(p for p in range(1, len(used) + 2) if p not in used)
            self._videos[name] = (self._tqdm(total=max(total, 1), desc=f"{name}: {stage}", unit=unit,
                                             position=pos), stage, pos)
        bar, current, pos = self._videos[name]
        if current != stage:
            bar.reset(total=max(total, 1))
            bar.unit = unit
            bar.set_description_str(f"{name}: {stage}", refresh=False)
            self._videos[name] = (bar, stage, pos)
        bar.update(max(0, done - bar.n))

    def close(self) -> None:
        for bar, _, _ in self._videos.values():
            bar.close()
        self._videos.clear()
        if self._batch is not None:
            self._batch.close()
            self._batch = None
