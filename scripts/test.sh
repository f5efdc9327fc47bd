#!/usr/bin/env bash
# Set up (scripts/setup.sh), lint and type-check, then run the whole test suite, slow tests included.
# Extra args go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/ruff check src tests scripts
.venv/bin/mypy
.venv/bin/python -m pytest -n 2 "$@"
