"""``python -m vpasm.cli``: the ``vpasm`` command."""

import sys

from .main import main

sys.exit(main())
