"""``python -m sumo_ridepool``: see :mod:`sumo_ridepool.cli`."""

import sys

from .cli import main

sys.exit(main())
