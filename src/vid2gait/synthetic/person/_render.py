"""`render_person`: real motion capture as a clothed person on a photograph, with ground truth.

A random outfit (loose shirt, sleeves and trouser legs that lag and wrinkle, shoes, skin, short or long
hair) is drawn near side over far side (facing left, the left side is near), over a scikit-image
photograph and ground, under a static sun-and-shade field, with a shadow on the ground, an optional
second person, lens blur, sensor noise and a lossy codec.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ...conventions import FACINGS, JOINT_NAMES, KEYPOINT_NAMES
from ...mocap import MOCAP_POINT_NAMES, MocapPoints, load_mocap, read_asf_amc, read_mocap_points
from ...series import AngleSeries
from .._render import StickVideo
from ._body import ClothedBody
from ._compose import Lighting, compose_frames
from ._outfit import Outfit, random_outfit
from ._place import Placement, place_person, remove_travel
from ._scene import BACKGROUNDS, SHADOW_SHEAR, SHADOW_SQUASH, light_field, make_scene

__all__ = ["PersonVideo", "render_person", "infer_gait", "GAITS", "OTHER_PERSON_LABEL"]

logger = logging.getLogger(__name__)

GAITS: tuple[str, ...] = ("walk", "run")
#: Label of the second person's pixels in ``PersonVideo.labels`` (the main person's are segment indices).
OTHER_PERSON_LABEL = -2
#: Sensor noise by default, grey levels (a consumer camera in daylight).
DEFAULT_NOISE_SIGMA = 2.0
#: Lens blur of every frame, pixels (a sharp lens is still not a pixel-perfect render).
OPTICS_BLUR_SIGMA = 0.5
#: The second person stands farther away: this share of the main person's scale, feet this share of
#: the height higher in the frame.
SECOND_SCALE, SECOND_RISE = 0.8, 0.05
#: A frame is in flight when both feet are this high above the ground (thigh lengths); a take with
#: flight in more than ``RUN_FLIGHT_SHARE`` of its frames is a run.
FLIGHT_HEIGHT, RUN_FLIGHT_SHARE = 0.1, 0.03
#: Shadow blur, thigh lengths (a soft penumbra from the sun's width and the ground's roughness).
SHADOW_BLUR = 0.06

_KP_INDEX = [MOCAP_POINT_NAMES.index(n) for n in KEYPOINT_NAMES]


@dataclass(frozen=True, eq=False)
class PersonVideo(StickVideo):
    """Rendered frames of a clothed person and their ground truth (fields as :class:`StickVideo`).

    ``labels`` (with ``render_person(..., with_labels=True)``) holds the main person's visible segment
    per pixel (index into :data:`~vid2gait.synthetic.SEGMENT_NAMES`), :data:`OTHER_PERSON_LABEL` for
    the second person, -1 for the background. ``encoded`` is the mp4 file the frames were decoded from
    (None without a codec); :meth:`save` writes it unchanged, so ``video.mp4`` is exactly ``frames``.
    """

    encoded: bytes | None = None

    def save(self, out_dir: str | os.PathLike[str], *, frame_folder: bool = False) -> Path:
        """Write what :meth:`StickVideo.save` writes, and ``keypoints_frames.json`` (every frame).

        ``keypoints_frames.json`` is a list of keypoints records (``keypoints.json``'s format), one
        per frame. Every file is written atomically.
        """
        out = Path(out_dir)
        if self.encoded is None or frame_folder:
            super().save(out, frame_folder=frame_folder)
        else:
            out.mkdir(parents=True, exist_ok=True)
            _write_atomic(out / "video.mp4", self.encoded)
            self.truth.to_csv(out / "angles.csv")
            self.keypoints_at(0).to_json(out / "keypoints.json")
        records = [json.loads(self.keypoints_at(t).to_json()) for t in range(self.n_frames)]
        _write_atomic(out / "keypoints_frames.json", json.dumps(records).encode())
        logger.info("wrote %d frames and truth to '%s'", self.n_frames, out)
        return out


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.part")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _check(size, facing, yaw_deg, background, noise_sigma, codec, gait, n_frames, start):
    try:
        w, h = (int(v) for v in size)
    except (TypeError, ValueError):
        raise ValueError(f"size must be (width, height) integers; got {size!r}") from None
    if w < 64 or h < 48 or tuple(size) != (w, h):
        raise ValueError(f"size must be (width, height) integers of at least 64x48 pixels; got {size!r}")
    if facing not in FACINGS:
        raise ValueError(f"facing must be one of {FACINGS}; got {facing!r}")
    if not (math.isfinite(yaw_deg) and abs(yaw_deg) < 60):
        raise ValueError(
            f"yaw_deg must lie strictly between -60 and 60 degrees (a side view); got {yaw_deg!r}"
        )
    if background not in BACKGROUNDS:
        raise ValueError(f"background must be one of {BACKGROUNDS}; got {background!r}")
    if not (math.isfinite(noise_sigma) and noise_sigma >= 0):
        raise ValueError(f"noise_sigma must be a finite number >= 0; got {noise_sigma!r}")
    if codec is not None and (not isinstance(codec, str) or len(codec) != 4):
        raise ValueError(f"codec must be a four-character code such as 'mp4v', or None; got {codec!r}")
    if gait is not None and gait not in GAITS:
        raise ValueError(f"gait must be one of {GAITS} or None; got {gait!r}")
    if n_frames is not None and (int(n_frames) != n_frames or n_frames < 2):
        raise ValueError(f"n_frames must be an integer >= 2 or None; got {n_frames!r}")
    if int(start) != start or start < 0:
        raise ValueError(f"start must be an integer >= 0; got {start!r}")
    return w, h


def _take(
    path: str | os.PathLike[str],
    fps: float,
    start: int,
    n_frames: int | None,
    asf: str | os.PathLike[str] | None = None,
) -> tuple[MocapPoints, AngleSeries]:
    """Frames ``start`` to ``start + n_frames`` of a take at ``fps``: its 3-D points and eight angles."""
    if asf is not None and Path(path).suffix.lower() != ".amc":
        raise ValueError(f"asf is for .amc takes; '{path}' has suffix {Path(path).suffix!r}")
    points = read_mocap_points(path, fps=fps, asf=asf)
    if asf is not None:
        angles = read_asf_amc(asf, path, fps=fps).select(list(JOINT_NAMES))
    else:
        angles = load_mocap(path, fps=fps).select(list(JOINT_NAMES))
    if angles.n_frames != points.n_frames:  # both come from the same frames; a mismatch is a bug
        raise RuntimeError(
            f"mocap '{path}': {angles.n_frames} angle frames but {points.n_frames} point frames"
        )
    stop = points.n_frames if n_frames is None else start + int(n_frames)
    if stop > points.n_frames or stop - start < 2:
        raise ValueError(
            f"mocap '{path}' has {points.n_frames} frames at {fps:g} fps; frames {start} to {stop} were "
            f"asked for; ask for fewer frames or a later start"
        )
    cropped = dataclasses.replace(points, points=points.points[start:stop])
    return cropped, angles.crop(start, stop)


def _second_body(
    motion, main: Placement, size: tuple[int, int], fps: float, yaw_deg: float, rng: np.random.Generator
) -> ClothedBody:
    """Another person farther away (smaller, feet higher in the frame) walking the other way."""
    points = read_mocap_points(motion, fps=fps).points
    placement = place_person(
        points,
        size=size,
        facing="left" if main.facing == "right" else "right",
        yaw_deg=-yaw_deg,
        max_scale=SECOND_SCALE * main.scale,
        ground_y=main.ground_y - SECOND_RISE * size[1],
    )
    return ClothedBody(placement, random_outfit(rng), fps=fps, rng=rng, single_label=OTHER_PERSON_LABEL)


def _lighting(
    rng: np.random.Generator, size: tuple[int, int], main: Placement, *, shade: bool, shadow: bool
) -> Lighting:
    """Sun and shade (or flat light) and the shadows' direction, drawn for one clip."""
    w, h = size
    n = main.px.shape[0]
    if shade:
        field, sun, gains = light_field(rng, size, n, main.scale)
    else:
        field, sun, gains = np.ones((h, w), np.float32), np.ones((h, w), np.float32), np.ones(n, np.float32)
    return Lighting(
        field=field,
        sun=sun,
        gains=gains,
        shadow=shadow,
        shear=float(rng.uniform(-SHADOW_SHEAR, SHADOW_SHEAR)),
        squash=float(rng.uniform(*SHADOW_SQUASH)),
        blur_px=SHADOW_BLUR * main.scale,
    )


def infer_gait(points: MocapPoints) -> str:
    """``'run'`` when both feet leave the ground in more than ``RUN_FLIGHT_SHARE`` of the frames."""
    feet = [points.point(f"{s}_{p}")[:, 1] for s in ("left", "right") for p in ("ankle", "toe")]
    left, right = np.minimum(feet[0], feet[1]), np.minimum(feet[2], feet[3])
    flight = (np.minimum(left, right) > FLIGHT_HEIGHT).mean()
    return "run" if flight > RUN_FLIGHT_SHARE else "walk"


def _codec_round_trip(frames: np.ndarray, fps: float, codec: str) -> tuple[np.ndarray, bytes]:
    from ...video import VideoWriter, read_video

    with tempfile.TemporaryDirectory(prefix="vid2gait-person-") as tmp:
        path = Path(tmp) / "video.mp4"
        with VideoWriter(path, fps, (frames.shape[2], frames.shape[1]), fourcc=codec) as writer:
            for f in frames:
                writer.write(f)
        decoded = read_video(path).frames
        data = path.read_bytes()
    if decoded.shape != frames.shape:
        raise RuntimeError(f"codec {codec!r} gave back {decoded.shape[0]} frames of {frames.shape[0]}")
    return decoded, data


def _cast(
    motion, main: Placement, size: tuple[int, int], *, second_person, long_hair, fps: float, yaw_deg: float,
    rngs: tuple[np.random.Generator, np.random.Generator, np.random.Generator],
) -> tuple[list[tuple[ClothedBody, int]], Outfit]:
    """The clothed people to draw (the second one first, farther away) and the main person's outfit.

    ``rngs`` are the outfit's, the cloth's and the second person's generators.
    """
    outfit_rng, cloth_rng, other_rng = rngs
    outfit = random_outfit(outfit_rng)
    if long_hair is not None:
        outfit = dataclasses.replace(outfit, long_hair=bool(long_hair))
    people = [(ClothedBody(main, outfit, fps=fps, rng=cloth_rng), 0)]
    if second_person is not False:
        other = motion if second_person is True else second_person
        people.insert(0, (_second_body(other, main, size, fps, yaw_deg, other_rng), 0))
    return people, outfit


def _stage(
    rng: np.random.Generator, background: str, size: tuple[int, int], main: Placement, *, shade: bool,
    shadow: bool,
) -> tuple[Any, Lighting]:
    """The static scene behind the people and its lighting (both drawn from ``rng``, in that order)."""
    scene = make_scene(rng, background, size, main.ground_y, main.scale)
    return scene, _lighting(rng, size, main, shade=shade, shadow=shadow)


def _film(
    scene, people, lighting: Lighting, *, noise_sigma: float, rng: np.random.Generator, with_labels: bool,
    codec: str | None, fps: float,
) -> tuple[np.ndarray, np.ndarray | None, bytes | None]:
    """The frames (through ``codec`` when given), the labels, and the encoded file (None without codec)."""
    frames, labels = compose_frames(scene, people, lighting, blur_sigma=OPTICS_BLUR_SIGMA,
                                    noise_sigma=noise_sigma, rng=rng, with_labels=with_labels)
    encoded = None
    if codec is not None:
        frames, encoded = _codec_round_trip(frames, fps, codec)
    return frames, labels, encoded


def _truth(
    angles: AngleSeries, main: Placement, outfit: Outfit, options: dict[str, Any], *, fps: float, facing: str,
    start: int,
) -> AngleSeries:
    """The take's angles with the main person's root pose, and the options and outfit in ``meta``."""
    meta = {**options, "near_side": main.near_side(), "outfit": {
        "long_sleeves": outfit.long_sleeves, "shorts": outfit.shorts, "long_hair": outfit.long_hair}}
    return AngleSeries(
        values=angles.values,
        fps=fps,
        joint_names=JOINT_NAMES,
        root=main.root,
        facing=facing,
        start_frame=start,
        meta=meta,
    )


def render_person(
    motion: str | os.PathLike[str], *, asf: str | os.PathLike[str] | None = None,
    size: tuple[int, int] = (320, 240), facing: str = "right", yaw_deg: float = 0.0, in_place: bool = False,
    n_frames: int | None = None, start: int = 0, fps: float = 30.0, gait: str | None = None,
    second_person: bool | str | os.PathLike[str] = False, background: str = "photo", shade: bool = True,
    shadow: bool = True, noise_sigma: float = DEFAULT_NOISE_SIGMA, codec: str | None = "mp4v",
    long_hair: bool | None = None, rng: int | np.random.Generator | None = None, with_labels: bool = False,
) -> PersonVideo:
    """Render a mocap take as a clothed person walking across a photograph, like footage, with truth.

    The take's 3-D points (:func:`~vid2gait.mocap.read_mocap_points`) drive a clothed body (see the module
    docstring) under a scaled orthographic camera, with the take's root travel (scaled to fit) or on the spot.

    Parameters
    ----------
    motion : path-like
        A ``.bvh`` or ``.amc`` take.
    asf : path-like, optional
        The skeleton of an ``.amc`` take (default: found beside it, as :func:`~vid2gait.mocap.load_mocap`).
    size : (width, height), default (320, 240)
    facing : {'right', 'left'}
        Walking direction in the image.
    yaw_deg : float, default 0
        Oblique view, positive turning the front toward the camera; in (-60, 60).
    in_place : bool, default False
        Remove the travel (a treadmill).
    n_frames, start : int, optional
        Frames to render (default: the rest of the take) from frame ``start`` of the take (default 0, at fps).
    fps : float, default 30
        The take is resampled to this rate.
    gait : {'walk', 'run'}, optional
        Recorded in ``truth.meta``; default: inferred from flight phases.
    second_person : bool or path-like, default False
        Add a second person farther away walking the other way: True for the same take, or another.
    background : {'photo', 'plain'}
    shade, shadow : bool, default True
        Sun and shade over the scene; the people's shadows on the ground.
    noise_sigma : float, default 2
        Gaussian sensor noise, grey levels.
    codec : str or None, default 'mp4v'
        Encode and decode through this OpenCV fourcc (``frames`` are what ``video.mp4`` decodes to), or not.
    long_hair : bool, optional
        Force long or short hair (default: drawn at random).
    rng : int, Generator or None
        Seed of everything random (outfit, cloth, scene, noise).
    with_labels : bool, default False
        Also return the visible segment per pixel (``PersonVideo.labels``).

    Returns
    -------
    PersonVideo
        ``truth`` holds the take's eight sagittal angles (:func:`~vid2gait.mocap.load_mocap`, the same
        frames), the root pose and facing; ``keypoints`` the projected joints of every frame.

    Raises
    ------
    FileFormatError
        A missing or malformed take.
    ValueError
        An option out of range, or more frames than the take has.
    """
    w, h = _check(size, facing, float(yaw_deg), background, float(noise_sigma), codec, gait, n_frames, start)
    points, angles = _take(motion, fps, int(start), n_frames, asf)
    body_pts = remove_travel(points.points, fps) if in_place else points.points
    outfit_rng, cloth_rng, scene_rng, noise_rng, other_rng = np.random.default_rng(rng).spawn(5)
    main_pl = place_person(body_pts, size=(w, h), facing=facing, yaw_deg=float(yaw_deg))
    people, outfit = _cast(motion, main_pl, (w, h), second_person=second_person, long_hair=long_hair, fps=fps,
                           yaw_deg=float(yaw_deg), rngs=(outfit_rng, cloth_rng, other_rng))
    scene, lighting = _stage(scene_rng, background, (w, h), main_pl, shade=bool(shade), shadow=bool(shadow))
    frames, labels, encoded = _film(scene, people, lighting, noise_sigma=float(noise_sigma), rng=noise_rng,
                                    with_labels=with_labels, codec=codec, fps=fps)
    options = {"gait": gait or infer_gait(points), "motion": str(motion), "size": [w, h],
               "yaw_deg": float(yaw_deg), "in_place": bool(in_place), "background": background,
               "shade": bool(shade), "shadow": bool(shadow), "noise_sigma": float(noise_sigma),
               "codec": codec, "second_person": second_person is not False}
    truth = _truth(angles, main_pl, outfit, options, fps=fps, facing=facing, start=int(start))
    return PersonVideo(frames=frames, truth=truth, keypoints=main_pl.px[:, _KP_INDEX].copy(), labels=labels,
                       encoded=encoded)
