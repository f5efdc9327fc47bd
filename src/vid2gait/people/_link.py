"""Linking per-frame detections into person tracks: constant-velocity prediction, Hungarian assignment
on box overlap, gaps bridged by the prediction, and merged blobs of people crossing recognised.

When two people cross, their blobs merge into one box that covers both predicted boxes: neither track
takes it (it would corrupt both boxes); both coast on their prediction until they part, or until a HOG
box picks one of them out.
"""

from __future__ import annotations

from array import array
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from ._detect import CUE_BRIDGED, CUE_DETECTOR, Detection
from ._options import PeopleOptions

__all__ = ["TrackState", "Linker"]

#: Confidence of a bridged frame: the prediction is a guess, not a measurement.
_BRIDGED_CONFIDENCE = 0.2


@dataclass
class TrackState:
    """One person track while the clip is read (work pixels).

    Its frames are consecutive (every active track records every frame), so they are kept as the
    first frame and a count; the per-frame values in compact arrays (about 30 bytes a frame), so that
    memory grows by little more than the tracks' boxes over a long clip.
    """

    ident: int
    box: np.ndarray
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))
    last_detected: int = 0
    n_detected: int = 0
    first: int = -1
    boxes: array = field(default_factory=lambda: array("f"))
    cues: array = field(default_factory=lambda: array("b"))
    confidence: array = field(default_factory=lambda: array("f"))
    legs: array = field(default_factory=lambda: array("f"))

    @property
    def n(self) -> int:
        """Frames recorded."""
        return len(self.cues)

    @property
    def last_frame(self) -> int:
        return self.first + self.n - 1

    def frames_array(self) -> np.ndarray:
        return np.arange(self.first, self.first + self.n)

    def boxes_array(self) -> np.ndarray:
        return np.array(self.boxes, dtype=float).reshape(-1, 4)

    def predicted(self, frame: int) -> np.ndarray:
        """The box predicted at ``frame`` by constant velocity of the centre, size kept."""
        shift = self.velocity * (frame - (self.last_frame if self.n else frame))
        return self.box + np.array([shift[0], shift[1], shift[0], shift[1]])

    def record(self, frame: int, box: np.ndarray, cue: int, confidence: float) -> None:
        if not self.n:
            self.first = frame
        self.boxes.extend(float(v) for v in box)
        self.cues.append(cue)
        self.confidence.append(confidence)
        self.legs.append(float("nan"))

    def trim(self) -> None:
        """Drop the bridged frames after the last detection (a track ends where it was last seen)."""
        while self.n and self.cues[-1] == CUE_BRIDGED:
            for seq in (self.cues, self.confidence, self.legs):
                seq.pop()
            del self.boxes[-4:]


def _cover(det: np.ndarray, box: np.ndarray) -> float:
    """Share of ``box``'s area inside ``det``."""
    ix = min(det[2], box[2]) - max(det[0], box[0])
    iy = min(det[3], box[3]) - max(det[1], box[1])
    area = (box[2] - box[0]) * (box[3] - box[1])
    return float(ix * iy / area) if ix > 0 and iy > 0 and area > 0 else 0.0


class Linker:
    """Frame-to-frame linking of detections into :class:`TrackState` objects."""

    def __init__(self, options: PeopleOptions, fps: float) -> None:
        self.options = options
        self.max_gap = max(1, round(options.max_gap_s * fps))
        self.active: list[TrackState] = []
        self.finished: list[TrackState] = []
        self._next_ident = 0

    def predictions(self, frame: int) -> list[np.ndarray]:
        """Predicted boxes of the active tracks at ``frame`` (for the HOG detector's regions)."""
        return [t.predicted(frame) for t in self.active]

    def update(self, frame: int, detections: list[Detection], predicted: list[np.ndarray] | None = None
               ) -> list[TrackState]:
        """Link ``detections`` of ``frame`` (``predicted``: :meth:`predictions` of the frame, if already
        made); returns the tracks that got a detection this frame."""
        if predicted is None:
            predicted = self.predictions(frame)
        merged = {i for i, d in enumerate(detections)
                  if d.cue != CUE_DETECTOR and self._is_merge(d.box, predicted)}
        free = [i for i in range(len(detections)) if i not in merged]
        pairs = self._assign(predicted, [detections[i].box for i in free])
        matched_tracks, used = set(), set()
        updated = []
        for ti, fj in pairs:
            det = detections[free[fj]]
            self._correct(self.active[ti], frame, det)
            matched_tracks.add(ti)
            used.add(free[fj])
            updated.append(self.active[ti])
        for ti, track in enumerate(self.active):
            if ti not in matched_tracks:
                track.record(frame, predicted[ti], CUE_BRIDGED, _BRIDGED_CONFIDENCE)
                track.box = predicted[ti]
        claimed = [t.box for t in updated]
        for j in free:
            if j not in used and self._starts_track(detections[j], claimed):
                track = TrackState(self._next_ident, detections[j].box.copy())
                self._next_ident += 1
                self._correct(track, frame, detections[j])
                self.active.append(track)
                updated.append(track)
                claimed.append(track.box)
        self._retire(frame)
        return updated

    def finish(self) -> list[TrackState]:
        """End every track; returns all tracks with enough detected frames, in order of first frame."""
        for track in self.active:
            track.trim()
        self.finished += self.active
        self.active = []
        keep = [t for t in self.finished if t.n_detected >= self.options.min_track_frames]
        return sorted(keep, key=lambda t: (t.first, t.ident))

    def _is_merge(self, det: np.ndarray, predicted: list[np.ndarray]) -> bool:
        """Whether ``det`` covers two predicted people of about its height (side by side, crossing)."""
        opt = self.options
        height = det[3] - det[1]
        covered = [p for p in predicted
                   if _cover(det, p) >= opt.merge_cover and p[3] - p[1] >= opt.merge_height_share * height]
        return len(covered) >= 2

    def _assign(self, predicted: list[np.ndarray], boxes: list[np.ndarray]) -> list[tuple[int, int]]:
        if not predicted or not boxes:
            return []
        iou = _iou_matrix(np.array(predicted), np.array(boxes))
        rows, cols = linear_sum_assignment(-iou)
        return [(int(r), int(c)) for r, c in zip(rows, cols) if iou[r, c] >= self.options.link_iou]

    def _correct(self, track: TrackState, frame: int, det: Detection) -> None:
        opt = self.options
        if track.n:
            pred = track.predicted(frame)
            box = opt.box_gain * det.box + (1.0 - opt.box_gain) * pred
            last = np.array(track.boxes[-4:], dtype=float)
            step = (_centre(box) - _centre(last)) / max(1, frame - track.last_frame)
            track.velocity = opt.velocity_gain * step + (1.0 - opt.velocity_gain) * track.velocity
        else:
            box = det.box.copy()
        track.box = box
        track.last_detected = frame
        track.n_detected += 1
        track.record(frame, box, det.cue, det.confidence)

    def _starts_track(self, det: Detection, claimed: list[np.ndarray]) -> bool:
        """A new track starts on a person-shaped detection that is not a fragment of a tracked one."""
        opt = self.options
        w, h = det.box[2] - det.box[0], det.box[3] - det.box[1]
        if h < opt.min_blob_height or h < opt.min_blob_aspect * w:
            return False
        return all(_cover(c, det.box) < opt.merge_cover for c in claimed)

    def _retire(self, frame: int) -> None:
        still = []
        for track in self.active:
            if frame - track.last_detected > self.max_gap:
                track.trim()
                self.finished.append(track)
            else:
                still.append(track)
        self.active = still


def _iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of every box of ``a`` (m, 4) with every box of ``b`` (n, 4): shape (m, n)."""
    ix = np.clip(np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0]), 0, None)
    iy = np.clip(np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1]), 0, None)
    inter = ix * iy
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union = area_a[:, None] + area_b[None, :] - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)


def _centre(box: np.ndarray) -> np.ndarray:
    return np.array([0.5 * (box[0] + box[2]), 0.5 * (box[1] + box[3])])
