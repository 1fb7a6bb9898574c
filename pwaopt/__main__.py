"""``python -m pwaopt``: the ``pwaopt`` command (:func:`pwaopt.cli.main`)."""

import sys

from pwaopt.cli import main

sys.exit(main())
