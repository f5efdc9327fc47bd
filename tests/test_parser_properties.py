"""Property-based tests of every parser of a user's file (issue 15, item 10), with hypothesis.

For each parser (``AngleSeries.from_csv``, ``read_keypoints``, ``models.load`` of a model folder, the BVH
and ASF/AMC readers), hypothesis draws mutations of a good file (bit flips, truncation, spans duplicated
or deleted, random bytes, numbers replaced by nan, inf, 1e308, text ...): the parser either succeeds or
raises a :class:`Vid2GaitError` subclass, and never hangs (a deadline per example and a hard watchdog).
The good files and the parsers are those of ``scripts/fuzz_parsers.py`` (which runs 10,000 random
mutations per parser); hypothesis adds shrinking to a minimal failing file and a fixed example order
(``derandomize``) for CI. Set ``VID2GAIT_HYPOTHESIS_PROFILE=long`` for a longer local run.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import re
import signal
import tempfile
import threading
import warnings
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vid2gait.errors import Vid2GaitError

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "fuzz_parsers.py"
_spec = importlib.util.spec_from_file_location("fuzz_parsers_for_properties", SCRIPT)
assert _spec is not None and _spec.loader is not None
fuzz = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fuzz)

#: Examples per parser in CI: about 1-3 s per parser on a loaded 2-core machine (the script runs 10,000).
CI_EXAMPLES = 60
#: A parse takes milliseconds; 5 s flags a pathological case without flaking on a loaded CI machine.
DEADLINE_MS = 5000
#: Hard limit on one parse, enforced by a timer signal: a true hang fails the test instead of stalling it.
HANG_SECONDS = 30.0

_COMMON = dict(deadline=DEADLINE_MS, derandomize=True, database=None, print_blob=False,
               suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile("vid2gait-ci", max_examples=CI_EXAMPLES, **_COMMON)  # type: ignore[arg-type]
settings.register_profile("vid2gait-long", max_examples=2000, **_COMMON)  # type: ignore[arg-type]
PROFILE = settings.get_profile("vid2gait-long" if os.environ.get("VID2GAIT_HYPOTHESIS_PROFILE") == "long"
                               else "vid2gait-ci")

#: What a number of the file is replaced by: the script's list, a few more edge values, and integers past
#: int64, past float and past Python's 4300-digit limit of int parsing.
REPLACEMENTS = (*fuzz._REPLACEMENTS, b"NaN", b"-0", b"1e-320", b"1,5", b"0x10",
                b"99999999999999999999", b"9" * 400, b"9" * 5000)
NUMBER = re.compile(fuzz._NUMBER.pattern)

# -- mutation strategies: each maps the good bytes to a strategy of mutated bytes ---------------------


def bit_flips(data: bytes) -> st.SearchStrategy[bytes]:
    def flip(flips: list[tuple[int, int]]) -> bytes:
        buf = bytearray(data)
        for i, bit in flips:
            buf[i] ^= 1 << bit
        return bytes(buf)

    return st.lists(st.tuples(st.integers(0, len(data) - 1), st.integers(0, 7)), min_size=1,
                    max_size=8).map(flip)


def truncation(data: bytes) -> st.SearchStrategy[bytes]:
    return st.integers(0, len(data) - 1).map(lambda k: data[:k])


def _span(data: bytes) -> st.SearchStrategy[tuple[int, int]]:
    """A non-empty span (start, end) of ``data``."""
    return st.integers(0, len(data) - 1).flatmap(
        lambda a: st.integers(a + 1, len(data)).map(lambda b: (a, b)))


def span_duplicated(data: bytes) -> st.SearchStrategy[bytes]:
    return _span(data).map(lambda ab: data[: ab[1]] + data[ab[0]: ab[1]] + data[ab[1]:])


def span_deleted(data: bytes) -> st.SearchStrategy[bytes]:
    return _span(data).map(lambda ab: data[: ab[0]] + data[ab[1]:])


def random_bytes(data: bytes) -> st.SearchStrategy[bytes]:
    return st.binary(max_size=400)


def numbers_replaced(data: bytes) -> st.SearchStrategy[bytes]:
    spans = [m.span() for m in NUMBER.finditer(data)]
    if not spans:
        return span_deleted(data)

    def replace(edits: list[tuple[int, bytes]]) -> bytes:
        buf = data
        for k, new in sorted(edits, key=lambda e: -spans[e[0]][0]):
            a, b = spans[k]
            buf = buf[:a] + new + buf[b:]
        return buf

    return st.lists(st.tuples(st.integers(0, len(spans) - 1), st.sampled_from(REPLACEMENTS)), min_size=1,
                    max_size=4, unique_by=lambda e: e[0]).map(replace)


MUTATIONS: tuple[Callable[[bytes], st.SearchStrategy[bytes]], ...] = (
    bit_flips, truncation, span_duplicated, span_deleted, random_bytes, numbers_replaced)


def mutated_files(files: dict[str, bytes]) -> st.SearchStrategy[tuple[str, str, bytes]]:
    """(file name, mutation name, mutated bytes) of one of ``files``, the others kept good."""
    def labelled(f: str, m: Callable[[bytes], st.SearchStrategy[bytes]]) -> st.SearchStrategy[
            tuple[str, str, bytes]]:
        return m(files[f]).map(lambda b: (f, m.__name__, b))

    return st.one_of(*(labelled(f, m) for f in files for m in MUTATIONS))


class Hang(Exception):
    """A parse ran past :data:`HANG_SECONDS` (raised by the watchdog's timer signal)."""


@contextlib.contextmanager
def watchdog(seconds: float) -> Iterator[None]:
    """Raise :class:`Hang` in the block after ``seconds`` (main thread only; elsewhere the deadline)."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "setitimer"):
        yield
        return

    def fire(signum: int, frame: object) -> None:
        raise Hang(f"a parse ran past {seconds} s")

    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@pytest.fixture(scope="module")
def good_cases(tmp_path_factory) -> dict[str, tuple[dict[str, bytes], Callable[[Path], object]]]:
    """Per parser: its good files and parse(folder); each good case parses (and warms lazy imports)."""
    cases = {}
    for name, build in fuzz.PARSERS.items():
        tmp = tmp_path_factory.mktemp(re.sub(r"\W", "_", name))
        files, parse = build(tmp)
        case = tmp / "good"
        case.mkdir()
        for f, data in files.items():
            (case / f).write_bytes(data)
        parse(case)
        cases[name] = (files, parse)
    import scipy.signal  # noqa: F401  (a mutated take may need resampling: imported here, not timed)

    return cases


@pytest.mark.parametrize("parser", sorted(fuzz.PARSERS))
def test_mutated_files_succeed_or_raise_package_errors(good_cases, parser):
    files, parse = good_cases[parser]
    outcomes: Counter[str] = Counter()

    @PROFILE
    @given(mutation=mutated_files(files))
    def check(mutation: tuple[str, str, bytes]) -> None:
        target, _, data = mutation
        with tempfile.TemporaryDirectory(prefix="vid2gait-prop-") as t:
            case = Path(t)
            for f, good in files.items():
                (case / f).write_bytes(data if f == target else good)
            with warnings.catch_warnings(), watchdog(HANG_SECONDS):
                warnings.simplefilter("ignore")  # a parser may warn about an odd file; exceptions count
                try:
                    parse(case)
                except Vid2GaitError as exc:
                    outcomes["package error"] += 1
                    assert str(exc).strip(), f"{type(exc).__name__} with an empty message"
                else:
                    outcomes["parsed"] += 1

    check()
    # the property held on every example, and the examples were real: a third at least are rejected
    total = sum(outcomes.values())
    assert total >= PROFILE.max_examples // 2, outcomes
    assert outcomes["package error"] > total // 3, outcomes


def _draws(strategy: st.SearchStrategy[bytes], n: int) -> list[bytes]:
    """``n`` examples hypothesis draws from ``strategy`` (derandomized: the same every run)."""
    drawn: list[bytes] = []

    @settings(PROFILE, max_examples=n, deadline=None)
    @given(data=strategy)
    def draw(data: bytes) -> None:
        drawn.append(data)

    draw()
    return drawn


@pytest.mark.parametrize("mutation", MUTATIONS, ids=lambda m: m.__name__)
def test_mutation_strategies_change_the_file(mutation):
    # each strategy draws bytes different from the good file (the property above would pass vacuously
    # on unchanged files); a small CSV
    good = b"t,a,b\n0.0,1.5,2.25\n0.1,-3,4e-2\n"
    drawn = _draws(mutation(good), 30)
    changed = sum(d != good for d in drawn)
    assert len(drawn) >= 20 and changed >= 0.8 * len(drawn), (changed, len(drawn))


def _replace_once(data: bytes, old: bytes, new: bytes) -> bytes:
    assert data.count(old) >= 1, f"{old!r} not in the good file"
    return data.replace(old, new, 1)


#: Inputs the long profile found (``VID2GAIT_HYPOTHESIS_PROFILE=long``, 2000 examples per parser), shrunk,
#: that raised a foreign exception before they were fixed: (parser, file, edit of the good bytes, what was
#: raised and where); each now raises the package's error.
KNOWN_FOREIGN = [
    ("keypoints", "k.json", lambda b: _replace_once(b, b'"frame": 0', b'"frame": 99999999999999999999'),
     "TypeError: np.isfinite on a JSON integer past int64 (keypoints.py, the frame check)"),
    ("keypoints", "k.json", lambda b: _replace_once(b, b"49.78628033320636", b"9" * 400),
     "OverflowError: float() of a 400-digit JSON integer (keypoints.py, the point check)"),
    ("keypoints", "k.json", lambda b: _replace_once(b, b"49.78628033320636", b"9" * 5000),
     "ValueError: json.loads of an integer over 4300 digits is not caught (keypoints.py)"),
    ("models.load", "model.json", lambda b: _replace_once(b, b'"order_": 2', b'"order_": ' + b"9" * 5000),
     "ValueError: json.loads of an integer over 4300 digits is not caught (models/_base.py load)"),
    ("asf/amc", "s.asf", lambda b: _replace_once(b, b"RX RY RZ", b"RX RRY RZ"),
     "KeyError: the root's 'order' tokens are not checked like a bone's dof (mocap/_asf_amc.py)"),
]


@pytest.mark.parametrize("parser, target, edit, reason", [
    pytest.param(*k, id=f"{k[0]}-{i}") for i, k in enumerate(KNOWN_FOREIGN)])
def test_known_mutations_raise_package_errors(good_cases, tmp_path, parser, target, edit, reason):
    files, parse = good_cases[parser]
    for f, good in files.items():
        (tmp_path / f).write_bytes(edit(good) if f == target else good)
    try:
        parse(tmp_path)
    except Vid2GaitError:
        pass
    except Exception as exc:  # noqa: BLE001 - the foreign exception is what this test reports
        raise AssertionError(f"{type(exc).__name__}: {exc}"[:300]) from exc
