"""One video to every output of DESIGN.md (the work behind :func:`vid2gait.pipeline.process_video`)."""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import json
import logging
import multiprocessing
import multiprocessing.util
import os
import shutil
import sys
import threading
import time
import types
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._gaitstats import flatten_scores, longest_finite_run
from ._pipeline_results import VideoResult
from .errors import SequenceTooShortError, Vid2GaitError
from .series import AngleSeries, atomic_replace_dir, atomic_write_text

__all__ = ["process_video", "start_video", "PendingVideo", "RESULT_FILE", "is_done", "spare_core",
           "shutdown_plotter"]

logger = logging.getLogger(__name__)

#: Written last into a finished video folder; its presence marks the folder as done.
RESULT_FILE = "result.json"

Progress = Callable[[str, int, int], None]


def is_done(out_dir: str | os.PathLike[str]) -> bool:
    """True when ``out_dir`` holds a finished video's outputs (its ``result.json``)."""
    return (Path(out_dir) / RESULT_FILE).is_file()


def _gaussian(model: object, kind: str) -> bool:
    inp = getattr(model, "input", None)
    if isinstance(inp, str):
        return inp == "gaussian"
    return "gauss" in kind or kind == "lds"


#: Models fitted when none are named: the paper's pair (same AR dynamics, Gaussian vs ICA input) and
#: the Gaussian subspace LDS.
DEFAULT_MODELS: tuple[str, ...] = ("ar-ica", "ar-gauss", "lds")

#: Gaussian twin of each non-Gaussian kind (same dynamics, Gaussian input).
_GAUSSIAN_TWIN = {"ar-ica": "ar-gauss", "lds-ica": "lds", "dynica": "ar-gauss"}


def overlay_pair(fitted: dict[str, object]) -> tuple[str | None, str | None]:
    """The (Gaussian, non-Gaussian) kinds shown side by side in the synthesis overlay.

    A non-Gaussian model is paired with its Gaussian twin of the same dynamics when both were fitted
    (``ar-ica`` with ``ar-gauss``, as in the seed paper's figures), so that the panels differ only in the
    input density; otherwise the first Gaussian-input and the first non-Gaussian-input model.
    """
    for non_gauss, gauss in _GAUSSIAN_TWIN.items():
        if non_gauss in fitted and gauss in fitted:
            return gauss, non_gauss
    g = next((k for k in fitted if _gaussian(fitted[k], k)), None)
    ng = next((k for k in fitted if not _gaussian(fitted[k], k)), None)
    return g, ng


def _stage(progress: Progress | None, name: str, done: int, total: int) -> None:
    if progress is not None:
        progress(name, done, total)


def _track_summary(track: Any, video: Any, seconds: float) -> dict[str, Any]:
    conf = np.asarray(track.confidence, dtype=float)
    res = np.asarray(track.residuals, dtype=float)
    info = track.info or {}
    n = track.n_frames
    out = {
        "frames": n,
        "fps": float(video.fps),
        "duration (s)": n / float(video.fps),
        "frame size": "x".join(str(v) for v in track.frame_size),
        "facing": track.angles.facing,
        "lost frames": int(np.sum(track.lost)),
        "mean confidence": float(np.nanmean(conf)) if n else None,
        "median residual (grey levels)": float(np.nanmedian(res)) if np.isfinite(res).any() else None,
        "init": info.get("init_method", info.get("init")),
        "tracking seconds": seconds,
        "tracking speed (frames/s)": n / seconds if seconds > 0 else None,
    }
    if "yaw_deg" in info:
        out["yaw (deg)"] = info["yaw_deg"]
    return {k: v for k, v in out.items() if v is not None}


#: Trees of the fidelity classifier in the pipeline: its AUCs equal those of 100 trees within their spread
#: over fold seeds (``fidelity_auc``'s notes), at a third of the cost.
FIDELITY_TREES = 30


def _fidelity(original: AngleSeries, synth: AngleSeries, rng: int) -> dict[str, Any] | None:
    try:
        from .evaluate import fidelity_auc  # type: ignore[attr-defined]
    except ImportError:
        return None
    auc = fidelity_auc(original, synth, rng=rng, n_trees=FIDELITY_TREES)
    if isinstance(auc, Mapping):
        return dict(auc)
    return {"auc": float(auc)}


def _with_constants(s: AngleSeries, const: Mapping[str, float], names: Sequence[str]) -> AngleSeries:
    """``s`` with the ``const`` joints added back as constant columns, in the order of ``names``."""
    if not const:
        return s
    cols = [np.full(s.n_frames, const[j]) if j in const else s.column(j) for j in names]
    return s.with_values(np.column_stack(cols), joint_names=tuple(names))


# ---- figures (and the fidelity), computed inline or by one background process ----------------------

#: One job: the name of a :mod:`vid2gait.render` function (or of :data:`_TASKS`), its positional and
#: keyword arguments.
PlotJob = tuple[str, tuple[Any, ...], dict[str, Any]]

#: What one submission gave: the warnings it raised, the seconds it took (where it ran), its return values.
JobsDone = tuple[list[tuple[type[Warning], str]], float, list[Any]]


def _fidelities(series: AngleSeries, synth: dict[str, AngleSeries],
                seeds: dict[str, int]) -> dict[str, tuple[dict[str, Any] | None, str | None]]:
    """Fidelity of each synthesis against the tracked ``series``: kind to (result or None, note or None)."""
    out: dict[str, tuple[dict[str, Any] | None, str | None]] = {}
    for kind, sim in synth.items():
        try:
            out[kind] = (_fidelity(series, sim.select(series.joint_names), seeds[kind]), None)
        except (Vid2GaitError, ValueError) as exc:
            out[kind] = (None, f"fidelity of {kind} not measured: {exc}")
    return out


#: Jobs that are not figures.
_TASKS: dict[str, Callable[..., Any]] = {"fidelities": _fidelities}


def _draw(jobs: Sequence[PlotJob]) -> JobsDone:
    """Run ``jobs``; return the warnings they raised, the seconds taken (in the process that ran them) and
    what each returned."""
    from . import render

    t0 = time.perf_counter()
    results = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for name, args, kwargs in jobs:
            fn = _TASKS[name] if name in _TASKS else getattr(render, name)
            results.append(fn(*args, **kwargs))
    return [(w.category, str(w.message)) for w in caught], time.perf_counter() - t0, results


def _exit_with_parent(parent: int) -> None:
    """Watch the parent process; end this one when it is gone (a killed run leaves no plot process)."""
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(0)


def _warm_plot_process() -> None:
    """Initializer of the plot process: import what drawing needs while the parent tracks."""
    threading.Thread(target=_exit_with_parent, args=(os.getppid(),), daemon=True).start()
    from matplotlib.backends import backend_agg  # noqa: F401
    from matplotlib.figure import Figure

    from . import render  # noqa: F401

    Figure()
    _warm_layouts()


def _warm_layouts() -> None:
    """Draw the pipeline's usual figure layouts once, to a throwaway folder: the plot process keeps
    their emptied figures (``render._plots``), so even the first video's figures reuse them (per video,
    1260 -> 944 ms of drawing, process time). This runs while the parent tracks the first video."""
    import tempfile

    from . import render
    from .conventions import JOINT_NAMES

    t = np.arange(60) / 30.0
    values = np.column_stack([0.3 * np.sin(2 * np.pi * t + k) for k in range(len(JOINT_NAMES))])
    series = AngleSeries(values, 30.0, joint_names=JOINT_NAMES)
    sources = {f"source {j + 1}": values[:, j] for j in range(len(JOINT_NAMES))}
    try:
        with tempfile.TemporaryDirectory(prefix="vid2gait-warm-") as d, warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = Path(d)
            render.plot_angles([series, series, series], out / "a.png", labels=["a", "b", "c"])
            render.plot_histograms(sources, out / "h.png")
            render.plot_spectra({"a": series, "b": series, "c": series}, out / "s.png")
            render.plot_cyclograms({"a": series, "b": series, "c": series}, out / "c.png")
    except Exception as exc:  # noqa: BLE001 - a warm-up only: the real figures report their own errors
        logger.debug("plot warm-up failed: %s", exc)


_POOL: cf.ProcessPoolExecutor | None = None
_POOL_LOCK = threading.Lock()


@contextlib.contextmanager
def _without_main_module() -> Iterator[None]:
    """Hide ``__main__`` while the plot process starts, so that the spawned interpreter does not re-run
    the caller's script (an unguarded script calling :func:`process_video` would otherwise run again in
    the child); the plot process needs nothing from it."""
    main = sys.modules.get("__main__")
    sys.modules["__main__"] = types.ModuleType("__main__")
    try:
        yield
    finally:
        if main is not None:
            sys.modules["__main__"] = main


def _plot_pool() -> cf.ProcessPoolExecutor:
    global _POOL
    with _POOL_LOCK:
        if _POOL is None:
            pool = cf.ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                                          initializer=_warm_plot_process)
            with _without_main_module():  # the first submit starts the process
                pool.submit(int)
            # in a multiprocessing child, stop it before the child's exit joins its children (which
            # would wait for ever on a live pool's process), and before the pool's own queues are
            # closed by their exit finalizers (priority 10: a sentinel put after that never arrives,
            # and the shutdown waits for ever on a worker blocked reading its queue)
            multiprocessing.util.Finalize(None, shutdown_plotter, exitpriority=100)
            _POOL = pool
        return _POOL


def shutdown_plotter() -> None:
    """Stop the background plot process, if one was started (a later video starts a new one)."""
    global _POOL
    with _POOL_LOCK:
        pool, _POOL = _POOL, None
    if pool is not None:
        pool.shutdown(wait=True, cancel_futures=True)


def spare_core(jobs: int = 1) -> bool:
    """True when this process may use one more core than ``jobs`` videos at once need (2+ cores each)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        cores = os.cpu_count() or 1
    return cores >= 2 * max(1, int(jobs))


class _Plotter:
    """Runs the figure jobs of one video inline, or in the background process while the video goes on.

    Both give the same files: the same functions on the same data. Warnings raised while drawing are
    raised again here (inline: at once; background: when the figures are collected by :meth:`wait`),
    or, with ``collect``, kept in :attr:`caught` in the order the jobs were submitted (the same whether
    they ran inline or in the background). A background process that died is replaced by running its
    jobs inline.
    """

    def __init__(self, background: bool, *, collect: bool = False) -> None:
        # a daemonic process (a multiprocessing.Pool worker) may not start processes of its own
        self.background = background and not multiprocessing.current_process().daemon
        self.collect = collect
        self.seconds_waited = 0.0
        self.seconds_drawing = 0.0
        self.caught: list[tuple[type[Warning], str]] = []
        self._slots: list[tuple[cf.Future[Any] | None, list[PlotJob], JobsDone | None]] = []
        self._collected = 0

    @staticmethod
    def _warn(caught: list[tuple[type[Warning], str]]) -> None:
        for category, message in caught:
            warnings.warn(message, category, stacklevel=3)

    def submit(self, jobs: list[PlotJob], *, inline: bool = False) -> int:
        """Run ``jobs`` now (inline, or ``inline=True``) or queue them to the background process.

        Returns the submission's number, for :meth:`results`.
        """
        if jobs and self.background and not inline:
            try:
                fut = _plot_pool().submit(_draw, jobs)
            except (RuntimeError, OSError, cf.BrokenExecutor) as exc:  # cannot start a process here
                logger.info("figures drawn inline: no background plot process (%s)", exc)
                shutdown_plotter()
                self.background = False
            else:
                self._slots.append((fut, jobs, None))
                return len(self._slots) - 1
        t0 = time.perf_counter()
        done = _draw(jobs) if jobs else ([], 0.0, [])
        if not inline:  # figures drawn here instead of in the background (``inline`` work is the caller's)
            self.seconds_waited += time.perf_counter() - t0
        self._slots.append((None, jobs, done))
        if not self.collect:
            self._warn(done[0])
        return len(self._slots) - 1

    def ready(self) -> bool:
        """True when every job submitted so far has run (:meth:`wait` would not block)."""
        return all(fut is None or fut.done() for fut, _, _ in self._slots)

    def wait(self, *, steal: bool = False) -> None:
        """Block until every submitted job has run; re-raise (or collect) their warnings.

        With ``steal``, submissions the background process has not started yet are taken back and run
        here meanwhile (latest first), so that both processes draw the last figures.
        """
        t0 = time.perf_counter()
        while steal:  # one at a time: the background meanwhile takes the next from the front
            open_ = [i for i in range(self._collected, len(self._slots)) if self._slots[i][2] is None]
            fut, jobs, _ = self._slots[open_[-1]] if open_ else (None, [], None)
            if fut is None or not fut.cancel():  # nothing left, or the background has it already
                break
            self._slots[open_[-1]] = (fut, jobs, _draw(jobs))
        for i in range(self._collected, len(self._slots)):
            fut, jobs, done = self._slots[i]
            if done is None:
                assert fut is not None and not fut.cancelled()
                try:
                    done = fut.result()
                except cf.BrokenExecutor as exc:
                    logger.warning("the background plot process stopped (%s); drawing its figures here", exc)
                    shutdown_plotter()
                    done = _draw(jobs)
                self.seconds_drawing += done[1]
                self._slots[i] = (fut, jobs, done)
                if not self.collect:
                    self._warn(done[0])
            elif fut is not None and fut.cancelled() and not self.collect:  # taken back (steal)
                self._warn(done[0])
            if self.collect:
                self.caught += done[0]
        self._collected = len(self._slots)
        self.seconds_waited += time.perf_counter() - t0

    def results(self, slot: int) -> list[Any]:
        """What the jobs of submission ``slot`` returned (after :meth:`wait`)."""
        done = self._slots[slot][2]
        if done is None:
            raise RuntimeError(f"submission {slot} has not been collected; call wait() first")
        return done[2]

    def abandon(self) -> None:
        """On failure: drop queued jobs and wait (briefly) for one being drawn into the folder."""
        futs = [f for f, _, d in self._slots if f is not None and d is None]
        for fut in futs:
            fut.cancel()
        running = [f for f in futs if not f.cancelled()]
        if running:
            cf.wait(running, timeout=30)
        self._slots = []
        self._collected = 0


def _stride(series: AngleSeries) -> float | None:
    from .evaluate import stride_frequency

    try:
        return float(stride_frequency(series).frequency_hz)
    except (Vid2GaitError, ValueError):
        return None


def process_video(
    path: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    *,
    init: object = None,
    models: Sequence[str] = DEFAULT_MODELS,
    n_synth: int | None = None,
    rng: int = 0,
    overwrite: bool = False,
    progress: Progress | None = None,
    index_link: str | None = None,
    background_plots: bool | None = None,
    webm: bool = False,
) -> VideoResult:
    """Track one video, fit gait models, synthesize gaits, and write every output of DESIGN.md.

    Outputs in ``out_dir``: ``angles.csv``, ``track.json``, ``tracked.mp4``, ``models/<kind>/``,
    ``scores.json``, ``synth/<kind>.csv`` and ``synth/<kind>.bvh``, ``synth_overlay.mp4`` (original |
    Gaussian | non-Gaussian), with ``webm`` also ``tracked.webm`` and ``synth_overlay.webm``,
    ``synth_strip.png``, ``plots/*.png``, ``report.html`` and, last,
    ``result.json``. The folder is built under a temporary name next to ``out_dir`` and renamed into
    place when complete, so a crash never leaves a half-finished ``out_dir``.

    Parameters
    ----------
    path : path-like
        A video file or a folder of frames (:func:`vid2gait.video.read_video`).
    out_dir : path-like
        The video's output folder.
    init : Keypoints or path-like, optional
        Initial pose (a keypoints JSON); default automatic initialisation.
    models : sequence of str
        Keys of :data:`vid2gait.models.MODEL_KINDS` to fit. The overlay shows a Gaussian-input and a
        non-Gaussian-input model among them, twins of the same dynamics when both are fitted
        (:func:`overlay_pair`).
    n_synth : int, optional
        Frames to synthesize per model; default the number of tracked frames.
    rng : int
        Seed of every random draw (model fits and syntheses); the same seed gives the same outputs.
    overwrite : bool
        Redo a video whose outputs already exist (otherwise they are kept and returned).
    progress : callable(stage, done, total), optional
        Called as the work advances; ``stage`` is one of read, track, overlay, models, synth, plots,
        report.
    index_link : str, optional
        Relative link from the report to a batch ``index.html``.
    background_plots : bool, optional
        Draw the figures in a background process (one, started once and kept for later videos; see
        :func:`shutdown_plotter`) while this one measures fidelity and encodes the synthesis overlay.
        The files are the same either way. Default: where a core is spare (:func:`spare_core`).
    webm : bool
        Also write ``tracked.webm`` and ``synth_overlay.webm`` (VP8), which browsers play, and show them
        in the report. Off by default: VP8 encodes 6-7 times slower than the mp4 files' ``mp4v``
        (measured: +0.7 s per second of 320x240 video on a busy 2-core machine, where the whole video
        took about 3 s per second).

    Returns
    -------
    VideoResult
        ``status='ok'``. ``resumed=True`` when finished outputs were found and kept.

    Raises
    ------
    VideoReadError
        If the video cannot be read.
    SequenceTooShortError
        If the clip is too short to fit any of the models.
    Vid2GaitError
        Other failures (tracking could not start, no model could be fitted ...).
    """
    started = start_video(path, out_dir, init=init, models=models, n_synth=n_synth, rng=rng,
                          overwrite=overwrite, progress=progress, index_link=index_link,
                          background_plots=background_plots, webm=webm)
    return started if isinstance(started, VideoResult) else started.finish()


def start_video(
    path: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    *,
    init: object = None,
    models: Sequence[str] = DEFAULT_MODELS,
    n_synth: int | None = None,
    rng: int = 0,
    overwrite: bool = False,
    progress: Progress | None = None,
    index_link: str | None = None,
    background_plots: bool | None = None,
    webm: bool = False,
    overlap: bool = False,
    poll: Callable[[], None] | None = None,
) -> VideoResult | PendingVideo:
    """The work of :func:`process_video` that needs this process; the rest is left to a background one.

    Tracks, fits, synthesizes and writes the overlays, and queues the figures (and, with ``overlap``,
    the fidelity) to the background plot process. The video is finished (report, ``result.json``, its
    folder renamed into place) by :meth:`PendingVideo.finish`, which a batch calls once the next video
    has started, so that one video's figures are drawn while the next one is tracked. Parameters as
    :func:`process_video`, and:

    Parameters
    ----------
    overlap : bool
        The caller has more work for this process before it finishes this video: the fidelity is
        measured in the background too (else here, while the figures are drawn).
    poll : callable, optional
        Called now and then (between stages, every 10 tracked frames): a batch finishes there the
        earlier videos whose figures are done.

    Returns
    -------
    VideoResult or PendingVideo
        A :class:`VideoResult` (``resumed=True``) when finished outputs were found and kept.
    """
    path, out = Path(path), Path(out_dir)
    if not models:
        raise ValueError("process_video needs at least one model kind; got none")
    from .models import MODEL_KINDS

    unknown = [m for m in models if m not in MODEL_KINDS]
    if unknown:
        raise ValueError(f"unknown model kinds {unknown}; known kinds: {sorted(MODEL_KINDS)}")
    seed = int(rng)
    if is_done(out) and not overwrite:
        doc = json.loads((out / RESULT_FILE).read_text(encoding="utf-8"))
        logger.info("'%s' is already done; keeping it (use overwrite=True to redo)", out)
        return VideoResult.from_dict({**doc, "resumed": True})
    tmp = out.with_name(f".{out.name}.partial{os.getpid()}")
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    try:
        background = spare_core() if background_plots is None else bool(background_plots)
        plotter = _Plotter(background, collect=True)
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                pending = _steps(path, tmp, out, plotter, init=init, models=list(models), n_synth=n_synth,
                                 seed=seed, progress=progress, index_link=index_link, webm=bool(webm),
                                 overlap=bool(overlap) and plotter.background, poll=poll)
            pending.caught = [(w.category, str(w.message)) for w in caught]
        except BaseException:
            plotter.abandon()
            raise
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return pending


def _warning_notes(caught: Sequence[tuple[type[Warning], str]]) -> list[str]:
    seen: dict[str, None] = {}
    for category, message in caught:
        seen.setdefault(f"{category.__name__}: {message}", None)
    for msg in seen:
        logger.warning("%s", msg)
    return list(seen)


class PendingVideo:
    """A video whose work in this process is done; its figures may still be drawn in the background.

    Holds only what the report needs (no frames). :meth:`finish` waits for the figures, writes
    ``scores.json``, ``report.html`` and ``result.json`` and renames the folder into place; until then
    the video is not done (a run killed meanwhile redoes it).
    """

    def __init__(self, *, tmp: Path, out: Path, plotter: _Plotter, progress: Progress | None,
                 fidelity_slot: int, fidelity_inline_s: float | None, report: dict[str, Any],
                 scores_doc: dict[str, Any], result: dict[str, Any], stages: dict[str, float],
                 notes: list[str], seconds: float) -> None:
        self.tmp, self.out, self.plotter, self.progress = tmp, out, plotter, progress
        self.fidelity_slot, self.fidelity_inline_s = fidelity_slot, fidelity_inline_s
        self.report, self.scores_doc, self.result = report, scores_doc, result
        self.stages, self.notes, self.seconds = stages, notes, seconds
        self.caught: list[tuple[type[Warning], str]] = []  # warnings of this process's steps, in order

    @property
    def name(self) -> str:
        return self.out.name

    def ready(self) -> bool:
        """True when the background has drawn everything (:meth:`finish` would not wait)."""
        return self.plotter.ready()

    def abandon(self) -> None:
        """Give the video up: drop its queued figures and its temporary folder."""
        self.plotter.abandon()
        shutil.rmtree(self.tmp, ignore_errors=True)

    def finish(self) -> VideoResult:
        """Wait for the figures, write the report and ``result.json``, rename the folder into place."""
        t0 = time.perf_counter()
        try:
            # warnings raised from here on are not this video's steps' (nor those of a video this may
            # be called in the middle of): recorded, logged, kept out of every report
            with warnings.catch_warnings(record=True) as late:
                warnings.simplefilter("always")
                result = self._finish(t0)
            for w in late:
                logger.info("'%s' report: %s: %s", self.name, w.category.__name__, w.message)
            atomic_replace_dir(self.tmp, self.out)
        except BaseException:
            self.abandon()
            raise
        return result

    def _finish(self, t0: float) -> VideoResult:
        from . import render
        from .models._base import _jsonable

        plotter, stages, notes, tmp = self.plotter, self.stages, list(self.notes), self.tmp
        plotter.wait(steal=True)
        fidelity: dict[str, Any] = {}
        for kind, (fid, note) in plotter.results(self.fidelity_slot)[0].items():
            if note is not None:
                notes.append(note)
            if fid is not None:
                fidelity[kind] = fid
        doc = self.scores_doc
        doc = {"scores": doc["scores"], "models": doc["models"], "fidelity": fidelity,
               "fitted_on": doc["fitted_on"]}
        atomic_write_text(tmp / "scores.json", json.dumps(_jsonable(doc), indent=1) + "\n")
        _stage(self.progress, "plots", 3, 3)
        stages["plots"] = plotter.seconds_waited  # time this process spent on figures (drawing or waiting)
        if plotter.background:
            stages["plots (background)"] = plotter.seconds_drawing
        if self.fidelity_inline_s is not None:
            stages["fidelity"] = self.fidelity_inline_s
        else:  # measured in the background meanwhile (its seconds are part of "plots (background)")
            stages["fidelity"] = 0.0
        t1 = time.perf_counter()
        _stage(self.progress, "report", 0, 1)
        notes += _warning_notes(self.caught + plotter.caught)
        render.write_report(tmp, title=self.name, notes=notes, fidelity=fidelity or None, **self.report)
        stages["report"] = time.perf_counter() - t1
        _stage(self.progress, "report", 1, 1)
        result = VideoResult(**self.result, seconds=self.seconds + time.perf_counter() - t0,
                             stage_seconds=stages, fidelity=fidelity, notes=notes)
        result.save(tmp / RESULT_FILE)
        return result


def _steps(path: Path, tmp: Path, out: Path, plotter: _Plotter, *, init: object, models: list[str],
           n_synth: int | None, seed: int, progress: Progress | None, index_link: str | None,
           webm: bool, overlap: bool, poll: Callable[[], None] | None) -> PendingVideo:
    from . import render
    from .keypoints import Keypoints, read_keypoints
    from .track import track_video  # type: ignore[attr-defined]
    from .video import read_video

    def _poll() -> None:
        if poll is not None:
            poll()

    name = out.name
    t_all = time.perf_counter()
    if plotter.background:
        _plot_pool()  # starts (once) the plot process, which imports matplotlib while this one tracks
    stages: dict[str, float] = {}
    notes: list[str] = []
    t0 = time.perf_counter()
    _stage(progress, "read", 0, 1)
    video = read_video(path)
    stages["read"] = time.perf_counter() - t0
    if video.n_frames < 2:
        raise SequenceTooShortError(
            f"'{path}' has {video.n_frames} frame; tracking needs at least 2 (a gait needs many more)")
    w, h = video.frame_size
    if init is not None and not isinstance(init, Keypoints):
        init = read_keypoints(init, frame_size=(w, h))  # type: ignore[arg-type]
    _poll()

    def track_progress(done: int, total: int) -> None:
        _stage(progress, "track", done, total)
        if done % 10 == 0:
            _poll()

    t0 = time.perf_counter()
    track = track_video(video, init=init,
                        progress=None if progress is None and poll is None else track_progress)
    stages["track"] = time.perf_counter() - t0
    track.save(tmp)
    _stage(progress, "plots", 0, 3)
    plotter.submit([("plot_angles", (track.angles, tmp / "plots" / "angles.png"),
                     {"title": f"{name}: tracked angles"})])
    _poll()

    t0 = time.perf_counter()
    render.write_tracked_overlay(video, track, tmp / "tracked.mp4", webm=webm,
                                 progress=None if progress is None else
                                 (lambda d, t: _stage(progress, "overlay", d, t)))
    render.write_tracked_strip(video, track, tmp / "plots" / "tracked_strip.png")
    stages["overlay"] = time.perf_counter() - t0
    _poll()

    # ---- models: fit on the longest run of fully tracked frames
    t0 = time.perf_counter()
    plotted0 = plotter.seconds_waited  # figures drawn inline meanwhile are counted as plots, not models
    # joints the tracker could not observe in most tracked frames (a limb hidden behind the body for the
    # whole clip has NaN angles there) are left out of the models and stay empty in the syntheses
    tracked = track.angles.values[~np.asarray(track.lost, dtype=bool)]
    seen = np.isfinite(tracked).mean(axis=0) if len(tracked) else np.zeros(track.angles.n_joints)
    unobserved = [j for j, f in zip(track.angles.joint_names, seen) if f < 0.5]
    if len(unobserved) == track.angles.n_joints:
        raise Vid2GaitError(f"no joint of '{path}' was observed in most tracked frames; nothing to model")
    if unobserved:
        notes.append(f"joints {unobserved} were not observed in most tracked frames (hidden); they are "
                     "left out of the models and empty in the synthesized gaits")
    series = longest_finite_run(track.angles.select(
        [j for j in track.angles.joint_names if j not in unobserved]))
    if series.n_frames < track.n_frames:
        last = series.start_frame + series.n_frames - 1
        notes.append(f"models fitted on frames {series.start_frame}-{last}"
                     f" (the longest run without lost frames, {series.n_frames} of {track.n_frames})")
    const = {j: float(series.column(j)[0]) for j in series.joint_names if np.ptp(series.column(j)) < 1e-6}
    if len(const) == series.n_joints:
        raise Vid2GaitError(f"every tracked angle of '{path}' is constant; there is no gait to model")
    fit_on = series.select([j for j in series.joint_names if j not in const]) if const else series
    held = {**const, **{j: float("nan") for j in unobserved}}
    if const:
        notes.append(f"joints {sorted(const)} are constant in the track; they are held constant in the "
                     "synthesized gaits and left out of the models")
    ss = np.random.SeedSequence(seed)
    fit_seeds = {k: int(s.generate_state(1)[0]) for k, s in zip(models, ss.spawn(len(models)))}
    sim_seeds = {k: int(s.generate_state(1)[0]) for k, s in zip(models, ss.spawn(len(models)))}
    fitted: dict[str, Any] = {}
    scores: dict[str, Any] = {}
    structure: dict[str, Any] = {}
    synth: dict[str, AngleSeries] = {}
    errors: dict[str, str] = {}
    n_out = track.n_frames if n_synth is None else int(n_synth)
    from .mocap import write_bvh  # type: ignore[attr-defined]
    from .models import make_model  # type: ignore[attr-defined]

    t_synth = 0.0
    for i, kind in enumerate(models):
        _stage(progress, "models", i, len(models))
        try:  # one model that cannot be fitted or simulated is noted; the others go on
            model: Any = make_model(kind)
            model.fit(fit_on, rng=fit_seeds[kind])
            score = dict(model.score(fit_on))
            t1 = time.perf_counter()
            sim = model.simulate(n_out, rng=sim_seeds[kind])
            if not np.isfinite(sim.values).all():
                raise Vid2GaitError(f"{kind} simulated non-finite angles (an unstable model)")
            sim = _with_constants(sim, held, track.angles.joint_names)
            t_synth += time.perf_counter() - t1
        except (Vid2GaitError, ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            errors[kind] = f"{type(exc).__name__}: {exc}"
            notes.append(f"model {kind} left out: {errors[kind]}")
            logger.warning("'%s': model %s left out: %s", path, kind, exc)
            continue
        model.save(tmp / "models" / kind)
        sim.to_csv(tmp / "synth" / f"{kind}.csv")
        # a BVH needs every channel: unobserved joints are exported straight (0 degrees)
        write_bvh(sim.with_values(np.nan_to_num(sim.values, nan=0.0)), tmp / "synth" / f"{kind}.bvh")
        fitted[kind], scores[kind], synth[kind] = model, score, sim
        if hasattr(model, "summary"):
            structure[kind] = {k: v for k, v in model.summary().items()
                               if not isinstance(v, list | tuple | dict)}
        for job in _source_plots(name, tmp, kind, model):  # drawn while the next model is fitted
            plotter.submit([job])
        _poll()
    _stage(progress, "models", len(models), len(models))
    if not fitted:
        raise Vid2GaitError(f"no gait model could be fitted to '{path}': " +
                            "; ".join(f"{k}: {v}" for k, v in errors.items()))
    stages["models"] = time.perf_counter() - t0 - t_synth - (plotter.seconds_waited - plotted0)

    # ---- figures of the fitted models and syntheses, and the fidelity: in the background where a core
    # is spare, while the synthesis overlay is encoded (and, with overlap, the next video is tracked)
    g, ng = overlay_pair(fitted)
    panels = {}
    if g is not None:
        panels[f"Gaussian ({g})"] = synth[g]
    if ng is not None:
        panels[f"non-Gaussian ({ng})"] = synth[ng]
    stride = _stride(series)
    _stage(progress, "plots", 1, 3)
    for job in _synth_plots(name, tmp, series, panels, stride):  # one by one: the last may be taken back
        plotter.submit([job])
    t0 = time.perf_counter()
    fidelity_slot = plotter.submit([("fidelities", (series, synth, {k: sim_seeds[k] for k in synth}), {})],
                                   inline=not overlap)
    fidelity_inline_s = None if overlap else time.perf_counter() - t0

    # ---- synthesis overlay
    t0 = time.perf_counter() - t_synth
    render.write_synth_overlay(video, track, panels, tmp / "synth_overlay.mp4", webm=webm,
                               progress=None if progress is None else
                               (lambda d, t: _stage(progress, "synth", d, t)))
    render.write_synth_strip(video, track, panels, tmp / "synth_strip.png")
    stages["synth"] = time.perf_counter() - t0
    _poll()

    scores_flat = {k: flatten_scores(v) for k, v in scores.items()}
    return PendingVideo(
        tmp=tmp, out=out, plotter=plotter, progress=progress, fidelity_slot=fidelity_slot,
        fidelity_inline_s=fidelity_inline_s,
        report={"track_summary": _track_summary(track, video, stages["track"]), "scores": scores_flat,
                "model_summary": structure, "stride_hz": stride, "index_link": index_link},
        scores_doc={"scores": scores, "models": structure,
                    "fitted_on": {"start_frame": series.start_frame, "n_frames": series.n_frames}},
        result={"name": name, "source": str(path), "status": "ok", "output": name, "seed": seed,
                "n_frames": track.n_frames, "fps": float(video.fps), "frame_size": (w, h),
                "duration_s": track.n_frames / float(video.fps),
                "lost_fraction": float(np.mean(track.lost)) if track.n_frames else None,
                "stride_hz": stride, "scores": scores_flat},
        stages=stages, notes=notes, seconds=time.perf_counter() - t_all)


def _source_plots(name: str, tmp: Path, kind: str, model: Any) -> list[PlotJob]:
    """The histogram of a fitted model's input sources with their fitted densities (none without)."""
    src = getattr(model, "sources_", None)
    dens = getattr(model, "densities_", None)
    if src is None:
        return []
    src = np.asarray(src)
    samples = {f"source {j + 1}": src[:, j] for j in range(src.shape[1])}
    pdfs = ({f"source {j + 1}": d.pdf for j, d in enumerate(dens)}
            if dens is not None and all(hasattr(d, "pdf") for d in dens) else None)
    return [("plot_histograms", (samples, tmp / "plots" / f"sources_{kind}.png"),
             {"densities": pdfs, "title": f"{name}: {kind} input sources, with fitted densities"})]


def _synth_plots(name: str, tmp: Path, series: AngleSeries, panels: dict[str, AngleSeries],
                 stride: float | None) -> list[PlotJob]:
    """The figures of the tracked series against the syntheses (angles, spectra, cyclograms)."""
    plots = tmp / "plots"
    labels = ["tracked"] + list(panels)
    observed = {k: v.select(series.joint_names) for k, v in panels.items()}  # plots: observed joints
    jobs: list[PlotJob] = [
        ("plot_angles", ([series, *observed.values()], plots / "original_vs_synth.png"),
         {"labels": labels, "title": f"{name}: tracked vs synthesized",
          "max_seconds": series.n_frames / series.fps}),
    ]
    jobs.append(("plot_spectra", ({"tracked": series, **observed}, plots / "spectra.png"),
                 {"stride_hz": stride, "title": f"{name}: power spectra"}))
    jobs.append(("plot_cyclograms", ({"tracked": series, **observed}, plots / "cyclograms.png"),
                 {"title": f"{name}: hip-knee cyclograms"}))
    return jobs
