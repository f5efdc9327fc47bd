"""3-D body points of a mocap take, in the project's body frame, to drive renderers.

Convention
----------
Points are global positions turned into one fixed frame per take (not per frame, so the pelvis still
turns as it does in the capture): ``x`` forward (the take's mean heading), ``y`` up (the skeleton's
vertical), ``z`` to the person's right, so ``x × y = z``. The origin is the first frame's pelvis above
the ground (``y = 0`` is the ground: a low percentile of the lowest foot point), and the unit is the
take's mean thigh length (hip to knee), the unit of ``vid2gait.synthetic``. Frames are resampled as
:meth:`AngleSeries.resample` resamples the angles (same low-pass and time grid), so frame ``t`` of the
points is frame ``t`` of :func:`load_mocap`'s angles.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import FileFormatError, listed
from ..series import AngleSeries
from ._asf_amc import asf_positions, parse_amc, parse_asf
from ._bvh import parse_bvh
from ._geometry import leading_dropout_frames, vertical_axis
from ._names import match_segments, split_side
from ._read import _bvh_segment_ends, _find_asf, _find_neck, _snap_fps

__all__ = ["MocapPoints", "read_mocap_points", "MOCAP_POINT_NAMES"]

#: Points per frame, in array order. ``head`` is the head's centre, ``head_top`` its crown; ``hand`` and
#: ``toe`` are the end of the hand and of the foot.
MOCAP_POINT_NAMES: tuple[str, ...] = (
    "pelvis",
    "neck",
    "head",
    "head_top",
    *(
        f"{s}_{p}"
        for s in ("left", "right")
        for p in ("shoulder", "elbow", "wrist", "hand", "hip", "knee", "ankle", "toe")
    ),
)

#: Where the head's centre lies on the bone from the head joint to its crown (CMU and Bandai heads
#: start at the top of the neck).
HEAD_CENTRE_FRACTION = 0.5
#: Percentile of the lowest foot point over the take taken as the ground (robust to a noisy frame).
GROUND_PERCENTILE = 2.0
#: Hand and foot end points closer than this to their joint (thigh lengths) are a stub; the end is then
#: put this far along the forearm / at the sole in front of the ankle.
MIN_END_LENGTH = 0.12


@dataclass(frozen=True, eq=False)
class MocapPoints:
    """Body points of a mocap take (see the module's Convention).

    Parameters
    ----------
    points : ndarray of shape (n_frames, n_points, 3)
        Positions in thigh lengths, :data:`MOCAP_POINT_NAMES` order.
    fps : float
        Frame rate of the rows.
    thigh_length : float
        The take's mean thigh length in the file's units (cm, inches, ASF units).
    meta : dict
        ``source`` and ``format``.
    """

    points: np.ndarray
    fps: float
    thigh_length: float
    meta: dict

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(self.points.shape[0])

    def point(self, name: str) -> np.ndarray:
        """The ``(n_frames, 3)`` track of one point of :data:`MOCAP_POINT_NAMES`."""
        return self.points[:, MOCAP_POINT_NAMES.index(name)]


def _farthest(first: np.ndarray, cands: list[np.ndarray]) -> np.ndarray | None:
    """Of candidate tracks, the one farthest from ``first`` on average (the end of a hand/foot chain)."""
    if not cands:
        return None
    return max(cands, key=lambda c: float(np.mean(np.linalg.norm(c - first, axis=1))))


def _bvh_raw(path: Path) -> tuple[dict[str, np.ndarray], float]:
    data = parse_bvh(path)
    names = [j.name for j in data.joints if not j.end_site]
    found, missing = match_segments(names)
    if missing:
        raise FileFormatError(f"BVH file '{path}' lacks the joints of {listed(missing)}; "
                              "see vid2gait.mocap.read_bvh")
    from ._bvh import bvh_positions

    pos = bvh_positions(data)
    ends = _bvh_segment_ends(data, found)

    def below(i: int) -> list[np.ndarray]:
        out, frontier = [], list(data.joints[i].children)
        while frontier:
            out += [pos[:, c] for c in frontier]
            frontier = [g for c in frontier for g in data.joints[c].children]
        return out

    raw: dict[str, np.ndarray] = {}
    for side in ("left", "right"):
        raw[f"{side}_hip"] = pos[:, data.index(found[f"{side}_thigh"])]
        raw[f"{side}_knee"] = pos[:, data.index(found[f"{side}_shank"])]
        raw[f"{side}_ankle"] = pos[:, ends[f"{side}_shank"]]
        raw[f"{side}_shoulder"] = pos[:, data.index(found[f"{side}_upperarm"])]
        raw[f"{side}_elbow"] = pos[:, data.index(found[f"{side}_forearm"])]
        raw[f"{side}_wrist"] = pos[:, ends[f"{side}_forearm"]]
        for key, joint in (("toe", ends[f"{side}_shank"]), ("hand", ends[f"{side}_forearm"])):
            end = _farthest(pos[:, joint], below(joint))
            if end is not None:
                raw[f"{side}_{key}"] = end
    parent_of = {
        j.name: (data.joints[j.parent].name if j.parent is not None else None)
        for j in data.joints
        if not j.end_site
    }
    neck = _find_neck(parent_of)
    if neck is not None:
        raw["neck"] = pos[:, data.index(neck)]
    heads = [j for j in names if "head" in j.lower() and split_side(j)[0] is None]
    if heads:
        i = data.index(heads[0])
        raw["head_base"] = pos[:, i]
        top = _farthest(pos[:, i], below(i))
        if top is not None:
            raw["head_top"] = top
    return raw, _snap_fps(1.0 / data.frame_time)


def _asf_raw(path: Path, source_fps: float, asf: Path | None) -> tuple[dict[str, np.ndarray], float]:
    skel = parse_asf(_find_asf(path) if asf is None else asf)
    found, missing = match_segments([b for b in skel.bones if b != "root"])
    if missing:
        raise FileFormatError(f"ASF file '{skel.path}' lacks the bones of {listed(missing)}")
    start, end = asf_positions(skel, parse_amc(path, skel))

    def below(bone: str) -> list[np.ndarray]:
        out, frontier = [], list(skel.bones[bone].children)
        while frontier:
            out += [end[c] for c in frontier]
            frontier = [g for c in frontier for g in skel.bones[c].children]
        return out

    raw: dict[str, np.ndarray] = {}
    for side in ("left", "right"):
        for key, seg in (("hip", "thigh"), ("knee", "shank"), ("shoulder", "upperarm"), ("elbow", "forearm")):
            raw[f"{side}_{key}"] = start[found[f"{side}_{seg}"]]
        for key, seg, tip in (("ankle", "shank", "toe"), ("wrist", "forearm", "hand")):
            bone = found[f"{side}_{seg}"]
            raw[f"{side}_{key}"] = end[bone]
            tip_track = _farthest(end[bone], below(bone))
            if tip_track is not None:
                raw[f"{side}_{tip}"] = tip_track
    neck = _find_neck({n: b.parent for n, b in skel.bones.items()})
    if neck is not None:
        raw["neck"] = start[neck]
    heads = [b for b in skel.bones if "head" in b.lower() and split_side(b)[0] is None]
    if heads:
        raw["head_base"], raw["head_top"] = start[heads[0]], end[heads[0]]
    return raw, float(source_fps)


_SEGMENT_POINTS = (("hip", "knee"), ("knee", "ankle"), ("shoulder", "elbow"), ("elbow", "wrist"))


def _without_leading_dropout(raw: dict[str, np.ndarray], fps: float) -> dict[str, np.ndarray]:
    """The points without the leading frames that are not motion, exactly as ``load_mocap`` drops them."""
    keys = [(f"{s}_{a}", f"{s}_{b}") for s in ("left", "right") for a, b in _SEGMENT_POINTS]
    drop = leading_dropout_frames({a + b: raw[a] for a, b in keys}, {a + b: raw[b] for a, b in keys}, fps)
    return {k: v[drop:] for k, v in raw.items()} if drop else raw


def _complete(raw: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Fill the points a skeleton lacks (neck, head, hand and foot ends) from the ones it has."""
    pelvis = 0.5 * (raw["left_hip"] + raw["right_hip"])
    raw["pelvis"] = pelvis
    raw.setdefault("neck", 0.5 * (raw["left_shoulder"] + raw["right_shoulder"]))
    thigh = float(np.mean(np.linalg.norm(raw["left_knee"] - raw["left_hip"], axis=1)))
    up = vertical_axis(raw["neck"] - pelvis)
    base = raw.get("head_base", raw["neck"] + 0.15 * thigh * up)
    top = raw.get("head_top", base + 0.5 * thigh * up)
    raw["head_top"] = top
    raw["head"] = base + HEAD_CENTRE_FRACTION * (top - base)
    for side in ("left", "right"):
        w, e = raw[f"{side}_wrist"], raw[f"{side}_elbow"]
        hand = raw.get(f"{side}_hand")
        if hand is None or np.mean(np.linalg.norm(hand - w, axis=1)) < MIN_END_LENGTH * thigh:
            fore = (w - e) / np.maximum(np.linalg.norm(w - e, axis=1, keepdims=True), 1e-9)
            raw[f"{side}_hand"] = w + 1.5 * MIN_END_LENGTH * thigh * fore
        a = raw[f"{side}_ankle"]
        toe = raw.get(f"{side}_toe")
        if toe is None or np.mean(np.linalg.norm(toe - a, axis=1)) < MIN_END_LENGTH * thigh:
            raise FileFormatError(
                f"mocap skeleton has no {side} foot below the ankle (no joint or end site at least "
                f"{MIN_END_LENGTH} thigh lengths from it); a foot is needed to draw the shoe"
            )
    return raw


def _body_frame(raw: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, float]:
    """Rotation (rows: forward, up, right), origin and thigh length of the take's body frame."""
    pelvis = raw["pelvis"]
    up = vertical_axis(raw["neck"] - pelvis)
    lateral = raw["right_hip"] - raw["left_hip"]
    right = lateral - np.outer(lateral @ up, up)
    right = np.mean(right / np.linalg.norm(right, axis=1, keepdims=True), axis=0)
    right -= (right @ up) * up
    right /= np.linalg.norm(right)
    forward = np.cross(up, right)
    rot = np.stack([forward, up, right])
    thigh = float(
        np.mean(
            [np.linalg.norm(raw[f"{s}_knee"] - raw[f"{s}_hip"], axis=1).mean() for s in ("left", "right")]
        )
    )
    feet = np.stack([raw[f"{s}_{p}"] @ up for s in ("left", "right") for p in ("ankle", "toe")], axis=1)
    ground = float(np.percentile(feet.min(axis=1), GROUND_PERCENTILE))
    origin = pelvis[0] - (pelvis[0] @ up - ground) * up
    return rot, origin, thigh


def read_mocap_points(
    path: str | os.PathLike[str],
    *,
    fps: float | None = 30.0,
    source_fps: float = 120.0,
    asf: str | os.PathLike[str] | None = None,
) -> MocapPoints:
    """Read the body points of a ``.bvh`` or ``.amc`` take in the body frame (module Convention).

    The frames are those of :func:`~vid2gait.mocap.load_mocap` with the same ``fps`` (leading frames
    that are not motion, a T-pose or zeroed bones, are dropped the same way), so the points and the
    angles describe the same poses.

    Parameters
    ----------
    path : path-like
        A ``.bvh`` file, or an ``.amc`` file with its skeleton found as :func:`load_mocap` finds it.
    fps : float or None, default 30.0
        Resample to this rate; None keeps the source rate.
    source_fps : float, default 120.0
        Frame rate of an AMC file (CMU captured at 120 Hz).
    asf : path-like, optional
        The skeleton of an ``.amc`` take (default: found beside it).

    Raises
    ------
    FileFormatError
        An unsupported suffix, a missing file or skeleton, a needed joint absent, or no foot joint.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".bvh":
        raw, src_fps = _bvh_raw(path)
    elif suffix == ".amc":
        if not path.is_file():
            raise FileFormatError(f"AMC file '{path}' does not exist; check the path")
        raw, src_fps = _asf_raw(path, source_fps, None if asf is None else Path(asf))
    else:
        raise FileFormatError(f"mocap file '{path}' has suffix {path.suffix!r}; expected .bvh or .amc")
    raw = _without_leading_dropout(raw, src_fps)
    raw = _complete(raw)
    rot, origin, thigh = _body_frame(raw)
    stacked = np.stack([raw[n] for n in MOCAP_POINT_NAMES], axis=1)
    local = np.einsum("ij,tpj->tpi", rot, stacked - origin) / thigh
    n, p, _ = local.shape
    series = AngleSeries(
        values=local.reshape(n, p * 3),
        fps=src_fps,
        joint_names=tuple(f"{name}_{ax}" for name in MOCAP_POINT_NAMES for ax in "xyz"),
    )
    if fps is not None and n >= 2:
        series = series.resample(fps)
    out_fps = series.fps if fps is None or n >= 2 else float(fps)
    meta = {"source": str(path), "format": "bvh" if suffix == ".bvh" else "asf/amc"}
    return MocapPoints(points=series.values.reshape(-1, p, 3), fps=out_fps, thigh_length=thigh, meta=meta)
