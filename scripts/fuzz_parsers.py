"""Every parser of a user's file on mutated copies of good files: counts of foreign exceptions.

Each parser must raise only the package's errors (``Vid2GaitError``: naming the file and what was
wrong) on any bytes, and never hang. Mutations: bit flips, truncation, spans duplicated or deleted,
random bytes, numbers replaced by nan, inf, 1e308 or text. Run:

    .venv/bin/python scripts/fuzz_parsers.py [--n 10000] [--seed 0]

It prints, per parser, how many inputs raised a package error, parsed, or raised something else (with
the first few of those). ``tests/test_parser_mutations.py`` runs a bounded number of the same inputs.
"""

from __future__ import annotations

import argparse
import re
import shutil
import sys
import tempfile
import time
import traceback
from collections import Counter
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).absolute().parents[1]
sys.path.insert(0, str(ROOT / "src"))

_NUMBER = re.compile(rb"-?\d+\.?\d*(?:[eE][-+]?\d+)?")
_REPLACEMENTS = (b"nan", b"inf", b"-inf", b"1e308", b"-1e308", b"text", b"", b"1e30", b"0")


def mutate(data: bytes, rng: np.random.Generator) -> bytes:
    """One random mutation of ``data`` (module notes)."""
    op = int(rng.integers(6))
    n = len(data)
    if n == 0 or op == 4:
        return bytes(rng.integers(0, 256, size=int(rng.integers(1, 200)), dtype=np.uint8))
    if op == 0:  # bit flips
        buf = bytearray(data)
        for _ in range(int(rng.integers(1, 8))):
            i = int(rng.integers(n))
            buf[i] ^= 1 << int(rng.integers(8))
        return bytes(buf)
    if op == 1:  # truncation
        return data[: int(rng.integers(n))]
    a, b = sorted(int(v) for v in rng.integers(0, n, size=2))
    if op == 2:  # span duplicated
        return data[:b] + data[a:b] + data[b:]
    if op == 3:  # span deleted
        return data[:a] + data[b:]
    numbers = list(_NUMBER.finditer(data))  # op 5: numbers replaced
    if not numbers:
        return data[:a] + data[b:]
    buf = data
    for m in sorted(rng.choice(numbers, size=min(len(numbers), int(rng.integers(1, 4))), replace=False),
                    key=lambda m: -m.start()):
        buf = buf[: m.start()] + _REPLACEMENTS[int(rng.integers(len(_REPLACEMENTS)))] + buf[m.end():]
    return buf


def _angles(tmp: Path) -> tuple[dict[str, bytes], Callable[[Path], object]]:
    from vid2gait import AngleSeries

    return ({"angles.csv": (ROOT / "fixtures/clips/walk_textured_side/angles.csv").read_bytes()},
            lambda d: AngleSeries.from_csv(d / "angles.csv"))


def _keypoints(tmp: Path) -> tuple[dict[str, bytes], Callable[[Path], object]]:
    from vid2gait import read_keypoints

    return ({"k.json": (ROOT / "fixtures/clips/walk_textured_side/keypoints.json").read_bytes()},
            lambda d: read_keypoints(d / "k.json", frame_size=(160, 120)))


def _model(tmp: Path) -> tuple[dict[str, bytes], Callable[[Path], object]]:
    from vid2gait.models import load, make_model
    from vid2gait.synthetic import walk_angles

    make_model("ar-ica", order=2).fit(walk_angles(90, rng=0), rng=0).save(tmp / "model")
    files = {name: (tmp / "model" / name).read_bytes() for name in ("model.json", "arrays.npz")}
    return files, load


#: Frames kept of the fixture takes: mutations hit the header as often as the motion, and a case parses
#: in milliseconds.
_FRAMES = 40


def _bvh(tmp: Path) -> tuple[dict[str, bytes], Callable[[Path], object]]:
    from vid2gait.mocap import read_bvh

    lines = next((ROOT / "fixtures/mocap").rglob("*.bvh")).read_bytes().splitlines(keepends=True)
    at = next(i for i, line in enumerate(lines) if line.startswith(b"Frames:"))
    short = [*lines[:at], f"Frames:\t{_FRAMES}\n".encode(), *lines[at + 1: at + 2 + _FRAMES]]
    return {"take.bvh": b"".join(short)}, lambda d: read_bvh(d / "take.bvh")


def _asf_amc(tmp: Path) -> tuple[dict[str, bytes], Callable[[Path], object]]:
    from vid2gait.mocap import read_asf_amc

    amc = next((ROOT / "fixtures/mocap").rglob("*.amc"))
    asf = next(amc.parent.glob("*.asf"))
    text = amc.read_bytes()
    cut = re.search(rf"\r?\n{_FRAMES + 1}\r?\n".encode(), text)  # the AMC frames are numbered from 1
    return ({"s.asf": asf.read_bytes(), "t.amc": text[: cut.start() + 1] if cut else text},
            lambda d: read_asf_amc(d / "s.asf", d / "t.amc", fps=None))


#: Parser name -> builder of (good files, parse(folder)).
PARSERS: dict[str, Callable[[Path], tuple[dict[str, bytes], Callable[[Path], object]]]] = {
    "angles.csv": _angles, "keypoints": _keypoints, "models.load": _model, "bvh": _bvh, "asf/amc": _asf_amc,
}


def run(name: str, n: int, seed: int, *, max_seconds: float = 10.0) -> tuple[Counter, list[str]]:
    """``n`` mutated inputs through parser ``name``: counts of outcomes and the foreign exceptions."""
    from vid2gait.errors import Vid2GaitError

    rng = np.random.default_rng(seed)
    counts: Counter = Counter()
    foreign: list[str] = []
    with tempfile.TemporaryDirectory(prefix="vid2gait-fuzz-") as t:
        tmp = Path(t)
        files, parse = PARSERS[name](tmp)
        case = tmp / "case"
        case.mkdir()
        for f, data in files.items():
            (case / f).write_bytes(data)
        parse(case)  # the good files parse; and the lazy imports (scipy.signal ...) are not timed
        import scipy.signal  # noqa: F401  (resampling a mutated take needs it; the good one may not)
        for _ in range(n):
            shutil.rmtree(case, ignore_errors=True)
            case.mkdir()
            target = list(files)[int(rng.integers(len(files)))]
            for f, data in files.items():
                (case / f).write_bytes(mutate(data, rng) if f == target else data)
            t0 = time.perf_counter()
            try:
                parse(case)
                counts["parsed"] += 1
            except Vid2GaitError:
                counts["package error"] += 1
            except Exception as exc:  # noqa: BLE001 - what this script counts
                counts["foreign"] += 1
                frame = traceback.extract_tb(exc.__traceback__)[-1]
                foreign.append(f"{type(exc).__name__}: {str(exc)[:100]} ({Path(frame.filename).name}:"
                               f"{frame.lineno}, mutated {target})")
            if time.perf_counter() - t0 > max_seconds:
                counts["slow"] += 1
    return counts, foreign


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10000, help="inputs per parser (default 10000)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--parsers", nargs="+", default=list(PARSERS), choices=list(PARSERS))
    args = ap.parse_args()
    import warnings

    warnings.simplefilter("ignore")
    print("| parser | inputs | package error | parsed | foreign | slow (> 10 s) |\n|---|---|---|---|---|---|")
    details = {}
    foreign_all: dict[str, list[str]] = {}
    for name in args.parsers:
        counts, foreign = run(name, args.n, args.seed)
        foreign_all[name] = foreign
        print(f"| {name} | {args.n} | {counts['package error']} | {counts['parsed']} | {counts['foreign']} | "
              f"{counts['slow']} |", flush=True)
        details[name] = Counter(f.split(":")[0] + " at " + f.rsplit("(", 1)[-1].rstrip(")") for f in foreign)
    for name, c in details.items():
        for text, k in c.most_common(8):
            example = next(f for f in foreign_all[name] if f.startswith(text.split(" at ")[0]))
            print(f"  {name}: {k} x {text}; e.g. {example}")


if __name__ == "__main__":
    main()
