"""Figure jobs of a video, drawn inline or by one background process while the video goes on.

The background process is started once (spawned, with ``__main__`` hidden) and kept for later videos;
it ends with its parent. :class:`_Plotter` gives the same files either way: the same functions on the
same data.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import logging
import multiprocessing
import multiprocessing.util
import os
import signal
import sys
import threading
import time
import types
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..series import AngleSeries

__all__ = ["PlotJob", "JobsDone", "shutdown_plotter", "spare_core", "start_plot_process"]

logger = logging.getLogger(__name__)

#: One job: the name of a :mod:`vid2gait.render` function (or of
#: :data:`vid2gait.pipeline._figures.TASKS`), its positional and
#: keyword arguments.
PlotJob = tuple[str, tuple[Any, ...], dict[str, Any]]

#: What one submission gave: the warnings it raised, the seconds it took (where it ran), its return values.
JobsDone = tuple[list[tuple[type[Warning], str]], float, list[Any]]


def _draw(jobs: Sequence[PlotJob]) -> JobsDone:
    """Run ``jobs``; return the warnings they raised, the seconds taken (in the process that ran them) and
    what each returned."""
    from .. import render
    from ._figures import TASKS

    t0 = time.perf_counter()
    results = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for name, args, kwargs in jobs:
            fn = TASKS[name] if name in TASKS else getattr(render, name)
            results.append(fn(*args, **kwargs))
    return [(w.category, str(w.message)) for w in caught], time.perf_counter() - t0, results


def _exit_with_parent(parent: int) -> None:
    """Watch the parent process; end this one when it is gone (a killed run leaves no plot process)."""
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(0)


def _warm_plot_process() -> None:
    """Initializer of the plot process: import what drawing needs while the parent tracks.

    Ctrl-C is left to the parent (which stops this process), so that an interrupted run prints one
    message, not this process's traceback too.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with_parent, args=(os.getppid(),), daemon=True).start()
    from matplotlib.backends import backend_agg  # noqa: F401
    from matplotlib.figure import Figure

    from .. import render  # noqa: F401

    Figure()
    _warm_layouts()


def _warm_layouts() -> None:
    """Draw the pipeline's usual figure layouts once, to a throwaway folder: the plot process keeps
    their emptied figures (``render._plots``), so even the first video's figures reuse them (per video,
    1260 -> 944 ms of drawing, process time). This runs while the parent tracks the first video."""
    import tempfile

    from .. import render
    from ..conventions import JOINT_NAMES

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


def start_plot_process() -> cf.ProcessPoolExecutor:
    """The background plot process, started on the first call (it imports matplotlib meanwhile)."""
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
                fut = start_plot_process().submit(_draw, jobs)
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

