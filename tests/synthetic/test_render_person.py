"""``render_person``: truth that matches what is drawn, on real CMU motion capture (fixtures)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vid2gait.conventions import JOINT_NAMES, KEYPOINT_NAMES
from vid2gait.errors import FileFormatError
from vid2gait.mocap import MOCAP_POINT_NAMES, load_mocap, read_mocap_points
from vid2gait.mocap._geometry import sagittal_angles
from vid2gait.synthetic import RADII, SEGMENT_NAMES
from vid2gait.synthetic.person import OTHER_PERSON_LABEL, infer_gait, render_person
from vid2gait.synthetic.person._place import GROUND_FRACTION

FIX = Path(__file__).resolve().parents[2] / "fixtures" / "mocap" / "cmu"
WALK = FIX / "subject16" / "16_15.amc"
WALK_BVH = FIX / "subject16" / "16_15.bvh"
RUN = FIX / "subject09" / "09_06.amc"
FAST = {"codec": None, "noise_sigma": 0.0, "with_labels": True}


@pytest.fixture(scope="module")
def walk_left():
    return render_person(WALK, facing="left", n_frames=40, start=10, rng=3, **FAST)


@pytest.fixture(scope="module")
def run_right():
    return render_person(RUN, facing="right", yaw_deg=20.0, rng=4, second_person=WALK, **FAST)


def _label_at(video, t: int, xy: np.ndarray) -> int:
    h, w = video.labels.shape[1:]
    x, y = (int(np.clip(np.floor(v), 0, m - 1)) for v, m in zip(xy, (w, h), strict=True))
    return int(video.labels[t, y, x])


@pytest.mark.parametrize("which", ["walk_left", "run_right"])
def test_keypoints_land_on_the_person(which, request):
    """Every keypoint (hips, knees, ankles, ... far side included) lies on the person in >= 99 % of frames."""
    video = request.getfixturevalue(which)
    for k, name in enumerate(KEYPOINT_NAMES):
        on = [_label_at(video, t, video.keypoints[t, k]) >= 0 for t in range(video.n_frames)]
        assert np.mean(on) >= 0.99, f"{which}: {name} on the person in {np.mean(on):.0%} of frames"


def test_truth_is_the_mocap_angles_of_the_same_frames(walk_left, run_right):
    ref = load_mocap(WALK).select(list(JOINT_NAMES)).values[10:50]
    np.testing.assert_array_equal(walk_left.truth.values, ref)
    np.testing.assert_array_equal(run_right.truth.values, load_mocap(RUN).select(list(JOINT_NAMES)).values)
    assert walk_left.truth.joint_names == JOINT_NAMES and walk_left.truth.start_frame == 10
    assert walk_left.truth.root.shape == (40, 4) and walk_left.facing == "left"


@pytest.mark.parametrize("path", [WALK, WALK_BVH, RUN])
def test_drawn_points_give_the_truth_angles(path):
    """The points that drive the body measure the mocap's angles (within 1.5 deg: resampled points
    against resampled angles)."""
    pts = read_mocap_points(path)
    p = {n: pts.points[:, k] for k, n in enumerate(MOCAP_POINT_NAMES)}
    start = {
        f"{s}_{seg}": p[f"{s}_{j}"]
        for s in ("left", "right")
        for seg, j in (("thigh", "hip"), ("shank", "knee"), ("upperarm", "shoulder"), ("forearm", "elbow"))
    }
    end = {
        f"{s}_{seg}": p[f"{s}_{j}"]
        for s in ("left", "right")
        for seg, j in (("thigh", "knee"), ("shank", "ankle"), ("upperarm", "elbow"), ("forearm", "wrist"))
    }
    measured = sagittal_angles(start, end, neck=p["neck"])
    truth = load_mocap(path).select(list(JOINT_NAMES)).values
    err = np.degrees(np.nanmax(np.abs(measured - truth)))
    assert err < 1.5, f"{path.name}: points and angles disagree by {err:.2f} deg"
    # the body frame: feet on the ground, upright, thigh length 1
    assert abs(np.percentile(np.minimum(p["left_toe"][:, 1], p["right_toe"][:, 1]), 2)) < 0.05
    assert np.all(p["head_top"][:, 1] > 3.0)
    assert abs(np.linalg.norm(p["left_knee"] - p["left_hip"], axis=1).mean() - 1.0) < 0.05


def test_deterministic_by_seed():
    a = render_person(RUN, n_frames=6, size=(160, 120), rng=11, noise_sigma=2.0, codec=None)
    b = render_person(RUN, n_frames=6, size=(160, 120), rng=11, noise_sigma=2.0, codec=None)
    c = render_person(RUN, n_frames=6, size=(160, 120), rng=12, noise_sigma=2.0, codec=None)
    np.testing.assert_array_equal(a.frames, b.frames)
    assert np.abs(a.frames.astype(int) - c.frames.astype(int)).mean() > 5.0  # another person, another scene


@pytest.mark.parametrize("facing", ["left", "right"])
def test_near_side_is_the_facing_side(facing):
    """Facing left the left legs are drawn over the right ones: the near legs show more pixels."""
    video = render_person(WALK, facing=facing, n_frames=30, rng=5, **FAST)
    far = "right" if facing == "left" else "left"
    assert video.truth.meta["near_side"] == facing

    def area(side: str) -> int:
        ids = [SEGMENT_NAMES.index(f"{side}_{s}") for s in ("thigh", "shank", "foot")]
        return int(np.isin(video.labels, ids).sum())

    assert area(facing) > 1.15 * area(far), (area(facing), area(far))


def _width_across(video, t: int, a: np.ndarray, b: np.ndarray, labels: set[int]) -> float:
    """Length (px) of the run of ``labels`` through the midpoint of ``a b``, across the segment."""
    m = 0.5 * (a + b)
    d = (b - a) / np.linalg.norm(b - a)
    n = np.array([-d[1], d[0]])
    step, width = 0.25, 0.0
    for sign in (1.0, -1.0):
        v = 0.0
        while v < 80 and _label_at(video, t, m + sign * v * n) in labels:
            v += step
        width += v
    return width


def test_clothes_are_wider_than_the_limb_capsules():
    """Trouser legs at mid-shank and the upper body at mid-trunk against the stick figure's capsules
    (measured: 1.5x and 1.6x with this seed)."""
    seed = next(
        s
        for s in range(40)
        if not render_person(RUN, n_frames=2, rng=s, codec=None).truth.meta["outfit"]["shorts"]
    )
    video = render_person(WALK, facing="right", n_frames=30, rng=seed, in_place=True, **FAST)
    scale = video.truth.root[0, 3]
    kp = {n: video.keypoints[:, k] for k, n in enumerate(KEYPOINT_NAMES)}
    shank = SEGMENT_NAMES.index("right_shank")
    widths = [_width_across(video, t, kp["right_knee"][t], kp["right_ankle"][t], {shank}) for t in range(30)]
    ratio = np.median(widths) / (2 * RADII["shank"] * scale)
    assert 1.15 < ratio < 2.5, f"trouser leg {ratio:.2f}x the shank capsule"
    # the silhouette across mid-trunk: the shirt and the arms that hang over it
    upper = {SEGMENT_NAMES.index(n) for n in SEGMENT_NAMES if n == "trunk" or "arm" in n}
    widths = [_width_across(video, t, kp["neck"][t], kp["pelvis"][t], upper) for t in range(30)]
    ratio = np.median(widths) / (2 * RADII["trunk"] * scale)
    assert 1.3 < ratio < 2.5, f"upper body {ratio:.2f}x the trunk capsule"


def test_second_person_is_behind_and_labelled(run_right):
    assert (run_right.labels == OTHER_PERSON_LABEL).any()
    assert run_right.truth.meta["second_person"] is True


def test_gait_inferred_from_flight():
    assert infer_gait(read_mocap_points(RUN)) == "run"
    assert infer_gait(read_mocap_points(WALK)) == "walk"


def test_codec_frames_are_the_saved_video(tmp_path):
    from vid2gait.video import read_video

    video = render_person(RUN, n_frames=8, size=(160, 120), rng=1)
    out = video.save(tmp_path / "clip")
    np.testing.assert_array_equal(read_video(out / "video.mp4").frames, video.frames)
    assert (out / "angles.csv").is_file() and (out / "keypoints.json").is_file()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"size": (32, 32)}, "at least 64x48"),
        ({"facing": "up"}, "facing must be one of"),
        ({"yaw_deg": 75.0}, "between -60 and 60"),
        ({"background": "sky"}, "background must be one of"),
        ({"noise_sigma": -1.0}, "noise_sigma must be"),
        ({"codec": "h264x"}, "four-character"),
        ({"gait": "hop"}, "gait must be one of"),
        ({"n_frames": 500}, r"has 36 frames at 30 fps; frames 0 to 500"),
        ({"start": -1}, "start must be"),
    ],
)
def test_options_validated(kwargs, match):
    with pytest.raises(ValueError, match=match):
        render_person(RUN, **kwargs)


def test_bad_motion_files(tmp_path):
    with pytest.raises(FileFormatError, match="expected .bvh or .amc"):
        render_person(tmp_path / "walk.c3d")
    with pytest.raises(FileFormatError, match="does not exist"):
        render_person(tmp_path / "missing.amc")
    with pytest.raises(ValueError, match="asf is for .amc takes"):
        render_person(WALK_BVH, asf=FIX / "subject16" / "16.asf")


def _image_angles(video) -> np.ndarray:
    """The eight flexion angles (degrees) measured in the image from the keypoints, side view."""
    k = {n: video.keypoints[:, i] for i, n in enumerate(KEYPOINT_NAMES)}
    flip = np.array([1.0 if video.facing == "right" else -1.0, -1.0])  # to (forward, up)

    def signed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        a, b = a * flip, b * flip
        return np.degrees(np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.sum(a * b, axis=1)))

    down = k["pelvis"] - k["neck"]
    out = {}
    for s in ("left", "right"):
        thigh, shank = k[f"{s}_knee"] - k[f"{s}_hip"], k[f"{s}_ankle"] - k[f"{s}_knee"]
        upper, fore = k[f"{s}_elbow"] - k[f"{s}_shoulder"], k[f"{s}_wrist"] - k[f"{s}_elbow"]
        out.update(
            {
                f"{s}_hip": signed(down, thigh),
                f"{s}_knee": -signed(thigh, shank),
                f"{s}_shoulder": signed(down, upper),
                f"{s}_elbow": signed(upper, fore),
            }
        )
    return np.column_stack([out[j] for j in JOINT_NAMES])


@pytest.mark.parametrize(("path", "facing", "tol"), [(WALK, "left", 1.0), (RUN, "right", 1.5)])
def test_keypoints_show_the_truth_angles(path, facing, tol):
    """In a side view the projected keypoints draw the truth angles: RMSE per joint (measured 0.1-0.4 deg
    on the walk, 0.2-0.8 on the run: the pelvis turns a little out of the camera's plane)."""
    video = render_person(path, facing=facing, n_frames=30, rng=0, background="plain", codec=None)
    err = _image_angles(video) - np.degrees(video.truth.values)
    rmse = np.sqrt(np.nanmean(err**2, axis=0))
    assert rmse.max() < tol, dict(zip(JOINT_NAMES, np.round(rmse, 2), strict=True))


def test_in_place_keeps_the_pelvis_still_and_across_travels():
    """In place the pelvis stays within a quarter thigh of its mean column; across it travels the take's
    distance (16_15 covers 10.7 thigh lengths in 118 frames: 3.6 over these 40)."""
    still = render_person(WALK, n_frames=40, rng=0, in_place=True, background="plain", codec=None)
    moving = render_person(WALK, n_frames=40, rng=0, background="plain", codec=None)
    for video, lo, hi in ((still, 0.0, 0.25), (moving, 3.0, 4.2)):
        x, scale = video.truth.root[:, 0], video.truth.root[0, 3]
        travel = (x.max() - x.min()) / scale
        assert lo <= travel <= hi, f"pelvis moved {travel:.2f} thigh lengths"


def test_shade_and_shadow_darken_the_scene():
    """Plain grey 150 background: shade takes parts of it down to 45-70 %; the shadow darkens the ground
    below the feet (by up to half in full sun)."""
    from scipy.ndimage import binary_dilation

    opts = {"n_frames": 6, "rng": 2, "background": "plain", "codec": None, "noise_sigma": 0.0}
    flat = render_person(RUN, shade=False, shadow=False, with_labels=True, **opts)
    shaded = render_person(RUN, shade=True, shadow=False, **opts)
    shadowed = render_person(RUN, shade=False, shadow=True, **opts)
    away = ~binary_dilation(flat.labels[0] != -1, iterations=3)  # background, clear of the blurred edge
    away[int(flat.keypoints[0, :, 1].max()) - 5 :] = False  # and above the ground
    assert np.abs(flat.frames[0][away].astype(float) - 150).max() <= 1
    assert shaded.frames[0][away].min() < 0.75 * 150 and shaded.frames[0][away].max() > 0.9 * 150
    ground = np.zeros_like(away)
    ground[int(round(GROUND_FRACTION * flat.frames.shape[1])) :] = True  # below the ground line
    ground &= ~binary_dilation(flat.labels[0] != -1, iterations=3)
    darker = flat.frames[0][ground].astype(float) - shadowed.frames[0][ground].astype(float)
    assert darker.max() > 30 and darker.min() >= -1, (darker.max(), darker.min())
