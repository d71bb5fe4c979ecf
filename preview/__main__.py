"""``python -m preview`` is the same as ``mot-preview``."""

import sys

from .cli import main

# Guarded: worker processes of `--jobs` (started with "spawn") import this module again.
if __name__ == "__main__":
    sys.exit(main())
