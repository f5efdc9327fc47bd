"""Map skeleton joint/bone names of mocap files to the segments vid2gait measures.

Mocap skeletons name the same bone in many ways: CMU ASF (``lfemur``, ``ltibia``, ``lhumerus``,
``lradius``), CMU BVH conversions (``LeftUpLeg``, ``LeftLeg``, ``LeftArm``, ``LeftForeArm``), Bandai Namco
(``UpperLeg_L``, ``LowerLeg_L``, ``UpperArm_L``, ``LowerArm_L``), joint-named rigs (``LeftHip``,
``LeftKnee``, ``LeftShoulder``, ``LeftElbow``). A name is split into a side (left/right) and a body word;
each segment takes the first body word of its priority list that some joint on that side carries.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

__all__ = ["SEGMENTS", "match_segments", "split_side"]

#: Segments measured per side, and the body words that name each, best first. A joint named by a
#: joint-centre word ("knee", "elbow") is where the segment starts, as for a bone name.
SEGMENTS: dict[str, tuple[str, ...]] = {
    "thigh": ("femur", "upleg", "upperleg", "thigh", "hip"),
    "shank": ("tibia", "lowerleg", "shin", "calf", "leg", "knee"),
    "upperarm": ("humerus", "upperarm", "arm", "shoulder"),
    "forearm": ("radius", "forearm", "lowerarm", "elbow"),
}

#: Body words of the segment after each measured one (where its end lies), best first.
END_WORDS: dict[str, tuple[str, ...]] = {
    "thigh": SEGMENTS["shank"],
    "shank": ("foot", "ankle", "talus"),
    "upperarm": SEGMENTS["forearm"],
    "forearm": ("wrist", "hand"),
}

_SEP = r"[_\.\s\-]*"
_PATTERNS = (
    re.compile(rf"^(left|right){_SEP}(.+)$"),
    re.compile(rf"^(.+?){_SEP}(left|right)$"),
    re.compile(r"^(l|r)[_\.\s\-]+(.+)$"),
    re.compile(r"^(.+?)[_\.\s\-]+(l|r)$"),
    re.compile(r"^.*?[_\.\s\-]+(l|r)[_\.\s\-]+(.+)$"),  # "Bip01 L Thigh"
)
_BODY_WORDS = sorted({w for words in (*SEGMENTS.values(), *END_WORDS.values()) for w in words}, key=len)
_PREFIX = re.compile(rf"^(l|r)({'|'.join(sorted(_BODY_WORDS, key=len, reverse=True))})$")


def split_side(name: str) -> tuple[str | None, str]:
    """Split a joint name into (side, body word).

    Parameters
    ----------
    name : str
        Joint or bone name, e.g. ``"LeftUpLeg"``, ``"UpperLeg_L"``, ``"lfemur"``, ``"mixamorig:LeftArm"``.

    Returns
    -------
    side : {'left', 'right'} or None
        None when the name carries no side.
    body : str
        Lower-case body word without separators (``"upleg"``, ``"upperleg"``, ``"femur"``).

    Examples
    --------
    >>> split_side("UpperLeg_L"), split_side("lhumerus"), split_side("RightForeArm")
    (('left', 'upperleg'), ('left', 'humerus'), ('right', 'forearm'))
    """
    s = name.rsplit(":", 1)[-1].strip().lower()
    for k, pat in enumerate(_PATTERNS):
        m = pat.match(s)
        if m:
            a, b = m.groups()
            side, body = (a, b) if k in (0, 2, 4) else (b, a)
            side = {"l": "left", "r": "right"}.get(side, side)
            return side, re.sub(r"[_\.\s\-]", "", body)
    m = _PREFIX.match(s)
    if m:
        return ("left" if m.group(1) == "l" else "right"), m.group(2)
    return None, re.sub(r"[_\.\s\-]", "", s)


def match_segments(names: Iterable[str]) -> tuple[dict[str, str], list[str]]:
    """Find the joint that starts each measured segment, per side.

    Parameters
    ----------
    names : iterable of str
        Joint (BVH) or bone (ASF) names of one skeleton.

    Returns
    -------
    found : dict
        ``"left_thigh"`` (etc.) -> joint name, for the segments found.
    missing : list of str
        The ``"<side>_<segment>"`` keys not found.
    """
    by_key: dict[tuple[str, str], list[str]] = {}
    for n in names:
        side, body = split_side(n)
        if side is not None:
            by_key.setdefault((side, body), []).append(n)
    found: dict[str, str] = {}
    missing: list[str] = []
    for side in ("left", "right"):
        taken: set[str] = set()
        for seg, words in SEGMENTS.items():
            for w in words:
                cands = [c for c in by_key.get((side, w), []) if c not in taken]
                if cands:
                    found[f"{side}_{seg}"] = cands[0]
                    taken.add(cands[0])
                    break
            else:
                missing.append(f"{side}_{seg}")
    return found, missing


def is_end_word(name: str, segment: str) -> bool:
    """Whether ``name`` names the joint where ``segment`` ends (its side not checked)."""
    return split_side(name)[1] in END_WORDS[segment]
