"""Tracked (or detected) legs against legs marked by hand on real footage.

The marks (``fixtures/people/vtest_walker_legs.json``) give, on some frames, each leg's knee and ankle and
the hips, with which leg is which followed between the marked frames in chains, but not which chain leg
is the near one. So a leg is compared two ways: **either labelling** (per frame, the pairing of the two
tracked legs with the two marked legs that fits best: the misfit alone) and **chain labelling** (one
pairing per chain, the best one: a tracker that keeps its legs' identities agrees there as well as with
either; the frames where the two pairings differ are its swaps). Angles are image-plane, from vertical:
the thigh (hip to knee) and the shank (knee to ankle), in a side view the sagittal ones.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..conventions import KEYPOINT_NAMES

__all__ = ["CONFIDENTLY_WRONG_DEG", "LegAgreement", "leg_agreement", "segment_angle"]

#: a reported leg whose thigh or shank is this far off the marks is wrong, not noisy: four times the
#: marks' own spread (thigh 4.6 deg, shank 5.2 deg rms between two markings of the same frames)
CONFIDENTLY_WRONG_DEG = 20.0
_K = {k: i for i, k in enumerate(KEYPOINT_NAMES)}
_SIDES = {"left": "right", "right": "left"}


def segment_angle(a: np.ndarray, b: np.ndarray) -> float:
    """The image-plane angle (degrees) of the segment from ``a`` down to ``b``, from vertical, positive
    toward +x."""
    return math.degrees(math.atan2(float(b[0] - a[0]), float(b[1] - a[1])))


def _wrap(d: float) -> float:
    return abs((d + 180.0) % 360.0 - 180.0)


@dataclass(frozen=True)
class _Pair:
    """One tracked leg against one marked leg in one frame: thigh and shank errors (degrees)."""

    thigh: float
    shank: float

    @property
    def worst(self) -> float:
        return max(self.thigh, self.shank)


def _pair(tracked: tuple[np.ndarray, np.ndarray, np.ndarray], hip: np.ndarray, marked: dict) -> _Pair:
    th, tk, ta = tracked
    mk, ma = np.asarray(marked["knee"], float), np.asarray(marked["ankle"], float)
    return _Pair(_wrap(segment_angle(th, tk) - segment_angle(hip, mk)),
                 _wrap(segment_angle(tk, ta) - segment_angle(mk, ma)))


@dataclass(frozen=True)
class LegAgreement:
    """:func:`leg_agreement`'s figures: per tracked leg (``near``, ``far``) the marked leg-frames, the
    share reported, and where reported the thigh and shank RMSE (degrees) and the share more than
    :data:`CONFIDENTLY_WRONG_DEG` off, with either labelling and with the chain labelling; over both legs
    the confidently wrong share of the reported leg-frames (either labelling), the counts of reported,
    wrong and marked leg-frames, and the swaps (frames where the best pairing is not the
    chain's, among those with both legs reported and the identities sure)."""

    frames: int
    legs: dict
    confidently_wrong: float
    reported_leg_frames: int
    wrong_leg_frames: int
    marked_leg_frames: int
    swaps: str

    def to_dict(self) -> dict:
        return {"frames": self.frames, "legs": self.legs, "confidently_wrong": self.confidently_wrong,
                "reported_leg_frames": self.reported_leg_frames, "wrong_leg_frames": self.wrong_leg_frames,
                "marked_leg_frames": self.marked_leg_frames, "swaps": self.swaps}


def _tracked_legs(kp: np.ndarray, reported: bool, facing: str) -> dict[str, tuple | None]:
    """The tracked legs of one frame, ``near`` (the facing side: toward the camera) and ``far``, as
    (hip, knee, ankle) arrays, None where not reported."""
    out: dict[str, tuple | None] = {}
    for role, side in (("near", facing), ("far", _SIDES[facing])):
        pts = tuple(kp[_K[f"{side}_{j}"]] for j in ("hip", "knee", "ankle"))
        out[role] = pts if reported and all(np.isfinite(p).all() for p in pts) else None
    return out


def _frame_pairs(kp: np.ndarray, reported: bool, facing: str, mark: dict, offset: np.ndarray) -> dict:
    """One marked frame: ``pairs[(role, marked id)]`` for every tracked leg and marked leg present, the
    marked legs' ids and whether the identities are sure."""
    hip = np.asarray(mark["hip"], float) - offset
    marked = {}
    for leg in mark["legs"].values():
        if leg["knee"] is not None and leg["ankle"] is not None:
            marked[leg["id"]] = {"knee": np.asarray(leg["knee"], float) - offset,
                                 "ankle": np.asarray(leg["ankle"], float) - offset}
    tracked = _tracked_legs(kp, reported, facing)
    pairs = {(role, mid): _pair(t, hip, m) for role, t in tracked.items() if t is not None
             for mid, m in marked.items()}
    return {"pairs": pairs, "ids": sorted(marked), "sure": not mark.get("id_unsure", False),
            "tracked": [r for r, t in tracked.items() if t is not None]}


def _best_pairing(fr: dict) -> dict[str, str]:
    """Per frame, the tracked role -> marked id pairing with the least summed worst error (either
    labelling); a single tracked or marked leg goes with its best counterpart."""
    roles, ids = fr["tracked"], fr["ids"]
    best, best_cost = {}, math.inf
    for perm in itertools.permutations(ids, min(len(roles), len(ids))):
        for chosen in itertools.permutations(roles, len(perm)):
            cost = sum(fr["pairs"][(r, m)].worst for r, m in zip(chosen, perm))
            if cost < best_cost:
                best, best_cost = dict(zip(chosen, perm)), cost
    return best


def _chain_pairings(frames: list[dict]) -> dict[str, dict[str, str]]:
    """Per chain (the id's leading digit), the one near/far pairing with the least summed error."""
    chains = sorted({i[:-1] for fr in frames for i in fr["ids"]})
    out = {}
    for c in chains:
        options = [{"near": f"{c}A", "far": f"{c}B"}, {"near": f"{c}B", "far": f"{c}A"}]
        costs = [sum(fr["pairs"][(r, m)].worst for fr in frames for r, m in opt.items()
                     if (r, m) in fr["pairs"]) for opt in options]
        out[c] = options[int(np.argmin(costs))]
    return out


def _summary(errs: list[_Pair]) -> dict:
    if not errs:
        return {"thigh_rmse": None, "shank_rmse": None, "wrong": None}
    t, s = np.array([e.thigh for e in errs]), np.array([e.shank for e in errs])
    return {"thigh_rmse": round(float(np.sqrt(np.mean(t ** 2))), 1),
            "shank_rmse": round(float(np.sqrt(np.mean(s ** 2))), 1),
            "wrong": round(float(np.mean([e.worst > CONFIDENTLY_WRONG_DEG for e in errs])), 3)}


def leg_agreement(keypoints: np.ndarray, confidence: np.ndarray, marks: dict, first: int, facing: str,
                  offset: tuple[float, float] = (0.0, 0.0)) -> LegAgreement | None:
    """Compare the legs of ``keypoints`` (n, 15, 2; input px of a clip whose frame 0 is the marked video's
    frame ``first``, cropped at ``offset``) with the hand marks ``marks`` (the legs file's dict). A frame
    is reported where ``confidence`` > 0; a leg where its hip, knee and ankle are finite. ``facing``:
    the tracked person's facing (its side is the near leg). None where no marked frame is in the clip."""
    if facing not in _SIDES:
        raise ValueError(f"facing must be 'left' or 'right'; got {facing!r}")
    kp, conf, off = np.asarray(keypoints, float), np.asarray(confidence, float), np.asarray(offset, float)
    frames = []
    for f, mark in sorted(marks["frames"].items(), key=lambda item: int(item[0])):
        u = int(f) - first
        if 0 <= u < len(kp):
            frames.append(_frame_pairs(kp[u], bool(conf[u] > 0), facing, mark, off))
    if not frames:
        return None
    chain = _chain_pairings(frames)
    legs, wrong, n_rep, swaps, eligible = {}, 0, 0, 0, 0
    per: dict[str, tuple[list[_Pair], list[_Pair]]] = {"near": ([], []), "far": ([], [])}
    marked_n = dict.fromkeys(per, 0)
    for fr in frames:
        best = _best_pairing(fr)
        mine = {r: m for c in chain.values() for r, m in c.items() if m in fr["ids"]}
        for role in per:
            marked_n[role] += bool(fr["ids"])
            if role in best:
                per[role][0].append(fr["pairs"][(role, best[role])])
            if role in fr["tracked"] and role in mine:
                per[role][1].append(fr["pairs"][(role, mine[role])])
        if len(fr["tracked"]) == 2 and len(fr["ids"]) == 2 and fr["sure"]:
            eligible += 1
            swaps += best != mine
    for role, (either, chained) in per.items():
        n_rep += len(either)
        wrong += sum(e.worst > CONFIDENTLY_WRONG_DEG for e in either)
        legs[role] = {"marked": marked_n[role],
                      "reported": round(len(either) / max(marked_n[role], 1), 3),
                      "either": _summary(either), "chain": _summary(chained)}
    return LegAgreement(len(frames), legs, round(wrong / n_rep, 3) if n_rep else math.nan, n_rep, int(wrong),
                        sum(marked_n.values()), f"{swaps}/{eligible}")
