"""``python -m context_discovery``: the command line."""

import sys

from .cli import main

sys.exit(main())
