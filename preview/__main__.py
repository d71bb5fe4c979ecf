"""``python -m preview`` is the same as ``mot-preview``."""

import sys

from .cli import main

sys.exit(main())
