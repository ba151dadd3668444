"""``python -m ditsmc``: the same command line as ``ditsmc``."""

import sys

from .cli import main

if __name__ == "__main__":  # pragma: no branch
    sys.exit(main())
