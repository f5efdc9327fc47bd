"""Malformed mocap files raise FileFormatError naming the file, what was expected and what was found."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vid2gait.errors import FileFormatError
from vid2gait.mocap import load_mocap, read_asf_amc, read_bvh

FIX = Path(__file__).resolve().parents[2] / "fixtures" / "mocap" / "cmu" / "subject16"
BVH = (FIX / "16_15.bvh").read_text()
ASF = (FIX / "16.asf").read_text()
AMC = (FIX / "16_15.amc").read_text()


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _motion_lines(text: str) -> tuple[str, list[str]]:
    head, _, motion = text.partition("MOTION\n")
    return head + "MOTION\n", motion.splitlines()


def test_missing_files(tmp_path):
    with pytest.raises(FileFormatError, match=r"BVH file '.*nope\.bvh' does not exist"):
        read_bvh(tmp_path / "nope.bvh")
    with pytest.raises(FileFormatError, match=r"ASF file '.*nope\.asf' does not exist"):
        read_asf_amc(tmp_path / "nope.asf", FIX / "16_15.amc")
    with pytest.raises(FileFormatError, match=r"AMC file '.*nope\.amc' does not exist"):
        read_asf_amc(FIX / "16.asf", tmp_path / "nope.amc")
    with pytest.raises(FileFormatError, match=r"AMC file '.*nope\.amc' does not exist"):
        load_mocap(tmp_path / "nope.amc")


def test_truncated_bvh_fewer_frames_than_declared(tmp_path):
    head, lines = _motion_lines(BVH)
    p = _write(tmp_path, "cut.bvh", head + "\n".join(lines[:302]) + "\n")  # 2 header lines + 300 frames
    with pytest.raises(
        FileFormatError,
        match=r"'.*cut\.bvh' is truncated: it declares 471 frames of 90 channels \(42390 values\) "
        r"but holds 300 frame lines with 27000 values",
    ):
        read_bvh(p)


def test_truncated_bvh_fewer_values_in_the_last_frame(tmp_path):
    head, lines = _motion_lines(BVH)
    lines[-1] = " ".join(lines[-1].split()[:50])
    p = _write(tmp_path, "short.bvh", head + "\n".join(lines) + "\n")
    with pytest.raises(
        FileFormatError, match=r"truncated: .*\(42390 values\) but holds 471 frame lines with 42350"
    ):
        read_bvh(p)


def test_bvh_non_numeric_value(tmp_path):
    head, lines = _motion_lines(BVH)
    vals = lines[12].split()
    vals[7] = "1.2.3"
    lines[12] = " ".join(vals)
    p = _write(tmp_path, "bad.bvh", head + "\n".join(lines) + "\n")
    with pytest.raises(FileFormatError, match=r"'.*bad\.bvh' motion frame 10: '1\.2\.3' is not a number"):
        read_bvh(p)


def test_bvh_without_motion_or_with_broken_hierarchy(tmp_path):
    p = _write(tmp_path, "nomotion.bvh", BVH.partition("MOTION")[0])
    with pytest.raises(FileFormatError, match=r"'.*nomotion\.bvh' has no MOTION section"):
        read_bvh(p)
    p = _write(tmp_path, "offset.bvh", BVH.replace("OFFSET 0 -29.0864 0", "OFFSET 0 -2x9.0864 0", 1))
    with pytest.raises(FileFormatError, match=r"'.*offset\.bvh': OFFSET value '-2x9\.0864' is not a number"):
        read_bvh(p)
    p = _write(tmp_path, "chan.bvh", BVH.replace("Zrotation", "Wrotation", 1))
    with pytest.raises(FileFormatError, match=r"joint 'root' has unknown channels \['wrotation'\]"):
        read_bvh(p)


def test_bvh_lacking_a_needed_joint_names_it(tmp_path):
    p = _write(tmp_path, "noknee.bvh", BVH.replace("JOINT rtibia", "JOINT rshinbone"))
    with pytest.raises(FileFormatError, match=r"'.*noknee\.bvh' lacks a needed joint: right_shank \(tibia/"):
        read_bvh(p)


def test_asf_lacking_a_needed_joint_names_it(tmp_path):
    asf = _write(tmp_path, "16.asf", ASF.replace("rtibia", "rshinbone"))
    amc = _write(tmp_path, "16_15.amc", AMC.replace("rtibia", "rshinbone"))
    with pytest.raises(FileFormatError, match=r"ASF file '.*16\.asf' lacks a needed joint: right_shank"):
        read_asf_amc(asf, amc)


def test_amc_referencing_a_bone_not_in_the_asf(tmp_path):
    amc = _write(tmp_path, "x.amc", AMC.replace("rtibia 18.8225", "rtail 18.8225", 1))
    with pytest.raises(
        FileFormatError,
        match=r"AMC file '.*x\.amc' line 27: bone 'rtail' is not in the ASF skeleton '.*16\.asf'",
    ):
        read_asf_amc(FIX / "16.asf", amc)


def test_amc_non_numeric_and_wrong_count(tmp_path):
    amc = _write(tmp_path, "nan.amc", AMC.replace("rtibia 18.8225", "rtibia 18.8x25", 1))
    with pytest.raises(
        FileFormatError, match=r"'.*nan\.amc' line 27: value of 'rtibia' '18\.8x25' is not a number"
    ):
        read_asf_amc(FIX / "16.asf", amc)
    amc = _write(tmp_path, "n.amc", AMC.replace("rtibia 18.8225", "rtibia 18.8225 3.0", 1))
    with pytest.raises(
        FileFormatError, match=r"bone 'rtibia' has 2 values; the ASF gives it 1 degrees of freedom"
    ):
        read_asf_amc(FIX / "16.asf", amc)


def test_amc_frame_lacking_a_needed_bone(tmp_path):
    amc = _write(tmp_path, "gap.amc", AMC.replace("rtibia 18.8225\n", "", 1))
    with pytest.raises(
        FileFormatError, match=r"lacks needed bone 'rtibia' in 1 of 471 frames \(first: frame index 0\)"
    ):
        read_asf_amc(FIX / "16.asf", amc)


def test_amc_values_before_a_frame_number_and_empty(tmp_path):
    amc = _write(tmp_path, "nofr.amc", ":FULLY-SPECIFIED\nroot 0 0 0 0 0 0\n")
    with pytest.raises(
        FileFormatError, match=r"line 2: expected a frame number before bone values; found 'root'"
    ):
        read_asf_amc(FIX / "16.asf", amc)
    amc = _write(tmp_path, "empty.amc", ":FULLY-SPECIFIED\n:DEGREES\n")
    with pytest.raises(FileFormatError, match=r"'.*empty\.amc' holds no frames"):
        read_asf_amc(FIX / "16.asf", amc)


def test_asf_that_is_not_an_asf(tmp_path):
    asf = _write(tmp_path, "fake.asf", "hello\n")
    with pytest.raises(FileFormatError, match=r"'.*fake\.asf' has no ':bonedata' section"):
        read_asf_amc(asf, FIX / "16_15.amc")


def test_load_mocap_unknown_suffix_and_missing_skeleton(tmp_path):
    p = _write(tmp_path, "walk.c3d", "x")
    with pytest.raises(FileFormatError, match=r"'.*walk\.c3d' has suffix '\.c3d'; expected \.bvh or \.amc"):
        load_mocap(p)
    amc = _write(tmp_path, "16_15.amc", AMC)
    with pytest.raises(
        FileFormatError, match=r"no ASF skeleton found for AMC file '.*16_15\.amc'.*found none"
    ):
        load_mocap(amc)


def test_source_fps_must_be_positive():
    with pytest.raises(ValueError, match=r"source_fps > 0; got 0"):
        read_asf_amc(FIX / "16.asf", FIX / "16_15.amc", source_fps=0)


def test_bvh_frame_line_with_wrong_count_but_right_total(tmp_path):
    head, lines = _motion_lines(BVH)
    a, b = lines[5].split(), lines[6].split()
    lines[5], lines[6] = " ".join(a + b[:1]), " ".join(b[1:])  # one value moved to the previous line
    p = _write(tmp_path, "shift.bvh", head + "\n".join(lines) + "\n")
    with pytest.raises(FileFormatError, match=r"'.*shift\.bvh' motion frame 3 has 91 values; expected 90"):
        read_bvh(p)


def test_bvh_frames_wrapped_over_lines_are_read(tmp_path):
    head, lines = _motion_lines(BVH)
    wrapped = []
    for ln in lines[2:]:
        v = ln.split()
        wrapped += [" ".join(v[:45]), " ".join(v[45:])]
    p = _write(tmp_path, "wrap.bvh", head + "\n".join(lines[:2] + wrapped) + "\n")
    np.testing.assert_array_equal(read_bvh(p).values, read_bvh(FIX / "16_15.bvh").values)


def test_amc_frame_numbers_must_be_consecutive(tmp_path):
    amc = _write(tmp_path, "skip.amc", AMC.replace("\n3\n", "\n4\n", 1))
    with pytest.raises(FileFormatError, match=r"'.*skip\.amc' line \d+: frame number 4 follows 2; expected"):
        read_asf_amc(FIX / "16.asf", amc)


def test_amc_in_radians_matches_degrees(tmp_path):
    # rewrite every rotation in radians and declare :RADIANS; the root translation stays as is
    out = []
    for line in AMC.splitlines():
        t = line.split()
        if line == ":DEGREES":
            line = ":RADIANS"
        elif len(t) > 1 and not line.startswith(("#", ":")):
            vals = [float(x) for x in t[1:]]
            k = 3 if t[0] == "root" else 0
            line = " ".join(
                [t[0]] + [repr(v) for v in vals[:k]] + [repr(float(np.radians(v))) for v in vals[k:]]
            )
        out.append(line)
    amc = _write(tmp_path, "rad.amc", "\n".join(out) + "\n")
    a = read_asf_amc(FIX / "16.asf", amc)
    b = read_asf_amc(FIX / "16.asf", FIX / "16_15.amc")
    np.testing.assert_allclose(a.values, b.values, atol=1e-9, equal_nan=True)


def test_bvh_with_zero_frames(tmp_path):
    head, lines = _motion_lines(BVH)
    p = _write(tmp_path, "zero.bvh", head + "Frames: 0\n" + lines[1] + "\n")
    with pytest.raises(FileFormatError, match=r"'.*zero\.bvh' declares 0 frames; expected at least 1"):
        read_bvh(p)
    one = _write(tmp_path, "one.bvh", head + "Frames: 1\n" + "\n".join(lines[1:3]) + "\n")
    s = read_bvh(one)  # a single pose is kept as is (no time span to resample)
    assert s.n_frames == 1 and s.fps == 30.0 and np.isfinite(s.values[0, 2:]).all()
