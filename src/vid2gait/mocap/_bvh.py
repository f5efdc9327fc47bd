"""BVH (Biovision hierarchy) parsing and forward kinematics."""

from __future__ import annotations

import logging
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import FileFormatError
from ._geometry import euler_matrix

__all__ = ["BVHJoint", "BVHData", "parse_bvh", "bvh_positions"]

#: Most channels one joint may declare: 3 positions and 3 rotations, and room for scale channels; a
#: larger count is a corrupt file, not a skeleton.
_MAX_CHANNELS = 9

#: Frame times a capture may have, seconds (1 MHz .. one frame a minute); others are corrupt values
#: that would resample to no frames or to billions.
_FRAME_TIME_S = (1e-6, 60.0)

logger = logging.getLogger(__name__)

_POS = {"xposition": 0, "yposition": 1, "zposition": 2}
_ROT = {"xrotation": "x", "yrotation": "y", "zrotation": "z"}


@dataclass
class BVHJoint:
    """One joint of a BVH hierarchy; an ``End Site`` is a joint without channels named ``<parent>_end``."""

    name: str
    parent: int | None
    offset: np.ndarray
    channels: tuple[str, ...] = ()
    first_channel: int = 0
    children: list[int] = field(default_factory=list)
    end_site: bool = False


@dataclass
class BVHData:
    """A parsed BVH file: hierarchy, motion ``(n_frames, n_channels)`` and frame time in seconds."""

    path: Path
    joints: list[BVHJoint]
    motion: np.ndarray
    frame_time: float

    def index(self, name: str) -> int:
        for i, j in enumerate(self.joints):
            if j.name == name:
                return i
        raise KeyError(name)


def _read_text(path: Path, kind: str) -> str:
    try:
        return path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise FileFormatError(f"{kind} file '{path}' does not exist; check the path") from None
    except OSError as exc:
        raise FileFormatError(f"could not read {kind} file '{path}': {exc.strerror or exc}") from exc


def parse_bvh(path: str | os.PathLike[str]) -> BVHData:
    """Parse a BVH file.

    Parameters
    ----------
    path : path-like
        The ``.bvh`` file.

    Returns
    -------
    BVHData

    Raises
    ------
    FileFormatError
        If the file is missing, its hierarchy is malformed, a value is not a number, or the motion block
        holds fewer or more values than ``Frames`` times the number of channels.
    """
    path = Path(path)
    text = _read_text(path, "BVH")
    parts = re.split(r"^[ \t]*MOTION[ \t]*\r?$", text, maxsplit=1, flags=re.MULTILINE)
    if len(parts) != 2:
        raise FileFormatError(f"BVH file '{path}' has no MOTION section; expected HIERARCHY then MOTION")
    head, motion_text = parts
    tokens = head.replace("{", " { ").replace("}", " } ").split()
    if not tokens or tokens[0].upper() != "HIERARCHY":
        found = tokens[0] if tokens else "an empty file"
        raise FileFormatError(f"BVH file '{path}' must start with HIERARCHY; found {found!r}")
    joints, n_channels = _HierarchyParser(path, tokens).parse()
    motion, frame_time = _parse_motion(path, motion_text, n_channels)
    return BVHData(path=path, joints=joints, motion=motion, frame_time=frame_time)


class _HierarchyParser:
    """Reads the tokens of a BVH HIERARCHY block (after ``HIERARCHY``) into joints, in file order."""

    def __init__(self, path: Path, tokens: list[str]) -> None:
        self.path = path
        self.tokens = tokens
        self.pos = 1
        self.joints: list[BVHJoint] = []
        self.stack: list[int] = []
        self.n_channels = 0

    def parse(self) -> tuple[list[BVHJoint], int]:
        """The joints and the total channel count; a ``FileFormatError`` for a malformed hierarchy."""
        path, tokens = self.path, self.tokens
        while self.pos < len(tokens):
            tok = tokens[self.pos]
            up = tok.upper()
            if up in ("ROOT", "JOINT") or (
                up == "END" and self.pos + 1 < len(tokens) and tokens[self.pos + 1].upper() == "SITE"
            ):
                self._open_joint(tok, up)
            elif up == "OFFSET":
                vals = self._need(4, "three OFFSET values")[1:]
                self.joints[self.stack[-1]].offset = np.array([self._number(v, "OFFSET value") for v in vals])
                self.pos += 4
            elif up == "CHANNELS":
                self._channels()
            elif tok == "}":
                if not self.stack:
                    raise FileFormatError(f"BVH file '{path}' hierarchy has an unmatched '}}'")
                self.stack.pop()
                self.pos += 1
            else:
                raise FileFormatError(f"BVH file '{path}' hierarchy: unexpected token {tok!r}")
        if self.stack:
            raise FileFormatError(
                f"BVH file '{path}' hierarchy is not closed: joint {self.joints[self.stack[-1]].name!r}"
            )
        if not self.joints:
            raise FileFormatError(f"BVH file '{path}' has no ROOT joint")
        return self.joints, self.n_channels

    def _need(self, k: int, what: str) -> list[str]:
        if self.pos + k > len(self.tokens):
            raise FileFormatError(f"BVH file '{self.path}' hierarchy ends early; expected {what}")
        return self.tokens[self.pos : self.pos + k]

    def _number(self, tok: str, what: str) -> float:
        try:
            return float(tok)
        except ValueError:
            raise FileFormatError(f"BVH file '{self.path}': {what} {tok!r} is not a number") from None

    def _open_joint(self, tok: str, up: str) -> None:
        """``ROOT name {``, ``JOINT name {`` or ``End Site {``: a new joint, child of the open one."""
        path, joints, stack = self.path, self.joints, self.stack
        end_site = up == "END"
        if end_site:
            if not stack:
                raise FileFormatError(f"BVH file '{path}': End Site outside any joint")
            name = joints[stack[-1]].name + "_end"
        else:
            name = self._need(2, f"a name after {tok}")[1]
            if up == "ROOT" and joints:
                raise FileFormatError(f"BVH file '{path}' has a second ROOT {name!r}; expected one")
        self.pos += 2
        if self._need(1, "'{'")[0] != "{":
            raise FileFormatError(
                f"BVH file '{path}': expected '{{' after {name!r}; found {self.tokens[self.pos]!r}"
            )
        self.pos += 1
        parent = stack[-1] if stack else None
        joints.append(BVHJoint(name=name, parent=parent, offset=np.zeros(3), end_site=end_site))
        if parent is not None:
            joints[parent].children.append(len(joints) - 1)
        stack.append(len(joints) - 1)

    def _channels(self) -> None:
        """``CHANNELS k name ...`` of the open joint."""
        k = _channel_count(self.path, self._number(self._need(2, "a channel count")[1], "channel count"))
        names = tuple(c.lower() for c in self._need(2 + k, f"{k} channel names")[2:])
        joint = self.joints[self.stack[-1]]
        bad = [c for c in names if c not in _POS and c not in _ROT]
        if bad:
            raise FileFormatError(
                f"BVH file '{self.path}' joint {joint.name!r} has unknown channels {bad}; "
                "expected X/Y/Z position and rotation channels"
            )
        joint.channels = names
        joint.first_channel = self.n_channels
        self.n_channels += k
        self.pos += 2 + k


def _channel_count(path: Path, k: float) -> int:
    """A joint's channel count: a whole number in 0..:data:`_MAX_CHANNELS`, or a ``FileFormatError``."""
    if not np.isfinite(k) or k != int(k) or not 0 <= k <= _MAX_CHANNELS:
        raise FileFormatError(f"BVH file '{path}': channel count {k!r} is not a whole number in "
                              f"0..{_MAX_CHANNELS}")
    return int(k)


def _parse_motion(path: Path, text: str, n_channels: int) -> tuple[np.ndarray, float]:
    lines = [ln.strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln]
    header: dict[str, str] = {}
    k = 0
    while k < len(lines) and k < 2 and ":" in lines[k]:
        key, _, val = lines[k].partition(":")
        header[key.strip().lower()] = val.strip()
        k += 1
    for key, want in (("frames", "Frames: N"), ("frame time", "Frame Time: seconds")):
        if key not in header:
            raise FileFormatError(f"BVH file '{path}' MOTION section lacks the '{want}' line")
    try:
        n_frames = int(header["frames"])
        frame_time = float(header["frame time"])
    except ValueError:
        raise FileFormatError(
            f"BVH file '{path}': Frames {header['frames']!r} / Frame Time {header['frame time']!r} "
            "are not numbers"
        ) from None
    if n_frames < 1:
        raise FileFormatError(f"BVH file '{path}' declares {n_frames} frames; expected at least 1")
    if not (_FRAME_TIME_S[0] <= frame_time <= _FRAME_TIME_S[1]):
        raise FileFormatError(f"BVH file '{path}': Frame Time must be {_FRAME_TIME_S[0]:g} .. "
                              f"{_FRAME_TIME_S[1]:g} s; found {frame_time!r}")
    rows = lines[k:]
    tokens = " ".join(rows).split()
    try:
        values = np.array(tokens, dtype=float)
    except ValueError:
        for i, row in enumerate(rows):
            for t in row.split():
                try:
                    float(t)
                except ValueError:
                    raise FileFormatError(
                        f"BVH file '{path}' motion frame {i}: {t!r} is not a number"
                    ) from None
        raise  # pragma: no cover - np.array and float() accept the same strings
    need = n_frames * n_channels
    if values.size != need:
        what = "truncated" if values.size < need else "has extra values"
        raise FileFormatError(
            f"BVH file '{path}' is {what}: it declares {n_frames} frames of {n_channels} channels "
            f"({need} values) but holds {len(rows)} frame lines with {values.size} values"
        )
    if len(rows) == n_frames:  # one frame per line (else frames wrap over lines: only the total counts)
        for i, row in enumerate(rows):
            k = len(row.split())
            if k != n_channels:
                raise FileFormatError(
                    f"BVH file '{path}' motion frame {i} has {k} values; "
                    f"expected {n_channels} (one per channel)"
                )
    if not np.isfinite(values).all():
        raise FileFormatError(
            f"BVH file '{path}' motion holds {int((~np.isfinite(values)).sum())} non-finite values"
        )
    return values.reshape(n_frames, n_channels), frame_time


def bvh_positions(data: BVHData, frames: slice | None = None) -> np.ndarray:
    """Global joint positions by forward kinematics.

    A joint's local transform is a translation (its position channels where present, else its OFFSET)
    followed by its rotation channels composed in listed order (``Zrotation Xrotation Yrotation`` is
    ``Rz @ Rx @ Ry``), degrees.

    Parameters
    ----------
    data : BVHData
    frames : slice, optional
        Frames to evaluate (default all).

    Returns
    -------
    ndarray of shape (n_frames, n_joints, 3)
        Position of every joint (End Sites included) in the file's units.
    """
    motion = data.motion if frames is None else data.motion[frames]
    n = motion.shape[0]
    rot = np.empty((len(data.joints), n, 3, 3))
    pos = np.empty((n, len(data.joints), 3))
    for i, j in enumerate(data.joints):
        t = np.broadcast_to(j.offset, (n, 3)).copy()
        axes = ""
        cols = []
        pos_cols = {}
        for c, name in enumerate(j.channels):
            if name in _POS:
                pos_cols[_POS[name]] = j.first_channel + c
            else:
                axes += _ROT[name]
                cols.append(j.first_channel + c)
        for ax, col in pos_cols.items():
            t[:, ax] = motion[:, col]
        local = (
            euler_matrix(axes, np.radians(motion[:, cols])) if axes else np.broadcast_to(np.eye(3), (n, 3, 3))
        )
        if j.parent is None:
            rot[i] = local
            pos[:, i] = t
        else:
            rot[i] = rot[j.parent] @ local
            pos[:, i] = pos[:, j.parent] + np.einsum("nij,nj->ni", rot[j.parent], t)
    return pos
