"""A video whose work in this process is done (`PendingVideo`): its figures may still be drawn in the
background; :meth:`PendingVideo.finish` writes the report and ``result.json`` and renames the folder."""

from __future__ import annotations

import json
import logging
import shutil
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .._files import atomic_replace_dir, atomic_write_text
from .._jsonutil import to_jsonable
from ._options import Progress
from ._plotter import _Plotter
from ._results import VideoResult

__all__ = ["PendingVideo", "RESULT_FILE", "report_stage"]

logger = logging.getLogger(__name__)

#: Written last into a finished video folder; its presence marks the folder as done.
RESULT_FILE = "result.json"


def report_stage(progress: Progress | None, name: str, done: int, total: int) -> None:
    """Tell ``progress`` (when given) that stage ``name`` is at ``done`` of ``total``."""
    if progress is not None:
        progress(name, done, total)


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
        from .. import render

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
        text = json.dumps(to_jsonable(doc, nan_as_null=False), indent=1)  # as model files: NaN kept
        atomic_write_text(tmp / "scores.json", text + "\n")
        report_stage(self.progress, "plots", 3, 3)
        stages["plots"] = plotter.seconds_waited  # time this process spent on figures (drawing or waiting)
        if plotter.background:
            stages["plots (background)"] = plotter.seconds_drawing
        if self.fidelity_inline_s is not None:
            stages["fidelity"] = self.fidelity_inline_s
        else:  # measured in the background meanwhile (its seconds are part of "plots (background)")
            stages["fidelity"] = 0.0
        t1 = time.perf_counter()
        report_stage(self.progress, "report", 0, 1)
        notes += _warning_notes(self.caught + plotter.caught)
        render.write_report(tmp, title=self.name, notes=notes, fidelity=fidelity or None, **self.report)
        stages["report"] = time.perf_counter() - t1
        report_stage(self.progress, "report", 1, 1)
        result = VideoResult(**self.result, seconds=self.seconds + time.perf_counter() - t0,
                             stage_seconds=stages, fidelity=fidelity, notes=notes)
        result.save(tmp / RESULT_FILE)
        return result

