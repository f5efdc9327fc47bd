"""Per-frame person cues: moving blobs from a background model and OpenCV's HOG pedestrian detector.

Both run at a reduced size (``PeopleOptions.work_width``) except the HOG detector, which runs on regions
of the input frame scaled so that the expected person is as tall as the detector's window wants; it runs
every ``hog_every`` frames around the blobs and the tracks' predicted boxes, and over the whole frame
every ``hog_full_every`` frames (people who stand still leave no blob). Boxes are ``(x0, y0, x1, y1)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ._background import MedianBackground
from ._options import PeopleOptions

__all__ = ["CUE_NAMES", "CUE_BRIDGED", "CUE_BLOB", "CUE_DETECTOR", "CUE_BOTH", "Detection", "FrameCues"]

#: Cue codes of a track's frame: bridged (no detection, the predicted box), blob, detector, both.
CUE_BRIDGED, CUE_BLOB, CUE_DETECTOR, CUE_BOTH = 0, 1, 2, 3
CUE_NAMES = ("bridged", "blob", "detector", "both")

#: OpenCV's pedestrian detector (Dalal & Triggs' linear SVM, 64x128 window); OpenCV's stubs lack it.
_PEOPLE_SVM = cv2.HOGDescriptor_getDefaultPeopleDetector  # type: ignore[attr-defined]
#: Foreground parts smaller than this (work pixels) are speckle, not a person's part.
_MIN_PART_AREA = 4
#: HOG window: 64x128 pixels, and the stride of its sliding window.
_HOG_WINDOW = (64, 128)
_HOG_STRIDE = (8, 8)
#: Scale step between HOG pyramid levels and the number of levels: around a box, the person is
#: within -10 %/+20 % of the box's height (blobs lose feet and gain shadows); 3 levels of 1.1 span it.
_HOG_SCALE_STEP = 1.1
_HOG_LEVELS = 3
#: A region for the HOG detector is the box widened by this share of its height each side and
#: heightened by this share above and below (the detector's window holds that much context; more
#: only adds windows to evaluate).
_ROI_SIDE = 0.2
_ROI_VERTICAL = 0.15
#: The region is enlarged so the box's person is this much taller than ``hog_person_px``, the middle
#: of the pyramid's levels.
_ROI_HEADROOM = 1.1
#: Regions are enlarged at most this much (smaller people have too few pixels for HOG cells).
_ROI_MAX_UPSCALE = 3.0
#: Regions smaller than the window after scaling are padded to it by replicating their border.
_ROI_MIN = (_HOG_WINDOW[0] + 8, _HOG_WINDOW[1] + 8)


@dataclass(frozen=True)
class Detection:
    """A person cue in one frame: box in work pixels, cue code, confidence in [0, 1]."""

    box: np.ndarray
    cue: int
    confidence: float


def _box_iou(a: np.ndarray, b: np.ndarray) -> float:
    ix = min(a[2], b[2]) - max(a[0], b[0])
    iy = min(a[3], b[3]) - max(a[1], b[1])
    if ix <= 0 or iy <= 0:
        return 0.0
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return float(inter / union) if union > 0 else 0.0


class FrameCues:
    """The background model and the HOG detector of one clip; :meth:`detect` is called once a frame.

    Parameters
    ----------
    frame_size : (width, height)
        Input frame size, pixels.
    options : PeopleOptions
    """

    #: Confidence of a frame's cue: both cues agree, or one of them alone.
    CONFIDENCE = {CUE_BOTH: 1.0, CUE_BLOB: 0.6, CUE_DETECTOR: 0.6}

    def __init__(self, frame_size: tuple[int, int], options: PeopleOptions) -> None:
        width, height = frame_size
        self.options = options
        self.scale = min(1.0, options.work_width / width)
        self.work_size = (max(1, round(width * self.scale)), max(1, round(height * self.scale)))
        self.detail_scale = min(1.0, options.detail_width / width)
        self.detail_size = (max(1, round(width * self.detail_scale)),
                            max(1, round(height * self.detail_scale)))
        self.background = MedianBackground(options.bg_samples, options.fg_threshold, options.despeckle,
                                           (options.close_width, options.close_height))
        self.hog = cv2.HOGDescriptor(_HOG_WINDOW, (16, 16), (8, 8), (8, 8), 9, 1, -1.0,
                                     cv2.HOGDESCRIPTOR_L2HYS, 0.2, True, _HOG_LEVELS)
        self._full_hog = cv2.HOGDescriptor()  # all pyramid levels: people of any size
        self._full_hog.setSVMDetector(_PEOPLE_SVM())
        self._rotation = 0
        self.hog.setSVMDetector(_PEOPLE_SVM())
        self.foreground: np.ndarray = np.zeros(self.work_size[::-1], np.uint8)

    def runs_hog(self, index: int) -> str:
        """Which HOG run frame ``index`` gets: ``'full'`` (whole frame), ``'regions'`` or ``''``."""
        opt = self.options
        if opt.hog_full_every and index % opt.hog_full_every == 0:
            return "full"
        return "regions" if index % opt.hog_every == 0 else ""

    def reduce(self, frame: np.ndarray, index: int) -> tuple[np.ndarray, np.ndarray | None]:
        """The work-size frame (background model) of an input frame, and its detail-size copy when the
        HOG detector will run on it (bilinear: 5x faster than area averaging, and the background
        model sees the same sampling in every frame)."""
        small = cv2.resize(frame, self.work_size, interpolation=cv2.INTER_LINEAR)
        if not self.runs_hog(index):
            return small, None
        detail = frame if self.detail_scale == 1.0 else cv2.resize(frame, self.detail_size,
                                                                   interpolation=cv2.INTER_LINEAR)
        return small, detail

    def detect(self, index: int, small: np.ndarray, detail: np.ndarray | None, predicted: list[np.ndarray]
               ) -> list[Detection]:
        """The person cues of frame ``index`` (work-size and detail-size frames), given the tracks'
        predicted boxes (work pixels)."""
        opt = self.options
        fg = self.background.foreground(small)
        self.foreground = fg
        blobs = self._blobs(fg)
        hog: list[tuple[np.ndarray, float]] = []
        run = self.runs_hog(index)
        if run == "full" and detail is not None:
            hog += self._hog_full(detail)
        elif run == "regions" and detail is not None:
            for box in self._regions(blobs, predicted):
                hog += self._hog_region(detail, box)
        return _fuse(blobs, _suppress(hog), opt.fuse_iou)

    def _regions(self, blobs: list[np.ndarray], predicted: list[np.ndarray]) -> list[np.ndarray]:
        """Up to ``hog_max_regions`` boxes to check, in turn: the tracks' predictions and new blobs."""
        regions = list(predicted) + [b for b in blobs if all(_box_iou(b, p) < 0.5 for p in predicted)]
        if not regions:
            return []
        count = min(self.options.hog_max_regions, len(regions))
        start = self._rotation % len(regions)
        self._rotation += count
        return [regions[(start + i) % len(regions)] for i in range(count)]

    def _blobs(self, fg: np.ndarray) -> list[np.ndarray]:
        """Boxes of the foreground's person-sized parts, a person's parts grouped into one box."""
        opt = self.options
        n, _, stats, _ = cv2.connectedComponentsWithStats(fg, connectivity=8)
        keep = stats[1:n][stats[1:n, 4] >= _MIN_PART_AREA]
        parts = [(np.array([x, y, x + w, y + h], dtype=float), float(area)) for x, y, w, h, area in keep]
        out = []
        for box, area in _group_parts(parts, opt.group_overlap, opt.group_gap):
            w, h = box[2] - box[0], box[3] - box[1]
            if h >= opt.min_blob_height and area >= opt.min_blob_fill * w * h:
                out.append(box)
        return out

    def _hog_region(self, frame: np.ndarray, box: np.ndarray) -> list[tuple[np.ndarray, float]]:
        """HOG hits in a region around ``box`` (work pixels) of the detail frame, scaled for a person of
        the box's height."""
        to_detail = self.detail_scale / self.scale
        height = (box[3] - box[1]) * to_detail
        if height <= 0:
            return []
        zoom = min(_ROI_MAX_UPSCALE, _ROI_HEADROOM * self.options.hog_person_px / height)
        x0 = box[0] * to_detail - _ROI_SIDE * height
        x1 = box[2] * to_detail + _ROI_SIDE * height
        y0 = box[1] * to_detail - _ROI_VERTICAL * height
        y1 = box[3] * to_detail + _ROI_VERTICAL * height
        h_img, w_img = frame.shape[:2]
        ix0, iy0 = max(0, int(x0)), max(0, int(y0))
        ix1, iy1 = min(w_img, int(np.ceil(x1))), min(h_img, int(np.ceil(y1)))
        if ix1 - ix0 < 4 or iy1 - iy0 < 4:
            return []
        roi = cv2.resize(frame[iy0:iy1, ix0:ix1], None, fx=zoom, fy=zoom, interpolation=cv2.INTER_LINEAR)
        pad_x, pad_y = max(0, _ROI_MIN[0] - roi.shape[1]), max(0, _ROI_MIN[1] - roi.shape[0])
        if pad_x or pad_y:
            roi = cv2.copyMakeBorder(roi, pad_y // 2, pad_y - pad_y // 2, pad_x // 2, pad_x - pad_x // 2,
                                     cv2.BORDER_REPLICATE)
        origin = (ix0 - (pad_x // 2) / zoom, iy0 - (pad_y // 2) / zoom)
        return self._hog_hits(self.hog, roi, zoom, origin)

    def _hog_full(self, frame: np.ndarray) -> list[tuple[np.ndarray, float]]:
        """HOG hits over the whole detail frame reduced to ``hog_full_width`` (people at least the
        window's height there)."""
        zoom = min(1.0, self.options.hog_full_width / frame.shape[1])
        image = cv2.resize(frame, None, fx=zoom, fy=zoom, interpolation=cv2.INTER_AREA) if zoom < 1 else frame
        if image.shape[0] < _HOG_WINDOW[1] or image.shape[1] < _HOG_WINDOW[0]:
            return []
        return self._hog_hits(self._full_hog, image, zoom, (0.0, 0.0))

    def _hog_hits(self, hog: cv2.HOGDescriptor, image: np.ndarray, zoom: float, origin: tuple[float, float]
                  ) -> list[tuple[np.ndarray, float]]:
        opt = self.options
        rects, weights = hog.detectMultiScale(
            image, hitThreshold=opt.hog_threshold, winStride=_HOG_STRIDE, scale=_HOG_SCALE_STEP)
        out = []
        for (x, y, w, h), score in zip(np.reshape(rects, (-1, 4)), np.ravel(weights)):
            cx, cy = x + 0.5 * w, y + 0.5 * h
            hw, hh = 0.5 * w * opt.hog_width_share, 0.5 * h * opt.hog_height_share
            box = np.array([cx - hw, cy - hh, cx + hw, cy + hh]) / zoom
            box += [origin[0], origin[1], origin[0], origin[1]]
            out.append((box * (self.scale / self.detail_scale), float(score)))
        return out


def _group_parts(parts: list[tuple[np.ndarray, float]], overlap: float, gap: float
                 ) -> list[tuple[np.ndarray, float]]:
    """Union of parts (box, area) stacked one above the other: x ranges overlapping by ``overlap`` of the
    narrower and a vertical gap under ``gap`` of the taller (a person split at the belt by clothing
    like the background); returns the groups' boxes and summed areas."""
    groups = [(b.copy(), a) for b, a in parts]
    merged = True
    while merged:
        merged = False
        for i in range(len(groups)):
            for j in range(i + 1, len(groups)):
                a, b = groups[i][0], groups[j][0]
                ox = min(a[2], b[2]) - max(a[0], b[0])
                narrow = min(a[2] - a[0], b[2] - b[0])
                dy = max(a[1], b[1]) - min(a[3], b[3])
                tall = max(a[3] - a[1], b[3] - b[1])
                if ox >= overlap * narrow and dy <= gap * tall:
                    box = np.array([min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3])])
                    groups[i] = (box, groups[i][1] + groups[j][1])
                    del groups[j]
                    merged = True
                    break
            if merged:
                break
    return groups


def _suppress(hits: list[tuple[np.ndarray, float]], iou: float = 0.4) -> list[np.ndarray]:
    """Non-maximum suppression of HOG hits (overlapping regions find the same person twice)."""
    kept: list[np.ndarray] = []
    for box, _ in sorted(hits, key=lambda h: -h[1]):
        if all(_box_iou(box, k) < iou for k in kept):
            kept.append(box)
    return kept


def _fuse(blobs: list[np.ndarray], hog: list[np.ndarray], fuse_iou: float) -> list[Detection]:
    """One detection per person: a blob and a HOG box that overlap are one ("both", the blob's box)."""
    out = []
    used = set()
    for blob in blobs:
        ious = [_box_iou(blob, h) for h in hog]
        best = int(np.argmax(ious)) if ious else -1
        if best >= 0 and ious[best] >= fuse_iou and best not in used:
            used.add(best)
            out.append(Detection(blob, CUE_BOTH, FrameCues.CONFIDENCE[CUE_BOTH]))
        else:
            out.append(Detection(blob, CUE_BLOB, FrameCues.CONFIDENCE[CUE_BLOB]))
    out += [Detection(h, CUE_DETECTOR, FrameCues.CONFIDENCE[CUE_DETECTOR])
            for i, h in enumerate(hog) if i not in used]
    return out
