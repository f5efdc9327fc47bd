"""The automatic initialisation's view of the clip: the background model, the foreground threshold and
the person's blobs followed through sampled frames, with the facing; optionally guided to the person that
:mod:`vid2gait.people` chose (:class:`PersonGuide`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...errors import TrackingError
from ..foreground import _background as sil_mod

__all__ = ["PersonGuide", "Scene", "scene", "holds"]

_N_BACKGROUND = 25  # frames in the temporal median
_NOISY_THRESHOLD = 20.0  # above this foreground threshold (grey levels), frames are denoised first


@dataclass(frozen=True, eq=False)
class PersonGuide:
    """Where the chosen person is (:mod:`vid2gait.people`): the automatic initialisation follows that
    person's blob, not the largest one, takes the facing from the person's own travel, and fits one of
    the frames where the whole body is in view.

    ``box_at(frame)``: the person's box ``(x0, y0, x1, y1)`` in input pixels, or None where unseen;
    ``candidates``: frames to fit (clip frames); ``facing``: +1 right, -1 left, None to measure it.
    """

    box_at: Callable[[int], np.ndarray | None]
    candidates: tuple[int, ...]
    facing: int | None = None

    def centre(self, frame: int, factor: float) -> np.ndarray | None:
        """The box's centre at ``frame`` in working pixels of ``factor`` (None where unseen)."""
        box = self.box_at(frame)
        if box is None:
            return None
        return (np.array([box[0] + box[2], box[1] + box[3]], float) / 2 + 0.5) / factor - 0.5


@dataclass(eq=False)
class Scene:
    """The clip's working frames, background model and foreground threshold, and the person's blobs."""

    arr: np.ndarray
    work: np.ndarray
    factor: float
    bg: np.ndarray
    thr_map: float | np.ndarray
    noisy: bool
    min_area: int
    track: list
    facing: int
    in_place: bool


def scene(arr: np.ndarray, near: tuple[float, float] | None, guide: PersonGuide | None) -> Scene:
    """Background model, threshold, and the person's blobs followed through sampled frames, with the
    facing (the guide's, else from the blobs' travel) and whether the person walks in place."""
    n, h, w = arr.shape[:3]
    idx = np.unique(np.linspace(0, n - 1, min(n, _N_BACKGROUND)).round().astype(int))
    work, factor = sil_mod.working_frames(arr, idx)
    bg = sil_mod.background(work)
    diffs = np.stack([sil_mod.difference(f, bg) for f in work])
    thr = sil_mod.threshold(diffs[:, ::4, ::4], work.shape[-1])
    noisy = thr > _NOISY_THRESHOLD
    if noisy:
        work = sil_mod.denoise(work)
        bg = sil_mod.background(work)
        diffs = np.stack([sil_mod.difference(f, bg) for f in work])
        thr = sil_mod.threshold(diffs[:, ::4, ::4], work.shape[-1])
    hw, ww = bg.shape[:2]
    min_area = max(20, int(2e-4 * hw * ww))
    near_w = None if near is None else (np.asarray(near, float) + 0.5) / factor - 0.5
    targets = _targets(idx, guide, factor)
    track = _follow(diffs > thr, idx, min_area, near_w, targets)
    if not track:
        raise TrackingError(
            f"no moving person found in the {n}-frame {w}x{h} clip: no foreground region of {min_area} "
            f"pixels or more differs from the background by more than {thr:.1f} grey levels in any of "
            f"{len(idx)} sampled frames{' near the chosen person' if guide else ''}; check that the person "
            "moves and the camera is still")
    facing, in_place = _facing(track)
    thr_map: float | np.ndarray = thr
    if in_place:  # the background holds the static trunk and head: paint them out
        region = sil_mod.motion_region([b for _, b in track], bg.shape[:2])
        bg, thr_map = sil_mod.clean_background(bg, region, thr)
        diffs = np.stack([sil_mod.difference(f, bg) for f in work])
        track = _follow(diffs > thr_map, idx, min_area, near_w, targets) or track
        facing = _facing_in_place(track)
    if guide is not None and guide.facing is not None and not in_place:
        facing = guide.facing  # the person's own travel (the blobs may have merged with another's)
    return Scene(arr, work, factor, bg, thr_map, noisy, min_area, track, facing, in_place)


def _targets(idx: np.ndarray, guide: PersonGuide | None, factor: float) -> list[np.ndarray | None] | None:
    """Per sampled frame, the guide's box centre (working pixels; None where the person is unseen)."""
    if guide is None:
        return None
    return [guide.centre(int(f), factor) for f in idx]


def _follow(masks: np.ndarray, idx: np.ndarray, min_area: int, near: np.ndarray | None,
            targets: list[np.ndarray | None] | None = None) -> list[tuple[int, sil_mod.Blob]]:
    """The person's blob in each sampled frame where one is found: with ``targets`` (a guide's box
    centres, None where the person is unseen) the blob holding each frame's target, else the one nearest
    ``near`` first and then following the centroid."""
    out: list[tuple[int, sil_mod.Blob]] = []
    previous = None
    for k, (f_idx, m) in enumerate(zip(idx, masks)):
        target = targets[k] if targets is not None else None
        if targets is not None and target is None:
            continue
        found = sil_mod.blobs(sil_mod.clean(m), min_area=min_area)
        if target is not None:
            blob = sil_mod.pick(found, near=target)
            if blob is not None and not holds(blob, target):
                blob = None
        else:
            blob = sil_mod.pick(found, near=near if not out else None, previous=previous)
        if blob is not None:
            out.append((int(f_idx), blob))
            previous = blob
    return out


def _facing(track: list[tuple[int, sil_mod.Blob]]) -> tuple[int, bool]:
    """+1 facing right, -1 left, from the centroid's motion; and whether the person walks in place."""
    t = np.array([f for f, _ in track], float)
    x = np.array([b.centroid[0] for _, b in track])
    height = float(np.median([b.height for _, b in track]))
    if len(t) >= 2 and np.ptp(t) > 0:
        slope = np.polyfit(t, x, 1)[0]
        travel = abs(slope) * np.ptp(t)
        if travel > 0.25 * height:
            return (1 if slope > 0 else -1), False
    return _facing_in_place(track), True


def _facing_in_place(track: list[tuple[int, sil_mod.Blob]]) -> int:
    """Facing of a person walking in place: the feet point forward, so the lowest rows of the silhouette
    reach further toward the facing side than the ankles do, in most frames."""
    votes = 0
    for _, b in track:
        ys, xs = np.nonzero(b.mask)
        y_bot = ys.max()
        low = xs[ys >= y_bot - 0.02 * b.height]
        mid = xs[(ys >= y_bot - 0.12 * b.height) & (ys < y_bot - 0.06 * b.height)]
        if len(low) and len(mid):
            votes += int(np.sign((low.max() - mid.max()) - (mid.min() - low.min())))
    return 1 if votes >= 0 else -1


def holds(blob: sil_mod.Blob, target: np.ndarray | None) -> bool:
    """Whether the blob's box holds the guide's point (the blob is the chosen person's, not a neighbour's)."""
    if target is None:
        return False
    x0, y0, x1, y1 = blob.bbox
    return bool(x0 <= target[0] <= x1 and y0 <= target[1] <= y1)
