"""The package version (one place; ``sumo_ridepool.__version__`` and
:func:`sumo_ridepool.version.code_version` read it)."""

__version__ = "0.1.0"
