"""``python -m sumo_ridepool``: see :mod:`sumo_ridepool.cli`."""

import sys

try:
    from .cli import main
except (ImportError, MemoryError) as exc:  # a broken install, or ulimit -v too low to start
    print(f"error: sumo_ridepool could not start ({type(exc).__name__}: {exc}); under a memory "
          "limit this means memory ran out, else the installation is incomplete",
          file=sys.stderr)
    sys.exit(2)

sys.exit(main())
