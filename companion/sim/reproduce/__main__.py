"""``python -m companion.sim.reproduce``."""

import sys

from . import main

sys.exit(main())
