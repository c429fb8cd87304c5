"""``python -m grainshape.cli``."""

import sys

from . import main

sys.exit(main())
