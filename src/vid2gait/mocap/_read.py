"""Public readers: BVH and ASF/AMC files to an :class:`~vid2gait.series.AngleSeries`."""

from __future__ import annotations

import logging
import os
import re
from pathlib import Path

import numpy as np

from ..conventions import JOINT_NAMES
from ..errors import FileFormatError
from ..series import AngleSeries
from ._asf_amc import asf_positions, parse_amc, parse_asf
from ._bvh import BVHData, bvh_positions, parse_bvh
from ._geometry import leading_dropout_frames, sagittal_angles
from ._names import SEGMENTS, is_end_word, match_segments, split_side

__all__ = ["read_bvh", "read_asf_amc", "load_mocap"]

logger = logging.getLogger(__name__)

_KEYS = tuple(f"{side}_{seg}" for side in ("left", "right") for seg in SEGMENTS)


def _missing_error(kind: str, path: Path, missing: list[str], names: list[str]) -> FileFormatError:
    words = {seg: "/".join(w) for seg, w in SEGMENTS.items()}
    need = ", ".join(f"{m} ({words[m.split('_', 1)[1]]})" for m in missing)
    shown = ", ".join(names[:40]) + (" ..." if len(names) > 40 else "")
    return FileFormatError(
        f"{kind} file '{path}' lacks a needed joint: {need}; its joints are {shown}. "
        "Name the joints with a side (Left/Right, l/r, _L/_R) and one of those body words"
    )


def _find_neck(parent_of: dict[str, str | None]) -> str | None:
    """The joint at the base of the neck: the one nearest the root whose name (no side) holds 'neck'."""

    def depth(n: str) -> int:
        d, p = 0, parent_of.get(n)
        while p is not None:
            d, p = d + 1, parent_of.get(p)
        return d

    cands = [n for n in parent_of if "neck" in n.lower() and split_side(n)[0] is None]
    return min(cands, key=depth) if cands else None


def _snap_fps(fps: float) -> float:
    """Frame rates from rounded frame times (0.0083333 s) snap to the nearest integer rate (120)."""
    r = round(fps)
    return float(r) if r > 0 and abs(fps - r) < 1e-4 * fps else fps


def _finish(values: np.ndarray, *, fps_src: float, fps: float | None, meta: dict) -> AngleSeries:
    series = AngleSeries(values=values, fps=fps_src, joint_names=JOINT_NAMES, meta=meta)
    if fps is not None and series.n_frames < 2:  # a single pose has no time span to resample
        series = series.with_values(series.values, fps=float(fps))
    elif fps is not None:
        series = series.resample(fps)
    return series


def _drop_leading(start: dict[str, np.ndarray], end: dict[str, np.ndarray], neck: np.ndarray | None,
                  fps: float, path: object, enabled: bool
                  ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], np.ndarray | None, int]:
    """The segments (and neck) without the leading frames that are not motion (a T-pose, zeroed bones)."""
    drop = leading_dropout_frames(start, end, fps) if enabled else 0
    if drop:
        logger.info("%s: the first %d frame(s) are not motion (a T-pose or zeroed bones); dropped",
                    path, drop)
        start = {k: v[drop:] for k, v in start.items()}
        end = {k: v[drop:] for k, v in end.items()}
        neck = None if neck is None else neck[drop:]
    return start, end, neck, drop


def _bvh_segment_ends(data: BVHData, found: dict[str, str]) -> dict[str, int]:
    """Index of the joint where each segment ends (next measured segment, or its foot/hand child)."""
    ends = {}
    for key, name in found.items():
        side, seg = key.split("_", 1)
        nxt = {"thigh": "shank", "upperarm": "forearm"}.get(seg)
        i = data.index(name)
        if nxt is not None:
            ends[key] = data.index(found[f"{side}_{nxt}"])
            continue
        # nearest descendant named like a foot/hand, else the only child (End Site included)
        frontier = list(data.joints[i].children)
        best = None
        while frontier and best is None:
            best = next((c for c in frontier if is_end_word(data.joints[c].name, seg)), None)
            frontier = [g for c in frontier for g in data.joints[c].children]
        if best is None:
            kids = data.joints[i].children
            if len(kids) != 1:
                raise FileFormatError(
                    f"BVH file '{data.path}': cannot tell where segment {key} ({name!r}) ends: it has "
                    f"{len(kids)} child joints and none is named like a foot/hand"
                )
            best = kids[0]
        ends[key] = best
    return ends


def _check_descends(kind: str, path: Path, parent_of: dict[str, str | None], found: dict[str, str]) -> None:
    for side in ("left", "right"):
        for upper, lower in (("thigh", "shank"), ("upperarm", "forearm")):
            a, b = found[f"{side}_{upper}"], found[f"{side}_{lower}"]
            p = parent_of.get(b)
            while p is not None and p != a:
                p = parent_of.get(p)
            if p != a:
                raise FileFormatError(
                    f"{kind} file '{path}': {side} {lower} joint {b!r} is not below {side} {upper} "
                    f"joint {a!r} in the hierarchy; the joint names are ambiguous"
                )


def read_bvh(
    path: str | os.PathLike[str], *, fps: float | None = 30.0, drop_tpose: bool = True
) -> AngleSeries:
    """Read a BVH file as the eight sagittal flexion angles of ``JOINT_NAMES``.

    Angles are measured geometrically (``docs/conventions.md``): global joint positions by forward
    kinematics, the sagittal plane per frame from the hips' lateral axis and the vertical, segment
    vectors projected onto it, signed angles. So any channel order, rest pose and joint naming (CMU,
    cgspeed, Bandai Namco, Mixamo-style) gives the same angles for the same motion.

    Parameters
    ----------
    path : path-like
        The ``.bvh`` file. Its ``Frame Time`` gives the source frame rate.
    fps : float or None, default 30.0
        Resample to this rate (:meth:`AngleSeries.resample`); None keeps the source rate.
    drop_tpose : bool, default True
        Drop leading frames that are not motion: a calibration T-pose in frame 0 (cgspeed CMU files),
        bones zeroed in the first frames (:func:`vid2gait.mocap._geometry.leading_dropout_frames`).

    Returns
    -------
    AngleSeries
        ``values`` of shape (n_frames, 8) in radians; ``root`` is None; ``meta`` holds ``source``
        (path), ``source_fps``, ``format`` ("bvh"), ``joints`` (file joint per segment) and
        ``dropped_frames`` (leading frames dropped).

    Raises
    ------
    FileFormatError
        Missing file, malformed hierarchy, non-numeric or truncated motion, or a needed joint absent.

    Examples
    --------
    >>> s = read_bvh("fixtures/mocap/cmu/subject16/16_15.bvh")  # doctest: +SKIP
    >>> s.fps, s.joint_names[3]  # doctest: +SKIP
    (30.0, 'left_knee')
    """
    data = parse_bvh(path)
    names = [j.name for j in data.joints if not j.end_site]
    found, missing = match_segments(names)
    if missing:
        raise _missing_error("BVH", data.path, missing, names)
    parent_of = {j.name: (data.joints[j.parent].name if j.parent is not None else None) for j in data.joints}
    _check_descends("BVH", data.path, parent_of, found)
    ends = _bvh_segment_ends(data, found)
    pos = bvh_positions(data)
    start = {k: pos[:, data.index(found[k])] for k in _KEYS}
    end = {k: pos[:, ends[k]] for k in _KEYS}
    neck_name = _find_neck({j.name: parent_of[j.name] for j in data.joints if not j.end_site})
    neck = None if neck_name is None else pos[:, data.index(neck_name)]
    fps_src = _snap_fps(1.0 / data.frame_time)
    start, end, neck, drop = _drop_leading(start, end, neck, fps_src, data.path, drop_tpose)
    values = sagittal_angles(start, end, neck=neck)
    meta = {
        "source": str(data.path),
        "source_fps": fps_src,
        "format": "bvh",
        "joints": found,
        "neck": neck_name or "shoulders",
        "dropped_frames": drop,
    }
    return _finish(values, fps_src=fps_src, fps=fps, meta=meta)


def read_asf_amc(
    asf_path: str | os.PathLike[str],
    amc_path: str | os.PathLike[str],
    *,
    fps: float | None = 30.0,
    source_fps: float = 120.0,
    drop_tpose: bool = True,
) -> AngleSeries:
    """Read an Acclaim ASF skeleton and AMC motion as the eight sagittal flexion angles.

    Angles are measured geometrically as in :func:`read_bvh`, from forward kinematics of the ASF
    skeleton driven by the AMC rotations (``:units angle deg`` or ``rad``).

    Parameters
    ----------
    asf_path, amc_path : path-like
        Skeleton and motion files.
    fps : float or None, default 30.0
        Resample to this rate; None keeps ``source_fps``.
    source_fps : float, default 120.0
        Frame rate of the AMC file (AMC has no rate field; CMU captured at 120 Hz).
    drop_tpose : bool, default True
        Drop leading frames that are not motion (bones zeroed in the first frames, as CMU 16_15's left
        arm; :func:`vid2gait.mocap._geometry.leading_dropout_frames`), as :func:`read_bvh` does.

    Returns
    -------
    AngleSeries
        ``values`` of shape (n_frames, 8), radians; ``meta`` holds ``source`` (AMC path), ``skeleton``
        (ASF path), ``source_fps``, ``format`` ("asf/amc") and ``joints``.

    Raises
    ------
    FileFormatError
        Missing files, a needed bone absent from the ASF or from some AMC frame, an AMC bone not in the
        ASF, a wrong value count, or a non-numeric value.
    """
    if not (np.isfinite(source_fps) and source_fps > 0):
        raise ValueError(f"read_asf_amc needs source_fps > 0; got {source_fps!r}")
    skel = parse_asf(asf_path)
    names = [b for b in skel.bones if b != "root"]
    found, missing = match_segments(names)
    if missing:
        raise _missing_error("ASF", skel.path, missing, names)
    parent_of = {n: b.parent for n, b in skel.bones.items()}
    _check_descends("ASF", skel.path, parent_of, found)
    motion = parse_amc(amc_path, skel)
    amc = Path(amc_path)
    # every bone with degrees of freedom on the chains from the root to the measured segments
    needed: set[str] = {"root"}
    for bone in found.values():
        cur: str | None = bone
        while cur is not None:
            needed.add(cur)
            cur = parent_of[cur]
    for b in sorted(needed):
        if b in motion and np.isnan(motion[b]).any():
            rows = np.flatnonzero(np.isnan(motion[b]).any(axis=1))
            raise FileFormatError(
                f"AMC file '{amc}' lacks needed bone {b!r} in {rows.size} of {len(motion[b])} frames "
                f"(first: frame index {rows[0]}); every frame must give it"
            )
    start, end = asf_positions(skel, motion)
    neck_name = _find_neck(parent_of)
    seg_start, seg_end, neck, drop = _drop_leading(
        {k: start[found[k]] for k in _KEYS}, {k: end[found[k]] for k in _KEYS},
        None if neck_name is None else start[neck_name], float(source_fps), amc, drop_tpose)
    values = sagittal_angles(seg_start, seg_end, neck=neck)
    meta = {
        "source": str(amc),
        "skeleton": str(skel.path),
        "source_fps": float(source_fps),
        "format": "asf/amc",
        "joints": found,
        "neck": neck_name or "shoulders",
        "dropped_frames": drop,
    }
    return _finish(values, fps_src=float(source_fps), fps=fps, meta=meta)


def _find_asf(amc: Path) -> Path:
    folder = amc.parent
    asfs = sorted(p for p in folder.glob("*") if p.suffix.lower() == ".asf")
    same = [p for p in asfs if p.stem == amc.stem]
    if same:
        return same[0]
    m = re.match(r"^(\d+)_", amc.stem)
    if m:
        subj = [p for p in asfs if re.match(rf"^0*{int(m.group(1))}(\D|$)", p.stem)]
        if len(subj) == 1:
            return subj[0]
    if len(asfs) == 1:
        return asfs[0]
    raise FileFormatError(
        f"no ASF skeleton found for AMC file '{amc}': expected '{amc.stem}.asf', a subject file such as "
        f"'{amc.stem.split('_')[0]}.asf', or a single .asf in '{folder}'; found "
        f"{[p.name for p in asfs] or 'none'}"
    )


def load_mocap(path: str | os.PathLike[str], *, fps: float | None = 30.0) -> AngleSeries:
    """Read any supported mocap file, dispatching on its suffix.

    ``.bvh`` goes to :func:`read_bvh`; ``.amc`` to :func:`read_asf_amc` with the skeleton found beside
    it: ``<stem>.asf``, else the subject's file (``16_15.amc`` -> ``16.asf``), else the only ``.asf`` in
    the folder.

    Parameters
    ----------
    path : path-like
        A ``.bvh`` or ``.amc`` file.
    fps : float or None, default 30.0
        Resample to this rate; None keeps the source rate.

    Raises
    ------
    FileFormatError
        An unsupported suffix, no skeleton for an AMC file, or any error of the readers.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".bvh":
        return read_bvh(path, fps=fps)
    if suffix == ".amc":
        if not path.is_file():
            raise FileFormatError(f"AMC file '{path}' does not exist; check the path")
        return read_asf_amc(_find_asf(path), path, fps=fps)
    raise FileFormatError(f"mocap file '{path}' has suffix {path.suffix!r}; expected .bvh or .amc")
