"""``vid2gait compare`` and ``vid2gait identify`` in-process on synthetic walks and runs."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from vid2gait.cli import main
from vid2gait.synthetic import run_angles, walk_angles


@pytest.fixture
def gaits(tmp_path: Path) -> dict[str, Path]:
    out = {}
    for i in range(3):
        for gait, make in (("walk", walk_angles), ("run", run_angles)):
            p = tmp_path / "gaits" / f"{gait}{i}.csv"
            p.parent.mkdir(parents=True, exist_ok=True)
            make(240, rng=10 + i, fps=30.0 if i != 1 else 60.0).to_csv(p)
            out[f"{gait}{i}"] = p
    return out


def test_compare_prints_and_writes_the_matrix(tmp_path: Path, gaits: dict[str, Path], capsys) -> None:
    out = tmp_path / "cmp"
    files = [str(gaits[n]) for n in ("walk0", "walk1", "run0", "run1")]
    assert main(["compare", *files, "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "walk0" in printed and "run1" in printed
    lines = (out / "distances.csv").read_text().splitlines()
    assert lines[0] == "name,walk0,walk1,run0,run1"
    d = np.array([[float(v) for v in line.split(",")[1:]] for line in lines[1:]])
    np.testing.assert_allclose(d, d.T, atol=1e-5)
    assert np.all(np.diag(d) == 0)
    # walks at 30 and 60 fps are nearer each other than either is to a run
    assert d[0, 1] < min(d[0, 2], d[0, 3], d[1, 2], d[1, 3])
    assert (out / "distances.png").stat().st_size > 1000


def test_compare_skips_a_bad_file_and_needs_two(tmp_path: Path, gaits: dict[str, Path]) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("not,a,gait\n1,2,3\n")
    out = tmp_path / "cmp"
    assert main(["compare", str(gaits["walk0"]), str(gaits["run0"]), str(bad), "-o", str(out)]) == 1
    assert (out / "distances.csv").read_text().startswith("name,walk0,run0\n")
    assert main(["compare", str(gaits["walk0"]), str(bad), "-o", str(out)]) == 1


def test_identify_labels_probes_by_folder_names_and_by_csv(tmp_path: Path, gaits: dict[str, Path],
                                                           capsys) -> None:
    gallery = tmp_path / "gallery"
    for label in ("walk", "run"):
        (gallery / label).mkdir(parents=True)
        for i in (0, 1):
            shutil.copy(gaits[f"{label}{i}"], gallery / label / f"{label}{i}.csv")
    probes = [str(gaits["walk2"]), str(gaits["run2"])]
    out = tmp_path / "labels_out.csv"
    assert main(["identify", str(gallery), *probes, "-o", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert [line.split("\t")[:2] for line in printed] == [["walk2", "walk"], ["run2", "run"]]
    assert out.read_text().splitlines()[1].startswith("walk2,walk,")
    # the same gallery described by a labels CSV (names that differ from the folders)
    labels = tmp_path / "labels.csv"
    labels.write_text("file,label\nwalk/walk0.csv,W\nwalk/walk1.csv,W\nrun/run0.csv,R\nrun/run1.csv,R\n")
    assert main(["identify", str(gallery), *probes, "--labels", str(labels)]) == 0
    assert [line.split("\t")[1] for line in capsys.readouterr().out.splitlines()] == ["W", "R"]


def test_identify_refuses_a_gallery_of_one_class(tmp_path: Path, gaits: dict[str, Path]) -> None:
    gallery = tmp_path / "gallery"
    (gallery / "walk").mkdir(parents=True)
    shutil.copy(gaits["walk0"], gallery / "walk" / "a.csv")
    shutil.copy(gaits["walk1"], gallery / "walk" / "b.csv")
    assert main(["identify", str(gallery), str(gaits["run0"])]) == 1
    assert main(["identify", str(tmp_path / "nowhere"), str(gaits["run0"])]) == 1
