"""Anticipatory techniques of the paper (§3.2, §3.3; SPEC §3-4) as RTV plug-ins.

``anticipation.technique`` selects ``none``, ``rewards`` (c_A = c - Θ·R at the route's last
node LN or idle node IN), ``artificial`` (m future requests with origins drawn from a
generation rate and rejection penalty Γ·p_KO) or ``both``. The rate is one of the seven of
:mod:`sumo_ridepool.rates`. See :mod:`.settings` for every key.
"""

from __future__ import annotations

from .plugin import Anticipation, make_anticipation
from .settings import AnticipationSettings

__all__ = ["Anticipation", "AnticipationSettings", "make_anticipation"]
