"""``python -m desktop [SCENARIO] [--run] [--screenshot FILE.png]``."""

import sys

from desktop.app import main

sys.exit(main())
