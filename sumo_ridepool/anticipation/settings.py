"""Settings of the anticipatory techniques (the scenario's ``[anticipation]`` table).

The section is defined with every other one in :mod:`sumo_ridepool.settings` (defaults, help
texts and checks beside each field); this module keeps its names where the plug-in reads them.
"""

from __future__ import annotations

from ..settings import (
    IDLE_OBJECTIVES,
    NODES,
    REWARD_FORMS,
    TECHNIQUES,
    VALUES,
    AnticipationSettings,
)

__all__ = ["IDLE_OBJECTIVES", "NODES", "REWARD_FORMS", "TECHNIQUES", "VALUES",
           "AnticipationSettings"]
