"""``python -m pinrobust``: the command-line tool (the demo with no arguments)."""

import sys

from .cli import main

sys.exit(main())
