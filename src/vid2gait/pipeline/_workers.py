"""How a batch runs its videos: one after the other in this process (figures drawn in the background
while the next video is tracked) or in spawned worker processes. A failing video becomes a record."""

from __future__ import annotations

import concurrent.futures as cf
import logging
import multiprocessing
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ._options import PipelineOptions
from ._pending import PendingVideo
from ._plotter import shutdown_plotter
from ._results import VideoResult
from ._video import process_video, start_video

__all__ = ["Task", "run_serial", "run_parallel", "VideoProgress"]

logger = logging.getLogger(__name__)

#: Per-video progress of a batch: ``video_progress(name, stage, done, total)``.
VideoProgress = Callable[[str, str, int, int], None]

#: A video's record (``VideoResult.to_dict()``) handed to the batch as it finishes.
Finish = Callable[[dict[str, Any]], None]


@dataclass(frozen=True)
class Task:
    """One input of a batch (picklable, for worker processes): its options carry the video's own seed."""

    name: str
    path: str
    out: str
    init: str | None
    options: PipelineOptions

    @property
    def seed(self) -> int:
        return self.options.rng


def _reason(exc: BaseException) -> str:
    msg = str(exc).strip() or repr(exc)
    return f"{type(exc).__name__}: {msg}"


def _failed(task: Task, exc: BaseException, seconds: float) -> dict[str, Any]:
    logger.error("'%s' failed: %s", task.path, _reason(exc))
    logger.debug("traceback of '%s'", task.path, exc_info=True)
    return VideoResult(name=task.name, source=str(task.path), status="failed", reason=_reason(exc),
                       seed=task.seed, seconds=seconds).to_dict()


def _video_kwargs(task: Task, progress: VideoProgress | None) -> dict[str, Any]:
    name = task.name
    cb = None if progress is None else (lambda stage, d, n: progress(name, stage, d, n))
    return {"options": task.options, "init": task.init, "progress": cb, "index_link": "../index.html"}


def _one(task: Task, progress: VideoProgress | None = None) -> dict[str, Any]:
    """Process one input; never raises for a bad video (the failure is returned as a record)."""
    t0 = time.perf_counter()
    try:
        return process_video(task.path, task.out, **_video_kwargs(task, progress)).to_dict()
    except (KeyboardInterrupt, SystemExit, MemoryError):
        raise
    except Exception as exc:  # noqa: BLE001 - any failure of one video is recorded, the batch goes on
        return _failed(task, exc, time.perf_counter() - t0)


def _start(task: Task, progress: VideoProgress | None, overlap: bool,
           poll: Callable[[], None]) -> dict[str, Any] | PendingVideo:
    """Start one input in this process: its record when it is done (or failed), else the pending video."""
    t0 = time.perf_counter()
    try:
        started = start_video(task.path, task.out, **_video_kwargs(task, progress), overlap=overlap,
                              poll=poll)
    except (KeyboardInterrupt, SystemExit, MemoryError):
        raise
    except Exception as exc:  # noqa: BLE001 - any failure of one video is recorded, the batch goes on
        return _failed(task, exc, time.perf_counter() - t0)
    return started if isinstance(started, PendingVideo) else started.to_dict()


def _finish(task: Task, pending: PendingVideo) -> dict[str, Any]:
    t0 = time.perf_counter()
    try:
        return pending.finish().to_dict()
    except (KeyboardInterrupt, SystemExit, MemoryError):
        raise
    except Exception as exc:  # noqa: BLE001 - any failure of one video is recorded, the batch goes on
        return _failed(task, exc, time.perf_counter() - t0)


def run_serial(tasks: list[Task], finish: Finish, fail_fast: bool,
            video_progress: VideoProgress | None) -> None:
    """The videos one after the other in this process; each video's figures (and fidelity) are drawn by
    the background plot process while the next one is tracked. A video is finished (report, record) as
    soon as its figures are done, at the latest before the batch ends."""
    pending: list[tuple[Task, PendingVideo]] = []
    state = {"failed": False, "settling": False}

    def settle(block: bool) -> None:
        if state["settling"]:  # a finish polls no one
            return
        state["settling"] = True
        try:
            while pending and (block or pending[0][1].ready()):
                t, p = pending.pop(0)
                rec = _finish(t, p)
                finish(rec)
                state["failed"] = state["failed"] or rec["status"] == "failed"
        finally:
            state["settling"] = False

    try:
        for i, t in enumerate(tasks):
            if state["failed"] and fail_fast:
                break
            started = _start(t, video_progress, i + 1 < len(tasks), lambda: settle(False))
            if isinstance(started, PendingVideo):
                pending.append((t, started))
                if not started.plotter.background:
                    settle(True)
            else:
                finish(started)
                state["failed"] = state["failed"] or started["status"] == "failed"
        settle(True)
    except BaseException:
        # interrupted (or killed, as far as Python sees it): the videos whose own work is done are
        # finished (their figures are being drawn); the video under way is not (it is redone next time)
        try:
            settle(True)
        finally:
            for _, p in pending:
                p.abandon()
        raise
    finally:
        shutdown_plotter()


class _QueueProgress:
    """Picklable per-video progress for worker processes: events go through a manager queue to the
    parent, which calls the user's callback (throttled to stage changes and every 5th step)."""

    def __init__(self, queue: Any) -> None:
        self.queue = queue
        self._last: tuple[str, str] | None = None

    def __call__(self, name: str, stage: str, done: int, total: int) -> None:
        if (name, stage) != self._last or done >= total or done % 5 == 0:
            self._last = (name, stage)
            self.queue.put((name, stage, done, total))


def _drain(queue: Any, callback: VideoProgress | None) -> None:
    import queue as _queue

    while True:
        try:
            event = queue.get_nowait()
        except (_queue.Empty, EOFError, OSError):
            return
        if callback is not None:
            callback(*event)


def _init_worker(threads: int) -> None:
    """Spawned worker: share the cores among the workers (OpenMP and OpenCV threads). torch is not
    imported: the pipeline does not use it, and importing it cost each worker seconds."""
    os.environ.setdefault("OMP_NUM_THREADS", str(threads))
    try:
        import cv2

        cv2.setNumThreads(threads)
    except ImportError:  # pragma: no cover
        pass


def run_parallel(tasks: list[Task], finish: Finish, fail_fast: bool,
              video_progress: VideoProgress | None, jobs: int) -> None:
    """The videos in ``jobs`` spawned worker processes; records arrive as videos finish."""
    ctx = multiprocessing.get_context("spawn")
    threads = max(1, (os.cpu_count() or 1) // jobs)
    manager = ctx.Manager() if video_progress is not None else None
    events = manager.Queue() if manager is not None else None
    pool = cf.ProcessPoolExecutor(max_workers=min(jobs, len(tasks)), mp_context=ctx,
                                  initializer=_init_worker, initargs=(threads,))
    failed = False
    try:
        cb = None if events is None else _QueueProgress(events)
        futures = {pool.submit(_one, t, cb): t for t in tasks}
        pending = set(futures)
        while pending:
            done, pending = cf.wait(pending, timeout=0.25, return_when=cf.FIRST_COMPLETED)
            if events is not None:
                _drain(events, video_progress)
            for fut in sorted(done, key=lambda f: futures[f].name):
                t = futures[fut]
                try:
                    rec = fut.result()
                except cf.CancelledError:
                    continue
                except Exception as exc:  # noqa: BLE001 - a worker that died (e.g. killed) is recorded
                    rec = VideoResult(name=t.name, source=t.path, status="failed", seed=t.seed,
                                      reason=f"worker process failed: {_reason(exc)}").to_dict()
                finish(rec)
                if rec["status"] == "failed" and fail_fast and not failed:
                    failed = True
                    for f in futures:
                        f.cancel()
    except BaseException:  # interrupted: drop the queued videos, do not wait for them
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    finally:
        if manager is not None:
            manager.shutdown()
    pool.shutdown()
