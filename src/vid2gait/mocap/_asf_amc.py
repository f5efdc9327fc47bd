"""Acclaim ASF (skeleton) and AMC (motion) parsing and forward kinematics.

Convention
----------
An ASF bone has a rest ``direction`` (global frame), a ``length`` and a local frame ``axis a b c ORDER``:
``C = R_ORDER[-1] @ ... @ R_ORDER[0]`` (the first letter is applied first). Its AMC values are rotations
about the local axes in ``dof`` order, composed the same way, ``R = ... @ Ry @ Rx`` for ``dof rx ry rz``.
The bone's global rotation is ``M = M_parent @ C @ R @ C^-1`` and its end is
``start + length * M @ direction`` (the start is the parent's end, or the root position).
Angles in degrees unless ``:units angle rad``.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import FileFormatError
from ._bvh import _read_text
from ._geometry import euler_matrix

__all__ = ["ASFBone", "ASFSkeleton", "parse_asf", "parse_amc", "asf_positions"]


@dataclass
class ASFBone:
    """One bone of an ASF skeleton (the root is a bone of length 0)."""

    name: str
    direction: np.ndarray = field(default_factory=lambda: np.zeros(3))
    length: float = 0.0
    axis: np.ndarray = field(default_factory=lambda: np.zeros(3))
    axis_order: str = "xyz"
    dof: tuple[str, ...] = ()
    parent: str | None = None
    children: list[str] = field(default_factory=list)


@dataclass
class ASFSkeleton:
    """A parsed ASF file; ``bones`` in root-first (parents before children) order."""

    path: Path
    bones: dict[str, ASFBone]
    angle_scale: float  # multiply file angles by this to get radians
    root_order: tuple[str, ...]


#: the channels a root ``order`` may name
_ROOT_CHANNELS = ("tx", "ty", "tz", "rx", "ry", "rz")


def _num(path: Path, kind: str, line_no: int, tok: str, what: str) -> float:
    try:
        return float(tok)
    except ValueError:
        raise FileFormatError(
            f"{kind} file '{path}' line {line_no}: {what} {tok!r} is not a number"
        ) from None


def _vec3(path: Path, line_no: int, toks: list[str], what: str) -> np.ndarray:
    """Three numbers of an ASF line, or a ``FileFormatError`` naming the line."""
    if len(toks) < 3:
        raise FileFormatError(f"ASF file '{path}' line {line_no}: {what} needs 3 numbers; got {toks}")
    return np.array([_num(path, "ASF", line_no, t, what) for t in toks[:3]])


def _axes(path: Path, line_no: int, tok: str) -> str:
    """An Euler axis order such as ``xyz`` (each of x, y, z once), or a ``FileFormatError``."""
    order = tok.lower()
    if sorted(order) != ["x", "y", "z"]:
        raise FileFormatError(f"ASF file '{path}' line {line_no}: axis order {tok!r} is not a permutation "
                              "of 'xyz'")
    return order


def _word(path: Path, line_no: int, toks: list[str], what: str) -> str:
    if len(toks) < 2:
        raise FileFormatError(f"ASF file '{path}' line {line_no}: {what} has no value")
    return toks[1]


def _bone_field(bone: ASFBone, head: str, toks: list[str], path: Path, line_no: int) -> None:
    """Set the field of ``bone`` that one ``:bonedata`` line gives (unknown fields are ignored)."""
    if head == "name":
        bone.name = _word(path, line_no, toks, "name")
    elif head == "direction":
        bone.direction = _vec3(path, line_no, toks[1:4], "direction")
    elif head == "length":
        bone.length = _num(path, "ASF", line_no, _word(path, line_no, toks, "length"), "length")
    elif head == "axis":
        bone.axis = _vec3(path, line_no, toks[1:4], "axis")
        bone.axis_order = _axes(path, line_no, toks[4]) if len(toks) > 4 else "xyz"
    elif head == "dof":
        bone.dof = tuple(t.lower() for t in toks[1:])


def _link(bones: dict[str, ASFBone], hierarchy: list[tuple[int, list[str]]], path: Path) -> None:
    """Set parents and children from the ``:hierarchy`` lines (each: a parent, then its children)."""
    for no, toks in hierarchy:
        for name in toks:
            if name not in bones:
                raise FileFormatError(
                    f"ASF file '{path}' line {no}: hierarchy names bone {name!r}, not defined in :bonedata"
                )
        parent = toks[0]
        for child in toks[1:]:
            bones[child].parent = parent
            bones[parent].children.append(child)


def parse_asf(path: str | os.PathLike[str]) -> ASFSkeleton:
    """Parse an ASF skeleton file.

    Raises
    ------
    FileFormatError
        If the file is missing, lacks ``:bonedata`` or ``:hierarchy``, has a non-numeric field, or its
        hierarchy names a bone that ``:bonedata`` does not define.
    """
    path = Path(path)
    lines = _read_text(path, "ASF").splitlines()
    section = None
    angle_scale = np.pi / 180.0
    root = ASFBone(name="root")
    root_order: tuple[str, ...] = ("tx", "ty", "tz", "rx", "ry", "rz")
    bones: dict[str, ASFBone] = {}
    cur: ASFBone | None = None
    hierarchy: list[tuple[int, list[str]]] = []
    seen: set[str] = set()
    for no, raw in enumerate(lines, start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if line.startswith(":"):
            if not line[1:].split():
                raise FileFormatError(f"ASF file '{path}' line {no}: a ':' without a section name")
            key, *rest = line[1:].split()
            section = key.lower()
            seen.add(section)
            if section == "name" or section == "version":
                section = None
            continue
        toks = line.split()
        head = toks[0].lower()
        if section == "units":
            if head == "angle" and len(toks) > 1:
                angle_scale = 1.0 if toks[1].lower().startswith("rad") else np.pi / 180.0
        elif section == "root":
            if head == "order":
                root_order = tuple(t.lower() for t in toks[1:])
                bad = [t for t in root_order if t not in _ROOT_CHANNELS]
                if bad:
                    raise FileFormatError(f"ASF file '{path}' line {no}: root order {bad} are not channels; "
                                          f"expected some of {list(_ROOT_CHANNELS)}")
            elif head == "axis" and len(toks) > 1:
                root.axis_order = _axes(path, no, toks[1])
            elif head == "orientation":
                root.axis = _vec3(path, no, toks[1:4], "root orientation")
        elif section == "bonedata":
            if head == "begin":
                cur = ASFBone(name="")
            elif head == "end":
                if cur is None or not cur.name:
                    raise FileFormatError(f"ASF file '{path}' line {no}: a bone ends without a 'name'")
                bones[cur.name] = cur
                cur = None
            elif cur is not None:
                _bone_field(cur, head, toks, path, no)
        elif section == "hierarchy":
            if head not in ("begin", "end"):
                hierarchy.append((no, toks))
    for sec in ("bonedata", "hierarchy"):
        if sec not in seen:
            raise FileFormatError(f"ASF file '{path}' has no ':{sec}' section; is it an ASF skeleton?")
    bones = {"root": root, **bones}
    _link(bones, hierarchy, path)
    for b in bones.values():
        bad = [d for d in b.dof if d not in ("rx", "ry", "rz")]
        if bad and b.name != "root":
            raise FileFormatError(f"ASF file '{path}' bone {b.name!r} has degrees of freedom {bad}; "
                                  "only rx, ry, rz are supported")
    ordered: dict[str, ASFBone] = {}
    todo = ["root"]
    while todo:
        name = todo.pop(0)
        ordered[name] = bones[name]
        todo.extend(bones[name].children)
    return ASFSkeleton(path=path, bones=ordered, angle_scale=angle_scale, root_order=root_order)


def parse_amc(path: str | os.PathLike[str], skeleton: ASFSkeleton) -> dict[str, np.ndarray]:
    """Parse an AMC motion file against its skeleton.

    Returns
    -------
    dict of str to ndarray of shape (n_frames, n_dof)
        Values per bone (the root has its ``order`` columns), angles in the ASF's units (an AMC header
        ``:DEGREES`` / ``:RADIANS`` that differs is converted). Bones with degrees of freedom that a
        frame omits are NaN there.

    Raises
    ------
    FileFormatError
        If the file is missing or empty, names a bone the ASF lacks, gives a bone the wrong number of
        values, holds a non-numeric value, or its frame numbers are not consecutive.
    """
    path = Path(path)
    lines = _read_text(path, "AMC").splitlines()
    ndof = {
        name: (len(skeleton.root_order) if name == "root" else len(b.dof))
        for name, b in skeleton.bones.items()
    }
    frames: list[dict[str, list[float]]] = []
    frame_re = re.compile(r"^\d+$")
    numbers: list[int] = []
    amc_scale: float | None = None
    for no, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith(":"):
            key = line[1:].strip().lower()
            if key in ("degrees", "radians"):
                amc_scale = np.pi / 180.0 if key == "degrees" else 1.0
            continue
        if frame_re.match(line):
            if numbers and int(line) != numbers[-1] + 1:
                raise FileFormatError(
                    f"AMC file '{path}' line {no}: frame number {int(line)} follows {numbers[-1]}; "
                    "expected consecutive frames"
                )
            numbers.append(int(line))
            frames.append({})
            continue
        toks = line.split()
        if not frames:
            raise FileFormatError(
                f"AMC file '{path}' line {no}: expected a frame number before bone values; found {toks[0]!r}"
            )
        name = toks[0]
        if name not in ndof:
            raise FileFormatError(
                f"AMC file '{path}' line {no}: bone {name!r} is not in the ASF skeleton '{skeleton.path}'"
            )
        if len(toks) - 1 != ndof[name]:
            raise FileFormatError(
                f"AMC file '{path}' line {no}: bone {name!r} has {len(toks) - 1} values; "
                f"the ASF gives it {ndof[name]} degrees of freedom"
            )
        frames[-1][name] = [_num(path, "AMC", no, t, f"value of {name!r}") for t in toks[1:]]
    if not frames:
        raise FileFormatError(f"AMC file '{path}' holds no frames; expected frame numbers and bone values")
    out = {}
    for name, k in ndof.items():
        if k == 0:
            continue
        arr = np.full((len(frames), k), np.nan)
        for i, fr in enumerate(frames):
            if name in fr:
                arr[i] = fr[name]
        if amc_scale is not None and amc_scale != skeleton.angle_scale:  # ':RADIANS' AMC, degrees ASF
            rot = [
                k
                for k, d in enumerate(skeleton.root_order if name == "root" else skeleton.bones[name].dof)
                if d.startswith("r")
            ]
            arr[:, rot] *= amc_scale / skeleton.angle_scale
        out[name] = arr
    return out


def asf_positions(skeleton: ASFSkeleton, motion: dict[str, np.ndarray]) -> tuple[dict, dict]:
    """Global start and end position of every bone by forward kinematics.

    Parameters
    ----------
    skeleton : ASFSkeleton
    motion : dict
        From :func:`parse_amc`; NaN values (omitted bones) count as zero rotation.

    Returns
    -------
    start, end : dict of str to ndarray of shape (n_frames, 3)
        In ASF length units.
    """
    n = len(next(iter(motion.values())))
    scale = skeleton.angle_scale
    rot: dict[str, np.ndarray] = {}
    start: dict[str, np.ndarray] = {}
    end: dict[str, np.ndarray] = {}
    for name, b in skeleton.bones.items():
        axes = "".join(d[1] for d in (skeleton.root_order if name == "root" else b.dof) if d.startswith("r"))
        c = euler_matrix(b.axis_order[::-1], (b.axis * scale)[::-1][None, :])[0]
        vals = np.nan_to_num(motion.get(name, np.zeros((n, 0))))
        if name == "root":
            order = skeleton.root_order
            rcols = [k for k, d in enumerate(order) if d.startswith("r")]
            tcols = {d[1]: k for k, d in enumerate(order) if d.startswith("t")}
            pos = np.zeros((n, 3))
            if vals.shape[1]:
                for ax, k in tcols.items():
                    pos[:, "xyz".index(ax)] = vals[:, k]
            r = vals[:, rcols] if vals.shape[1] else np.zeros((n, 0))
            local = euler_matrix(axes[::-1], r[:, ::-1] * scale) if axes and r.shape[1] else np.eye(3)[None]
            rot[name] = c @ local @ c.T
            start[name] = end[name] = pos
            continue
        local = euler_matrix(axes[::-1], vals[:, ::-1] * scale) if axes else np.eye(3)[None]
        parent_rot = rot[b.parent] if b.parent else np.eye(3)[None]
        rot[name] = parent_rot @ c @ local @ c.T
        start[name] = end[b.parent] if b.parent else np.zeros((n, 3))
        end[name] = start[name] + b.length * np.einsum(
            "nij,j->ni", np.broadcast_to(rot[name], (n, 3, 3)), b.direction
        )
    return start, end
