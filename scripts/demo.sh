#!/usr/bin/env bash
# Set up (scripts/setup.sh) and run the embedded demo: a generated video folder, tracked, modelled and
# synthesized, with a report. Output goes to ./demo_out unless an -o OUT is given.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
if [ "$#" -eq 0 ]; then set -- -o demo_out; fi
.venv/bin/vid2gait demo "$@"
