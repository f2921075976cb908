"""sumo_ridepool: ridepooling microsimulation on Eclipse SUMO with anticipatory dispatching."""

__version__ = "0.1.0"
