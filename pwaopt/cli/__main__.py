"""``python -m pwaopt.cli``: the ``pwaopt`` command."""

import sys

from pwaopt.cli import main

sys.exit(main())
