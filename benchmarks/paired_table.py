"""Markdown table of a sweep: KPI means per setting and paired differences against a baseline.

    python benchmarks/paired_table.py SWEEP_DIR [SWEEP_DIR ...] \\
        --by anticipation.theta anticipation.rate --baseline anticipation.theta=0.0 \\
        --pair scenario.seed

The code is :mod:`sumo_ridepool.batch.paired_table` (its docstring explains every option);
this script is its command line, kept here where the docs' commands name it.
"""

from __future__ import annotations

import sys

from sumo_ridepool.batch.paired_table import (  # noqa: F401 (re-exported for the tests)
    DEFAULT_KPIS,
    KPIS,
    budgets,
    main,
    marginal,
    read_sweeps,
    relative,
    render,
    table,
)

if __name__ == "__main__":
    sys.exit(main())
