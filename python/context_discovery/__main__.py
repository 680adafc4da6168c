"""``python -m context_discovery``: the command line."""

import sys

try:
    from .cli import main
except KeyboardInterrupt:  # Ctrl-C while the package loads
    sys.exit(130)

sys.exit(main())
