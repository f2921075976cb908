"""Generation and rejection rates (paper §4, SPEC §5) and the zones they use.

Seven variants behind one protocol (:class:`~.base.RateModel`), built by
:func:`~.factory.make_rate`:

========  ============================================  =============================
name      definition                                    module
========  ============================================  =============================
gen_b     requests emerged at the node since last τ     :mod:`.basic`
rej_b     requests from the node rejected at last τ     :mod:`.basic`
gen_s     Σ_w Gen_B(w) / (ψ + t_V(u, w))                :mod:`.smooth`
rej_s     Σ_w Rej_B(w) / (ψ + t_V(u, w))                :mod:`.smooth`
gen_pf    particle filter per zone on emerged counts    :mod:`.particle`
rej_pf    particle filter per zone on rejected counts   :mod:`.particle`
gen_h     mean of past days per zone in [τ_{i-1}, τ_i)  :mod:`.historical`
========  ============================================  =============================

Zones: :func:`~.zones.compute_zones` (Wallar et al. ILP). Recording and maps: :mod:`.record`.
"""

from .base import RATE_NAMES, RateModel
from .basic import BasicRate
from .factory import DEFAULT_PARAMS, make_rate
from .historical import HistoricalRate
from .particle import ParticleFilterRate
from .smooth import SmoothRate
from .zones import Zones, compute_zones, write_zones_csv

__all__ = [
    "DEFAULT_PARAMS",
    "RATE_NAMES",
    "BasicRate",
    "HistoricalRate",
    "ParticleFilterRate",
    "RateModel",
    "SmoothRate",
    "Zones",
    "compute_zones",
    "make_rate",
    "write_zones_csv",
]
