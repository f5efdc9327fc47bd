"""Walking and running joint-angle generators with stride-to-stride variability."""

from __future__ import annotations

import logging
import math

import numpy as np

from ..conventions import JOINT_NAMES
from ..series import AngleSeries
from ._templates import evaluate_template, template_coefficients

__all__ = ["walk_angles", "run_angles", "gait_angles", "GAIT_DEFAULTS", "ROOT_MOTION_COLUMNS"]

logger = logging.getLogger(__name__)

#: Per-gait defaults: stride frequency (Hz), stride length (body units = thigh lengths), pelvis bob
#: amplitude (units), the phase of its peak (cycles of the left leg), mean trunk lean and its
#: oscillation (degrees).
GAIT_DEFAULTS: dict[str, dict[str, float]] = {
    "walk": {"stride_hz": 0.9, "stride_length": 1.4, "bob": 0.05, "bob_peak": 0.2, "lean_deg": 4.0,
             "lean_osc_deg": 1.0},
    "run": {"stride_hz": 1.4, "stride_length": 2.2, "bob": 0.08, "bob_peak": 0.45, "lean_deg": 9.0,
            "lean_osc_deg": 2.0},
}

#: Columns of ``series.meta["root_motion"]``: distance walked along the facing direction (units), pelvis
#: height above its mean (units, up positive), trunk lean (radians, positive forward).
ROOT_MOTION_COLUMNS: tuple[str, ...] = ("forward", "bob", "trunk")

# Standard deviations at variability=1: phase rate (relative), amplitude (relative), offset (degrees).
_SIGMA_RATE = 0.04
_SIGMA_AMP = 0.06
_SIGMA_OFFSET_DEG = 1.0


def _slow_noise(rng: np.random.Generator, n: int, width: float, n_series: int) -> np.ndarray:
    """Unit-variance, smooth Gaussian noise, shape (n, n_series); correlation width ``width`` frames."""
    from scipy.ndimage import gaussian_filter1d

    sigma = max(float(width), 1.0)
    pad = int(math.ceil(4 * sigma))
    white = rng.standard_normal((n + 2 * pad, n_series))
    smooth = gaussian_filter1d(white, sigma, axis=0, mode="wrap")[pad : pad + n]
    # a Gaussian kernel of width sigma scales unit white noise to std 1 / sqrt(2 sqrt(pi) sigma)
    return smooth * math.sqrt(2 * math.sqrt(math.pi) * sigma)


def _checked(
    gait, n_frames, fps, stride_hz, stride_length, variability
) -> tuple[int, float, float, float, float]:
    """The options of :func:`gait_angles` checked, defaults filled in: ``n, fps, f0, length, variability``."""
    if gait not in GAIT_DEFAULTS:
        raise ValueError(f"gait must be one of {tuple(GAIT_DEFAULTS)}; got {gait!r}")
    if int(n_frames) != n_frames or n_frames < 1:
        raise ValueError(f"n_frames must be a positive integer; got {n_frames!r}")
    fps = float(fps)
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive finite number; got {fps!r}")
    d = GAIT_DEFAULTS[gait]
    f0 = d["stride_hz"] if stride_hz is None else float(stride_hz)
    if not (math.isfinite(f0) and f0 > 0):
        raise ValueError(f"stride_hz must be a positive finite number; got {stride_hz!r}")
    length = d["stride_length"] if stride_length is None else float(stride_length)
    if not (math.isfinite(length) and length >= 0):
        raise ValueError(f"stride_length must be a finite number >= 0; got {stride_length!r}")
    variability = float(variability)
    if not (math.isfinite(variability) and variability >= 0):
        raise ValueError(f"variability must be a finite number >= 0; got {variability!r}")
    return int(n_frames), fps, f0, length, variability


def _joint_angles(gait: str, phase: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """The eight joints' templates at the left leg's ``phase`` (the right half a cycle later), with the
    amplitude and offset variability of ``noise`` columns ``1 + j`` and ``1 + 8 + j``; radians."""
    values = np.empty((phase.shape[0], len(JOINT_NAMES)))
    for j, name in enumerate(JOINT_NAMES):
        side, limb = name.split("_", 1)
        ph = phase + (0.5 if side == "right" else 0.0)
        mean = template_coefficients(gait, limb)[0]
        curve = evaluate_template(gait, limb, ph)
        amp = 1.0 + _SIGMA_AMP * noise[:, 1 + j]
        offset = _SIGMA_OFFSET_DEG * noise[:, 1 + len(JOINT_NAMES) + j]
        deg = mean + amp * (curve - mean) + offset
        if limb in ("knee", "elbow"):
            deg = np.maximum(deg, 0.0)  # these joints do not hyperextend
        values[:, j] = np.radians(deg)
    return values


def _root_motion(d: dict[str, float], length: float, phase: np.ndarray, start: float) -> np.ndarray:
    """Forward travel, vertical bob and trunk lean per frame (:data:`ROOT_MOTION_COLUMNS`) of a gait ``d``."""
    forward = length * (phase - start)
    bob = d["bob"] * np.cos(2 * np.pi * 2 * (phase - d["bob_peak"]))
    lean = np.radians(d["lean_deg"] + d["lean_osc_deg"] * np.cos(2 * np.pi * 2 * phase))
    return np.column_stack([forward, bob, lean])


def gait_angles(
    gait: str,
    n_frames: int,
    *,
    fps: float = 30.0,
    rng: int | np.random.Generator | None = None,
    stride_hz: float | None = None,
    variability: float = 1.0,
    phase0: float | None = None,
    stride_length: float | None = None,
) -> AngleSeries:
    """Joint angles of a synthetic walk or run: both sides, arms and legs, with variability.

    Each joint follows the gait's template (:mod:`vid2gait.synthetic._templates`, Fourier series fitted
    to normative sagittal curves); the right side runs half a cycle after the left, and the arms swing
    in antiphase with the same-side leg. Variability is smooth in time (correlation width about half a
    stride): the phase rate varies by ``4 % × variability`` (std), each joint's amplitude about its mean
    by ``6 % × variability`` and its offset by ``1° × variability``.

    Parameters
    ----------
    gait : {'walk', 'run'}
    n_frames : int
        Number of frames (>= 1).
    fps : float, default 30
        Frame rate.
    rng : int, Generator or None
        Seed or generator for the variability and the starting phase.
    stride_hz : float, optional
        Mean stride frequency (full cycles per second); default 0.9 Hz walking, 1.4 Hz running.
    variability : float, default 1.0
        Scale of the stride-to-stride variability; 0 gives exactly periodic angles.
    phase0 : float, optional
        Phase of the left leg at frame 0, in cycles (0 = left heel strike); random when omitted.
    stride_length : float, optional
        Distance covered per stride, thigh lengths, for the root motion; default 1.4 walking, 2.2
        running (short enough to cross a frame slowly; the stance foot then slides back a little).
        About 2.9 (walk) or 4.8 (run) keeps the stance foot still, at the cost of crossing the frame
        faster (the renderer then slows the walk to keep the figure in view).

    Returns
    -------
    AngleSeries
        ``values`` of shape (n_frames, 8) in :data:`~vid2gait.conventions.JOINT_NAMES` order, radians.
        ``meta`` holds ``gait``, ``stride_hz``, ``stride_length``, ``phase`` (left-leg phase per frame,
        cycles, shape (n_frames,)) and ``root_motion`` (shape (n_frames, 3), columns
        :data:`ROOT_MOTION_COLUMNS`), which :func:`~vid2gait.synthetic.render_stick` uses.

    Raises
    ------
    ValueError
        For an unknown gait, ``n_frames < 1``, or non-positive ``fps`` / ``stride_hz``, or a negative
        ``variability``.
    """
    n, fps, f0, length, variability = _checked(gait, n_frames, fps, stride_hz, stride_length, variability)
    rng = np.random.default_rng(rng)
    start = float(rng.uniform(0.0, 1.0)) if phase0 is None else float(phase0)

    width = 0.5 * fps / f0  # half a stride, in frames
    noise = _slow_noise(rng, n, width, 1 + 2 * len(JOINT_NAMES)) * variability
    rate = f0 * (1.0 + _SIGMA_RATE * noise[:, 0])
    phase = start + np.concatenate([[0.0], np.cumsum(rate[:-1]) / fps])
    values = _joint_angles(gait, phase, noise)
    root_motion = _root_motion(GAIT_DEFAULTS[gait], length, phase, start)
    logger.debug("%s: %d frames at %g fps, stride %.3f Hz, start phase %.3f", gait, n, fps, f0, start)
    return AngleSeries(
        values=values,
        fps=fps,
        joint_names=JOINT_NAMES,
        meta={
            "gait": gait,
            "stride_hz": f0,
            "stride_length": length,
            "phase": phase,
            "root_motion": root_motion,
        },
    )


def walk_angles(
    n_frames: int,
    *,
    fps: float = 30.0,
    rng: int | np.random.Generator | None = None,
    stride_hz: float | None = None,
    variability: float = 1.0,
    phase0: float | None = None,
    stride_length: float | None = None,
) -> AngleSeries:
    """Joint angles of a synthetic walk (hip about -10..+30°, knee 0..65°, ~0.9 strides/s).

    See :func:`gait_angles` for the parameters and the returned series.

    Examples
    --------
    >>> s = walk_angles(90, rng=0)
    >>> s.values.shape
    (90, 8)
    """
    return gait_angles(
        "walk", n_frames, fps=fps, rng=rng, stride_hz=stride_hz, variability=variability, phase0=phase0,
        stride_length=stride_length,
    )


def run_angles(
    n_frames: int,
    *,
    fps: float = 30.0,
    rng: int | np.random.Generator | None = None,
    stride_hz: float | None = None,
    variability: float = 1.0,
    phase0: float | None = None,
    stride_length: float | None = None,
) -> AngleSeries:
    """Joint angles of a synthetic run (hip about -15..+50°, knee to ~125°, elbow 70..110°, ~1.4 Hz).

    See :func:`gait_angles` for the parameters and the returned series.
    """
    return gait_angles(
        "run", n_frames, fps=fps, rng=rng, stride_hz=stride_hz, variability=variability, phase0=phase0,
        stride_length=stride_length,
    )
