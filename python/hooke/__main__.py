"""``python -m hooke``: the ``hooke`` command line (:mod:`hooke.cli`)."""

import sys

from .cli import main

sys.exit(main())
