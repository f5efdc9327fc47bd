"""``python -m vid2gait``."""

import sys

from .cli import main

sys.exit(main())
