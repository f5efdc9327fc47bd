"""Tracked angles with gaps (empty cells) made ready for fitting.

A tracked clip has joints the tracker never saw (an arm hidden behind the body), and scattered empty
cells where a limb was lost for a frame or two. Fitting needs complete frames: the joints observed in
most frames are kept (the others are named), short gaps of a joint are bridged by linear interpolation
(``gaps="interpolate"``) and every remaining gap splits the clip into segments, each fitted as its own
sequence (``gaps="segments"`` bridges nothing).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._runs import true_runs
from ..errors import InputShapeError, NonFiniteError, SequenceTooShortError
from ..series import AngleSeries

__all__ = ["GAP_MODES", "FitAngles", "prepare_angles", "DEFAULT_MAX_GAP", "DEFAULT_MIN_SEGMENT",
           "MIN_OBSERVED_FRACTION"]

#: Largest magnitude taken as a joint angle, radians: a flexion angle lies within +-180 degrees, and a
#: value past a full turn (say 1e30 from a corrupt cell) would only make the fit singular, late.
MAX_ABS_ANGLE_RAD = 2 * np.pi

#: How gaps are handled: bridged when short (the rest split), or only split.
GAP_MODES = ("interpolate", "segments")

#: Longest gap bridged by default, frames. Measured on a synthetic walk at 30 fps (every joint blanked
#: over gaps at 90 places): 3-frame gaps come back within 8.8 degrees on the knee, 2.2 degrees RMS over
#: the joints (about a tracker's error); 5-frame gaps within 18 and 4.7 degrees.
DEFAULT_MAX_GAP = 3

#: Shortest segment kept by default, frames: one stride at 30 fps; shorter pieces add edges, not dynamics.
DEFAULT_MIN_SEGMENT = 30

#: A joint observed (finite) in fewer of the frames than this fraction is left out, as the pipeline
#: leaves out a limb hidden for most of the clip.
MIN_OBSERVED_FRACTION = 0.5


@dataclass(frozen=True)
class FitAngles:
    """Angles ready for fitting.

    ``segments``: complete runs of frames (every kept joint finite), in input order, each at least
    ``min_segment`` frames; ``joints``: the kept joints; ``dropped``: each left-out joint with the
    fraction of frames it was observed in; ``bridged``: the gaps filled by interpolation, as
    ``(joint, first frame, last frame)``; ``n_frames_unused``: frames in no segment; ``sources``: the
    input index of each segment.
    """

    segments: tuple[AngleSeries, ...]
    joints: tuple[str, ...]
    dropped: dict[str, float]
    bridged: tuple[tuple[str, int, int], ...]
    n_frames_unused: int
    sources: tuple[int, ...]


def prepare_angles(series: AngleSeries | Sequence[AngleSeries], *, joints: Sequence[str] | None = None,
                   gaps: str = "interpolate", max_gap: int = DEFAULT_MAX_GAP,
                   min_segment: int = DEFAULT_MIN_SEGMENT, names: Sequence[str] | None = None) -> FitAngles:
    """The observed joints of ``series`` in complete segments, short gaps bridged (``gaps``).

    ``joints`` chooses the joints (each must be observed somewhere); by default every joint observed in
    at least :data:`MIN_OBSERVED_FRACTION` of the frames of every input. ``names`` name the inputs in
    messages.

    Raises
    ------
    InputShapeError
        If a named joint is not a column, or none of the inputs' joints is observed enough.
    SequenceTooShortError
        If no frame has every kept joint. (When no segment has ``min_segment`` frames, the longest one
        is kept alone, and the model says whether it is long enough.)
    ValueError
        If ``gaps`` is not one of :data:`GAP_MODES` or ``max_gap``/``min_segment`` is below 0/2.
    """
    items = [series] if isinstance(series, AngleSeries) else list(series)
    labels = list(names) if names is not None else [f"input {i + 1}" for i in range(len(items))]
    if gaps not in GAP_MODES:
        raise ValueError(f"gaps must be one of {GAP_MODES}; got {gaps!r}")
    if max_gap < 0 or min_segment < 2:
        raise ValueError(f"max_gap must be >= 0 and min_segment >= 2; got {max_gap} and {min_segment}")
    for s, label in zip(items, labels):
        _check_range(s, label)
    kept, dropped = _choose_joints(items, labels, joints)
    prepared = []
    bridged: list[tuple[str, int, int]] = []
    for s in items:
        s = s.select(kept)
        if gaps == "interpolate":
            s, filled = _bridge(s, max_gap)
            bridged += filled
        prepared.append((s, true_runs(np.isfinite(s.values).all(axis=1))))
    if not any(runs for _, runs in prepared):
        raise SequenceTooShortError(
            f"{', '.join(labels)}: no frame has every one of the joints {list(kept)}; bridge longer gaps "
            f"(max_gap, now {max_gap}) or choose fewer joints")
    if not any(b - a >= min_segment for _, runs in prepared for a, b in runs):
        # no segment is long enough: keep the longest, and let the model say whether it is enough
        min_segment = max(b - a for _, runs in prepared for a, b in runs)
    segments: list[AngleSeries] = []
    sources: list[int] = []
    unused = 0
    for i, (s, runs) in enumerate(prepared):
        runs = [(a, b) for a, b in runs if b - a >= min_segment]
        segments += [s.crop(a, b) for a, b in runs]
        sources += [i] * len(runs)
        unused += s.n_frames - sum(b - a for a, b in runs)
    return FitAngles(segments=tuple(segments), joints=tuple(kept), dropped=dropped, bridged=tuple(bridged),
                     n_frames_unused=unused, sources=tuple(sources))


def _check_range(s: AngleSeries, label: str) -> None:
    """Raise when an angle is infinite or beyond :data:`MAX_ABS_ANGLE_RAD` (NaN is a gap, not an error)."""
    with np.errstate(invalid="ignore"):
        bad = np.abs(np.nan_to_num(s.values, nan=0.0, posinf=np.inf, neginf=np.inf)) > MAX_ABS_ANGLE_RAD
    if bad.any():
        t, j = np.argwhere(bad)[0]
        raise NonFiniteError(
            f"{label}: {int(bad.sum())} angle(s) beyond +-{np.degrees(MAX_ABS_ANGLE_RAD):.0f} degrees "
            f"(first: frame {s.start_frame + t}, {s.joint_names[j]!r} = {np.degrees(s.values[t, j]):.3g} "
            "degrees); a joint angle lies within +-180: fix or empty those cells")


def _choose_joints(items: list[AngleSeries], labels: list[str],
                   joints: Sequence[str] | None) -> tuple[list[str], dict[str, float]]:
    """The joints kept, and each joint left out with its lowest observed fraction over the inputs."""
    names = list(items[0].joint_names)
    for s, label in zip(items[1:], labels[1:]):
        if list(s.joint_names) != names:
            raise InputShapeError(f"{label} has joints {list(s.joint_names)}; {labels[0]} has {names}; "
                                  "inputs fitted together need the same joints")
    seen = np.min([np.isfinite(s.values).mean(axis=0) if s.n_frames else np.zeros(len(names))
                   for s in items], axis=0)
    if joints is not None:
        missing = [j for j in joints if j not in names]
        if missing:
            raise InputShapeError(f"joints {missing} are not columns of {labels[0]}; its joints are {names}")
        never = [j for j in joints if seen[names.index(j)] == 0]
        if never:
            raise InputShapeError(f"joints {never} are empty in every frame of an input; choose others")
        return list(joints), {}
    kept = [j for j, f in zip(names, seen) if f >= MIN_OBSERVED_FRACTION]
    dropped = {j: float(f) for j, f in zip(names, seen) if f < MIN_OBSERVED_FRACTION}
    if not kept:
        raise InputShapeError(f"{', '.join(labels)}: no joint is observed in {MIN_OBSERVED_FRACTION:.0%} of "
                              f"the frames (observed fractions: {dict(zip(names, np.round(seen, 2)))})")
    return kept, dropped


def _bridge(s: AngleSeries, max_gap: int) -> tuple[AngleSeries, list[tuple[str, int, int]]]:
    """``s`` with each joint's interior gaps of at most ``max_gap`` frames filled linearly."""
    values = s.values.copy()
    filled: list[tuple[str, int, int]] = []
    n = s.n_frames
    for j, joint in enumerate(s.joint_names):
        for a, b in true_runs(~np.isfinite(values[:, j])):
            if a == 0 or b == n or b - a > max_gap:  # an edge gap has no far side to bridge to
                continue
            t = np.arange(a, b)
            values[a:b, j] = np.interp(t, [a - 1, b], [values[a - 1, j], values[b, j]])
            filled.append((joint, s.start_frame + a, s.start_frame + b - 1))
    return (s.with_values(values) if filled else s), filled
