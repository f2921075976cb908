"""The paper's figures and a summary page from a run or a sweep (``python -m sumo_ridepool
report DIR``): :mod:`.data` (runs, axes, roles), :mod:`.spatial` (per zone / per node),
:mod:`.figures` (one function per figure), :mod:`.page` (``index.md``), :mod:`.cli`."""

from .cli import Report, make_report
from .data import ReportData, ReportOptions
from .figures import FIGURES, FigureResult

__all__ = ["FIGURES", "FigureResult", "Report", "ReportData", "ReportOptions", "make_report"]
