"""Every parser of a user's file raises only the package's errors on mutated bytes (issue 15, item 10).

A bounded number of the mutations of ``scripts/fuzz_parsers.py`` (bit flips, truncation, spans duplicated
or deleted, random bytes, numbers replaced by nan, inf, 1e308 or text) per parser; the script runs
10,000 per parser and prints the counts.
"""

from __future__ import annotations

import importlib.util
import warnings
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "fuzz_parsers.py"
spec = importlib.util.spec_from_file_location("fuzz_parsers", SCRIPT)
assert spec is not None and spec.loader is not None
fuzz = importlib.util.module_from_spec(spec)
spec.loader.exec_module(fuzz)

#: Inputs per parser here: a few seconds each on 2 cores (the script runs 10,000).
N_INPUTS = 100


@pytest.mark.parametrize("parser", sorted(fuzz.PARSERS))
def test_mutated_files_raise_only_package_errors(parser):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # parsers may warn about odd files; only exceptions count here
        counts, foreign = fuzz.run(parser, N_INPUTS, seed=1, max_seconds=5.0)
    assert counts["foreign"] == 0, foreign[:5]
    assert counts["slow"] == 0
    # the mutations are real: most inputs are rejected, with the package's errors
    assert counts["package error"] > N_INPUTS // 2
