"""Automatic initialisation of the tracker: find the moving person and fit the skeleton to its silhouette.

Steps (each in a private helper module):

1. a background model, per pixel the mode of 25 frames spread over the clip (robust to a person
   covering a pixel in more than half of them) (:mod:`vid2gait.track.foreground._background`);
2. per-frame foreground masks, ``max_c |frame − background| >`` a noise-adaptive threshold, cleaned by
   morphology; the person is the largest connected component (or the one nearest ``near``), followed
   through the clip by its centroid;
3. facing from the direction of travel (the centroid's motion). A person walking in place leaves the
   trunk and head in the background: they are painted out from the surroundings (plain backgrounds
   only), and the facing is the one whose fitted model (knees bending backward, feet forward) matches
   the silhouette better;
4. a 2-D capsule model of the default skeleton (:mod:`._capsules`) fitted to the silhouette of one early
   frame: scale from the silhouette height, trunk from its principal axis, legs then arms by a grid
   search over pairs of poses maximising IoU, then a least-squares refinement (:mod:`._posefit`);
5. near/far assignment of the legs and arms from occlusion order and shading (:mod:`._sides`); the near
   side is the person's right when facing right (``docs/conventions.md``).

Limits: the model is a side view (yaw 30 deg gives ~0.1 unit median error, ~12 deg RMS; ``track_video``'s
``refine_init`` then recovers the yaw and the pose over many frames, :mod:`._calibrate`); walking in place
works on plain backgrounds only; grey frames are fitted as well as colour ones but left/right is often
mirrored there (the far limbs and the trunk are about as bright); a forced ``frame`` with the legs
crossing fits less well than the default choice.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np

from ...conventions import KEYPOINT_NAMES
from ...errors import InputShapeError, SequenceTooShortError, TrackingError
from ...keypoints import Keypoints
from ..foreground import _background as sil_mod
from . import _capsules as cap
from . import _posefit, _sides
from ._scene import PersonGuide, Scene, holds, scene

__all__ = ["auto_init", "AutoInit", "fit_auto_init", "PersonGuide"]

logger = logging.getLogger(__name__)

_N_CANDIDATES = 10  # early frames considered for the fit


@dataclass(frozen=True)
class AutoInit:
    """Everything :func:`fit_auto_init` found (``auto_init`` returns only :attr:`keypoints`).

    Attributes
    ----------
    keypoints : Keypoints
        The 15 keypoints in input pixels, the facing and the chosen frame.
    angles : dict of str to float
        The fitted model's flexion angles (radians, ``JOINT_NAMES`` keys, ``docs/conventions.md``).
    trunk : float
        Trunk lean from the image vertical, radians, positive toward the facing direction.
    scale : float
        Input pixels per unit length (thigh length).
    iou : float
        Overlap of the fitted model with the silhouette, in [0, 1].
    side_margin : float
        Relative evidence for the left/right assignment (near 0: ambiguous, as with limbs of one shade).
    in_place : bool
        Whether the person was found walking in place.
    """

    keypoints: Keypoints
    angles: dict
    trunk: float
    scale: float
    iou: float
    side_margin: float
    in_place: bool


def auto_init(
    frames: np.ndarray,
    *,
    frame: int | None = None,
    near: tuple[float, float] | None = None,
    rng: int | np.random.Generator | None = None,
) -> Keypoints:
    """Find the walking person in a clip and return the keypoints of a skeleton fitted to it.

    Parameters
    ----------
    frames : ndarray of shape (n_frames, height, width, 3) or (n_frames, height, width)
        The clip, uint8 (BGR or grey; float images in [0, 1] are scaled to 0-255). At least 2 frames;
        the person must move.
    frame : int, optional
        The frame to fit. By default the clearest silhouette among the first 10 frames (legs far apart,
        one component of the usual size, clear of the border).
    near : (x, y), optional
        With several people, pick the one nearest this pixel (default: the largest moving one).
    rng : int or numpy.random.Generator, optional
        Accepted for API uniformity; the method is deterministic and draws no random numbers.

    Returns
    -------
    Keypoints
        The 15 points of ``KEYPOINT_NAMES`` in input pixels (hidden far-side joints where the fitted model
        puts them), ``facing`` and ``frame``.

    Raises
    ------
    InputShapeError
        If ``frames`` is not a stack of grey or colour images, or ``frame`` / ``near`` are out of range.
    SequenceTooShortError
        If the clip has fewer than 2 frames.
    TrackingError
        If no moving person is found.

    Notes
    -----
    The model is a side view: the person should walk roughly parallel to the image plane. Where near and
    far limbs have the same shade and texture, left and right cannot be told apart from one frame; the
    assignment then follows arm-leg counter-swing and may be mirrored (see :class:`AutoInit`).
    """
    return fit_auto_init(frames, frame=frame, near=near, rng=rng).keypoints


def _validate(frames: np.ndarray, frame: int | None, near: tuple[float, float] | None) -> np.ndarray:
    from ...video import Frames

    arr = frames if isinstance(frames, Frames) else np.asarray(frames)  # (streamed: read as needed)
    if arr.ndim not in (3, 4) or (arr.ndim == 4 and arr.shape[-1] not in (1, 3, 4)):
        raise InputShapeError(
            f"frames must have shape (n_frames, height, width[, 3]); got {arr.shape}"
        )
    if arr.shape[0] < 2:
        raise SequenceTooShortError(
            f"automatic initialisation needs a clip of at least 2 frames to find the moving person; "
            f"got {arr.shape[0]}"
        )
    if arr.ndim == 4 and arr.shape[-1] == 4:
        arr = arr[..., :3]
    if arr.dtype.kind not in "uif":
        raise TypeError(f"frames must be uint8 (or numeric) images; got dtype {arr.dtype}")
    if arr.dtype.kind == "f" and np.nanmax(arr) <= 1.0:
        arr = arr * 255.0  # images in [0, 1]
    if frame is not None and not 0 <= frame < arr.shape[0]:
        raise InputShapeError(f"frame must be in [0, {arr.shape[0]}); got {frame}")
    if near is not None:
        h, w = arr.shape[1:3]
        if len(near) != 2 or not (0 <= near[0] < w and 0 <= near[1] < h):
            raise InputShapeError(f"near must be an (x, y) pixel inside the {w}x{h} frame; got {near}")
    return arr


def fit_auto_init(
    frames: np.ndarray,
    *,
    frame: int | None = None,
    near: tuple[float, float] | None = None,
    guide: PersonGuide | None = None,
    rng: int | np.random.Generator | None = None,
) -> AutoInit:
    """:func:`auto_init` with the fitted model's angles, scale and diagnostics (see :class:`AutoInit`);
    ``guide``: the person to initialise on (:class:`PersonGuide`)."""
    arr = _validate(frames, frame, near)
    try:  # small matrices: BLAS threads only contend (threadpoolctl comes with scikit-learn)
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover
        return _fit(arr, frame, near, guide)
    with threadpool_limits(limits=1, user_api="blas"):
        return _fit(arr, frame, near, guide)


def _fit(arr: np.ndarray, frame: int | None, near: tuple[float, float] | None,
         guide: PersonGuide | None = None) -> AutoInit:
    n, h, w = arr.shape[:3]
    sc = scene(arr, near, guide)
    if frame is not None:
        candidates = [frame]
    elif guide is not None and guide.candidates:
        candidates = [int(c) for c in guide.candidates if 0 <= c < n] or [0]
    else:
        candidates = list(range(min(n, _N_CANDIDATES)))
    best = _best_candidate(sc, candidates, guide)
    if best is None:
        raise TrackingError(
            f"no person found in the {n}-frame {w}x{h} clip at frame(s) {candidates[0]}..{candidates[-1]}: "
            "the moving region seen elsewhere is absent there; pass another frame")
    _, f_idx, img, blob = best
    facing, in_place, factor = sc.facing, sc.in_place, sc.factor
    p = _posefit.fit_silhouette(blob.mask, facing, image=img)
    if in_place:
        # No travel to tell the facing: the knees bend backward and the feet point forward, so the model
        # facing the wrong way fits the silhouette worse.
        q = _posefit.fit_silhouette(blob.mask, -facing, image=img)
        if _iou(*cap.segments(q, -facing), blob.mask) > _iou(*cap.segments(p, facing), blob.mask):
            p, facing = q, -facing
    sides = _sides.assign(p, facing, img, blob.mask)
    kp = _keypoints(p, facing, sides, factor)
    ends, radii = cap.segments(p, facing)
    iou = _iou(ends, radii, blob.mask)
    logger.info("auto-init: frame %d, facing %+d, scale %.1f px, IoU %.3f, side margin %.3f",
                f_idx, facing, np.exp(p[3]) * factor, iou, sides.leg_margin)
    return AutoInit(
        keypoints=Keypoints(points=kp, frame=f_idx, facing="right" if facing > 0 else "left"),
        angles=_angles(p, facing, sides),
        trunk=float(p[2]),
        scale=float(np.exp(p[3]) * factor),
        iou=iou,
        side_margin=sides.leg_margin,
        in_place=in_place,
    )


def _best_candidate(sc: Scene, candidates: list[int], guide: PersonGuide | None):
    """(clarity, frame, working image, blob) of the candidate frame whose silhouette suits the fit best
    (:func:`_clarity`), the person's blob in each (nearest the guide's box where there is one)."""
    cand_work, _ = sil_mod.working_frames(sc.arr, np.array(candidates))
    if sc.noisy:
        cand_work = sil_mod.denoise(cand_work)
    ref = np.median([b.area for _, b in sc.track])
    previous = sc.track[0][1]
    best = None
    for f_idx, img in zip(candidates, cand_work):
        mask = sil_mod.clean(sil_mod.difference(img, sc.bg) > sc.thr_map)
        if sc.noisy:  # the denoising blur widened the silhouette by about a pixel
            mask = cv2.erode(mask.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
        found = sil_mod.blobs(mask, min_area=sc.min_area)
        target = guide.centre(f_idx, sc.factor) if guide is not None else None
        blob = sil_mod.pick(found, near=target, previous=None if target is not None else previous)
        if blob is None or (guide is not None and not holds(blob, target)):
            continue
        score = _clarity(blob, ref, sc.bg.shape[:2])
        if best is None or score > best[0]:
            best = (score, f_idx, img, blob)
    return best


def _clarity(blob: sil_mod.Blob, ref_area: float, shape: tuple[int, int]) -> float:
    """How suitable a silhouette is for the fit: of the usual size, clear of the border, legs apart."""
    h, w = shape
    x0, y0, x1, y1 = blob.bbox
    if x0 <= 1 or y0 <= 1 or x1 >= w - 1 or y1 >= h - 1:
        return -1.0 + blob.area / (ref_area + 1.0) * 1e-3
    size = 1.0 - min(1.0, abs(blob.area - ref_area) / max(ref_area, 1.0))
    ys, xs = np.nonzero(blob.mask)
    low = xs[ys >= y1 - 0.3 * (y1 - y0)]
    spread = np.ptp(low) / max(y1 - y0, 1) if low.size else 0.0
    return float(size + spread)


def _iou(ends: np.ndarray, radii: np.ndarray, sil: np.ndarray) -> float:
    ys, xs = np.nonzero(sil)
    m = 5 + int(radii.max())
    x0, y0 = max(0, xs.min() - m), max(0, ys.min() - m)
    x1, y1 = min(sil.shape[1], xs.max() + m), min(sil.shape[0], ys.max() + m)
    yy, xx = np.mgrid[y0:y1, x0:x1]
    model = cap.covered(ends, radii, np.stack([xx.ravel(), yy.ravel()], 1).astype(float))
    s = sil[y0:y1, x0:x1].ravel()
    return float((model & s).sum() / max((model | s).sum(), 1))


def _near_far(sides: _sides.Sides) -> dict[str, str]:
    other = {"a": "b", "b": "a"}
    return {"leg_near": sides.leg_near, "leg_far": other[sides.leg_near],
            "arm_near": sides.arm_near, "arm_far": other[sides.arm_near]}


def _keypoints(p: np.ndarray, facing: int, sides: _sides.Sides, factor: float) -> np.ndarray:
    """The 15 keypoints in input pixels; the near side is the right when facing right."""
    j = cap.image_joints(p, facing)
    nf = _near_far(sides)
    near_side, far_side = ("right", "left") if facing > 0 else ("left", "right")
    pts = {"head": j["head"], "neck": j["neck"], "pelvis": j["pelvis"]}
    for side, which in ((near_side, "near"), (far_side, "far")):
        leg, arm = nf[f"leg_{which}"], nf[f"arm_{which}"]
        pts[f"{side}_shoulder"] = j["neck"]
        pts[f"{side}_elbow"] = j[f"elbow_{arm}"]
        pts[f"{side}_wrist"] = j[f"wrist_{arm}"]
        pts[f"{side}_hip"] = j["pelvis"]
        pts[f"{side}_knee"] = j[f"knee_{leg}"]
        pts[f"{side}_ankle"] = j[f"ankle_{leg}"]
    work = np.array([pts[k] for k in KEYPOINT_NAMES])
    return (work + 0.5) * factor - 0.5


def _angles(p: np.ndarray, facing: int, sides: _sides.Sides) -> dict[str, float]:
    """The fitted flexion angles by anatomical side (radians)."""
    nf = _near_far(sides)
    legs = {"a": cap.LEG_A, "b": cap.LEG_B}
    arms = {"a": cap.ARM_A, "b": cap.ARM_B}
    near_side, far_side = ("right", "left") if facing > 0 else ("left", "right")
    out: dict[str, float] = {}
    for side, which in ((near_side, "near"), (far_side, "far")):
        (ih, ik), (is_, ie) = legs[nf[f"leg_{which}"]], arms[nf[f"arm_{which}"]]
        out |= {f"{side}_hip": float(p[ih]), f"{side}_knee": float(p[ik]),
                f"{side}_shoulder": float(p[is_]), f"{side}_elbow": float(p[ie])}
    return out
