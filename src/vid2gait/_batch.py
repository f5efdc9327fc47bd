"""A folder of videos to a batch of outputs (the work behind :func:`vid2gait.pipeline.run_folder`).

Every input is processed by :func:`process_video` into ``OUT/<name>/``; a failing input is recorded in
``summary.json`` with its reason and the others go on. Finished folders are kept on a rerun (resume);
per-video seeds derive from the base seed and the video's name, so serial and parallel runs agree.
"""

from __future__ import annotations

import concurrent.futures as cf
import datetime as _dt
import json
import logging
import multiprocessing
import os
import shutil
import time
import zlib
from collections.abc import Callable, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from ._pipeline_results import BatchResult, VideoResult
from ._pipeline_video import (
    DEFAULT_MODELS,
    PendingVideo,
    process_video,
    shutdown_plotter,
    spare_core,
    start_video,
)
from .series import atomic_write_text

__all__ = ["run_folder", "find_videos", "video_seed", "versions", "VIDEO_SUFFIXES"]

logger = logging.getLogger(__name__)

#: File suffixes taken as videos without probing (others are probed with OpenCV).
VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg", ".wmv", ".flv",
                  ".ogv", ".3gp", ".ts", ".mts", ".gif")
_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
_SIDECAR_SUFFIXES = (".json", ".csv", ".txt", ".md", ".html", ".bvh", ".npz", ".py", ".yaml", ".yml")

BatchProgress = Callable[[str, int, int], None]
VideoProgress = Callable[[str, str, int, int], None]


def video_seed(base_seed: int, name: str) -> int:
    """The seed of one video: a hash of the base seed and the video's name (order and jobs independent)."""
    ss = np.random.SeedSequence([int(base_seed) & 0xFFFFFFFF, zlib.crc32(name.encode("utf-8"))])
    return int(ss.generate_state(1)[0])


def versions() -> dict[str, str]:
    """Versions of vid2gait and the libraries that shape its numbers (read without importing them)."""
    from . import __version__

    out = {"vid2gait": __version__}
    for label, dist in (("numpy", "numpy"), ("scipy", "scipy"), ("opencv", "opencv-contrib-python-headless"),
                        ("scikit-learn", "scikit-learn"), ("torch", "torch"), ("kornia", "kornia"),
                        ("matplotlib", "matplotlib")):
        try:
            out[label] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[label] = "not installed"
    if out["opencv"] == "not installed":
        import cv2

        out["opencv"] = cv2.__version__
    return out


def _opencv_opens(path: Path) -> bool:
    import cv2

    cap = cv2.VideoCapture(str(path))
    try:
        return bool(cap.isOpened()) and bool(cap.read()[0])
    finally:
        cap.release()


def find_videos(video_dir: str | os.PathLike[str], *,
                exclude: Sequence[str | os.PathLike[str]] = ()) -> tuple[list[Path], list[Path]]:
    """The inputs of a folder, sorted by name, and the entries that are not inputs.

    Inputs are files with a video suffix (:data:`VIDEO_SUFFIXES`, whatever their content: a corrupt
    one is an input that will fail), other files OpenCV opens and decodes a frame from, and sub-folders
    holding ``.png``/``.jpg`` files (frame folders). Hidden entries, ``exclude`` d paths and sidecar
    files (JSON, CSV, text) are never inputs.

    Raises
    ------
    NotADirectoryError
        If ``video_dir`` is not a folder.
    """
    root = Path(video_dir)
    if not root.is_dir():
        raise NotADirectoryError(f"video folder '{root}' does not exist or is not a folder")
    skip = {Path(p).resolve() for p in exclude}
    inputs: list[Path] = []
    ignored: list[Path] = []
    for p in sorted(root.iterdir(), key=lambda q: q.name):
        if p.name.startswith(".") or p.resolve() in skip:
            continue
        if p.is_dir():
            if any(c.suffix.lower() in _IMAGE_SUFFIXES for c in p.iterdir() if c.is_file()):
                inputs.append(p)
            else:
                ignored.append(p)
        elif p.suffix.lower() in VIDEO_SUFFIXES:
            inputs.append(p)
        elif p.suffix.lower() in _SIDECAR_SUFFIXES or p.suffix.lower() in _IMAGE_SUFFIXES:
            ignored.append(p)
        elif p.is_file() and _opencv_opens(p):
            inputs.append(p)
        else:
            ignored.append(p)
    return inputs, ignored


def _names(inputs: list[Path]) -> list[str]:
    """Output folder names: the stems, with the suffix appended where two inputs share a stem."""
    stems = [p.stem if p.is_file() else p.name for p in inputs]
    out = []
    for p, s in zip(inputs, stems):
        if stems.count(s) > 1 and p.suffix:
            s = f"{s}-{p.suffix.lstrip('.').lower()}"
        out.append(s)
    return out


def _reason(exc: BaseException) -> str:
    msg = str(exc).strip() or repr(exc)
    return f"{type(exc).__name__}: {msg}"


def _failed(task: dict[str, Any], exc: BaseException, seconds: float) -> dict[str, Any]:
    logger.error("'%s' failed: %s", task["path"], _reason(exc))
    logger.debug("traceback of '%s'", task["path"], exc_info=True)
    return VideoResult(name=task["name"], source=str(task["path"]), status="failed", reason=_reason(exc),
                       seed=task["seed"], seconds=seconds).to_dict()


def _video_kwargs(task: dict[str, Any], progress: VideoProgress | None) -> dict[str, Any]:
    name = task["name"]
    cb = None if progress is None else (lambda stage, d, n: progress(name, stage, d, n))
    return {"init": task["init"], "models": task["models"], "n_synth": task["n_synth"], "rng": task["seed"],
            "overwrite": task["overwrite"], "progress": cb, "index_link": "../index.html",
            "background_plots": task["background_plots"], "webm": task["webm"]}


def _one(task: dict[str, Any], progress: VideoProgress | None = None) -> dict[str, Any]:
    """Process one input; never raises for a bad video (the failure is returned as a record)."""
    t0 = time.perf_counter()
    try:
        return process_video(task["path"], task["out"], **_video_kwargs(task, progress)).to_dict()
    except (KeyboardInterrupt, SystemExit, MemoryError):
        raise
    except Exception as exc:  # noqa: BLE001 - any failure of one video is recorded, the batch goes on
        return _failed(task, exc, time.perf_counter() - t0)


def _start(task: dict[str, Any], progress: VideoProgress | None, overlap: bool,
           poll: Callable[[], None]) -> dict[str, Any] | PendingVideo:
    """Start one input in this process: its record when it is done (or failed), else the pending video."""
    t0 = time.perf_counter()
    try:
        started = start_video(task["path"], task["out"], **_video_kwargs(task, progress), overlap=overlap,
                              poll=poll)
    except (KeyboardInterrupt, SystemExit, MemoryError):
        raise
    except Exception as exc:  # noqa: BLE001 - any failure of one video is recorded, the batch goes on
        return _failed(task, exc, time.perf_counter() - t0)
    return started if isinstance(started, PendingVideo) else started.to_dict()


def _finish(task: dict[str, Any], pending: PendingVideo) -> dict[str, Any]:
    t0 = time.perf_counter()
    try:
        return pending.finish().to_dict()
    except (KeyboardInterrupt, SystemExit, MemoryError):
        raise
    except Exception as exc:  # noqa: BLE001 - any failure of one video is recorded, the batch goes on
        return _failed(task, exc, time.perf_counter() - t0)


def _serial(tasks: list[dict[str, Any]], finish: Callable[[dict[str, Any]], None], fail_fast: bool,
            video_progress: VideoProgress | None) -> None:
    """The videos one after the other in this process; each video's figures (and fidelity) are drawn by
    the background plot process while the next one is tracked. A video is finished (report, record) as
    soon as its figures are done, at the latest before the batch ends."""
    pending: list[tuple[dict[str, Any], PendingVideo]] = []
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


def _write_summary(out: Path, records: dict[str, dict[str, Any]], order: list[str], ignored: list[Path],
                   arguments: dict[str, Any], started: str, seconds: float | None) -> dict[str, Any]:
    videos = [records[n] for n in order if n in records]
    doc = {
        "format_version": 1,
        "started": started,
        "seconds": seconds,
        "finished": seconds is not None,
        "n_videos": len(order),
        "n_ok": sum(v["status"] == "ok" for v in videos),
        "n_failed": sum(v["status"] == "failed" for v in videos),
        "versions": versions(),
        "arguments": arguments,
        "videos": videos,
        "ignored": [p.name for p in ignored],
    }
    atomic_write_text(out / "summary.json", json.dumps(doc, indent=1) + "\n")
    return doc


def run_folder(
    video_dir: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    *,
    init_dir: str | os.PathLike[str] | None = None,
    jobs: int = 1,
    overwrite: bool = False,
    fail_fast: bool = False,
    models: Sequence[str] = DEFAULT_MODELS,
    n_synth: int | None = None,
    rng: int = 0,
    progress: BatchProgress | None = None,
    video_progress: VideoProgress | None = None,
    webm: bool = False,
) -> BatchResult:
    """Process every video of a folder: per-video outputs, ``summary.json`` and ``index.html``.

    Parameters
    ----------
    video_dir : path-like
        Folder of video files and frame folders (:func:`find_videos`), processed in sorted order.
    out_dir : path-like
        Batch output folder; each input gets ``out_dir/<name>/`` (:func:`process_video`).
    init_dir : path-like, optional
        Keypoints for an input come from ``init_dir/<name>.json`` when it exists; otherwise the
        tracker initialises automatically.
    jobs : int
        Videos processed at once (spawned worker processes); the outputs do not depend on it.
    overwrite : bool
        Redo videos whose outputs exist (default: keep them, so a killed run resumes).
    fail_fast : bool
        Stop at the first failure; the inputs not yet started are recorded as ``skipped``.
    models : sequence of str
        Model kinds to fit (keys of :data:`vid2gait.models.MODEL_KINDS`).
    n_synth : int, optional
        Frames synthesized per model; default each video's length.
    rng : int
        Base seed; video ``name`` uses :func:`video_seed` ``(rng, name)``.
    progress : callable(name, done, total), optional
        Called once at the start (``name`` empty, ``done`` 0) and when a video finishes (``done``
        videos of ``total``).
    video_progress : callable(name, stage, done, total), optional
        Per-video progress (see :func:`process_video`); from worker processes it arrives through a
        queue, throttled to every 5th step, and is called in this process.
    webm : bool
        Also write WebM copies of the overlay videos, which the reports play in the browser (see
        :func:`process_video`; off by default, VP8 encoding is slow).

    Notes
    -----
    Where a core is spare (``jobs`` videos at once leave one: 2 cores for ``jobs=1``), each video's
    figures are drawn by one background process while the video goes on; the files are the same.

    Returns
    -------
    BatchResult
        ``exit_code`` is 0 when every video is done, else 1.

    Raises
    ------
    NotADirectoryError
        If ``video_dir`` is not a folder.
    ValueError
        If ``jobs`` < 1 or a model kind is unknown.
    """
    t_start = time.perf_counter()
    src, out = Path(video_dir), Path(out_dir)
    jobs = int(jobs)
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1; got {jobs}")
    from .models import MODEL_KINDS

    unknown = [m for m in models if m not in MODEL_KINDS]
    if unknown or not models:
        raise ValueError(f"unknown model kinds {unknown or list(models)}; known kinds: {sorted(MODEL_KINDS)}")
    inputs, ignored = find_videos(src, exclude=[out] + ([init_dir] if init_dir else []))
    for p in ignored:
        logger.info("ignoring '%s': not a video file or a folder of frames", p)
    out.mkdir(parents=True, exist_ok=True)
    for stale in out.glob(".*.partial*"):  # left by a killed run
        logger.info("removing '%s', left by an interrupted run", stale)
        shutil.rmtree(stale, ignore_errors=True)
    names = _names(inputs)
    arguments = {"video_dir": str(src), "out_dir": str(out), "init_dir": None if init_dir is None else
                 str(init_dir), "jobs": jobs, "overwrite": overwrite, "fail_fast": fail_fast,
                 "models": list(models), "n_synth": n_synth, "seed": int(rng), "webm": bool(webm)}
    started = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    tasks: list[dict[str, Any]] = []
    # figures in a background process only where the videos at once leave a core for it
    background = spare_core(min(jobs, max(1, len(inputs))))
    for p, name in zip(inputs, names):
        init = None
        if init_dir is not None and (Path(init_dir) / f"{name}.json").is_file():
            init = str(Path(init_dir) / f"{name}.json")
        elif init_dir is not None and (Path(init_dir) / f"{p.stem}.json").is_file():
            init = str(Path(init_dir) / f"{p.stem}.json")
        tasks.append({"name": name, "path": str(p), "out": str(out / name), "init": init,
                      "models": list(models), "n_synth": n_synth, "seed": video_seed(rng, name),
                      "overwrite": overwrite, "background_plots": background, "webm": bool(webm)})
    records: dict[str, dict[str, Any]] = {}
    _write_summary(out, records, names, ignored, arguments, started, None)
    if progress is not None:
        progress("", 0, len(tasks))

    def finish(rec: dict[str, Any]) -> None:
        records[rec["name"]] = rec
        _write_summary(out, records, names, ignored, arguments, started, None)
        if progress is not None:
            progress(rec["name"], len(records), len(tasks))

    failed = False
    if jobs == 1 or len(tasks) <= 1:
        _serial(tasks, finish, fail_fast, video_progress)
    else:
        ctx = multiprocessing.get_context("spawn")
        threads = max(1, (os.cpu_count() or 1) // jobs)
        manager = ctx.Manager() if video_progress is not None else None
        events = manager.Queue() if manager is not None else None
        pool = cf.ProcessPoolExecutor(max_workers=min(jobs, len(tasks)), mp_context=ctx,
                                      initializer=_init_worker, initargs=(threads,))
        try:
            cb = None if events is None else _QueueProgress(events)
            futures = {pool.submit(_one, t, cb): t for t in tasks}
            pending = set(futures)
            while pending:
                done, pending = cf.wait(pending, timeout=0.25, return_when=cf.FIRST_COMPLETED)
                if events is not None:
                    _drain(events, video_progress)
                for fut in sorted(done, key=lambda f: futures[f]["name"]):
                    t = futures[fut]
                    try:
                        rec = fut.result()
                    except cf.CancelledError:
                        continue
                    except Exception as exc:  # noqa: BLE001 - a worker that died (e.g. killed) is recorded
                        rec = VideoResult(name=t["name"], source=t["path"], status="failed", seed=t["seed"],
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
    first_fail = next((n for n in names if records.get(n, {}).get("status") == "failed"), None)
    for t in tasks:
        if t["name"] not in records:
            records[t["name"]] = VideoResult(
                name=t["name"], source=t["path"], status="skipped", seed=t["seed"],
                reason=f"not run: --fail-fast stopped the batch after '{first_fail}' failed").to_dict()
    seconds = time.perf_counter() - t_start
    doc = _write_summary(out, records, names, ignored, arguments, started, seconds)
    from .render import write_index

    write_index(out, doc)
    return BatchResult(out_dir=out, videos=tuple(VideoResult.from_dict(records[n]) for n in names),
                       ignored=tuple(p.name for p in ignored), seconds=seconds)
