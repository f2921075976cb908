"""``python -m sumo_ridepool report DIR``: the single-run dashboard and the paper's figures.

For a run directory the report is the dashboard of :mod:`.dashboard` (``dashboard.html``,
``dashboard.png``) plus the paper's figures that one run can give; for a sweep directory it is
the paper's figures of §6 and ``index.md``.
"""

from __future__ import annotations

import argparse
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

from .dashboard import Dashboard, write_dashboard
from .data import ReportData, ReportOptions
from .figures import FIGURES, FigureResult, build_figure
from .page import write_index
from .paper import VECTOR_FORMATS, parse_formats, source_lines, write_caption

log = logging.getLogger(__name__)


@dataclass
class Report:
    """A written report.

    Attributes
    ----------
    out
        Folder of the PNGs, ``index.md`` and ``tab_Mismatch.*``.
    figures
        One result per figure of :data:`~sumo_ridepool.report.figures.FIGURES`.
    index
        The summary page.
    dashboard
        The single-run dashboard (run directories only).
    seconds
        Wall-clock seconds.
    """

    out: Path
    figures: list[FigureResult] = field(default_factory=list)
    index: Path | None = None
    dashboard: Dashboard | None = None
    paired: Path | None = None
    seconds: float = 0.0


def make_report(
    path: str | Path,
    out: str | Path | None = None,
    options: ReportOptions | None = None,
    only: list[str] | None = None,
    progress: bool = False,
    baseline: dict[str, str] | None = None,
    allow_mixed_code: bool = False,
) -> Report:
    """Build every figure (or those in ``only``) of a run or sweep directory.

    Parameters
    ----------
    path
        Run directory (``summary.json``) or sweep directory (``sweep.parquet``).
    out
        Output folder (default ``DIR/report``).
    options
        Report options.
    only
        Labels to build (``Img:Mismatch``...); default all.
    progress
        Print one line per figure.
    baseline
        Column → value filters of the baseline runs of ``paired.md`` (default: technique
        none / Θ = 0, see :mod:`sumo_ridepool.batch.paired`).
    allow_mixed_code
        Report a sweep whose runs come from different code (:mod:`sumo_ridepool.version`),
        marking ``index.md`` and ``paired.md``, instead of refusing it.

    Raises
    ------
    FileNotFoundError, ValueError
        If ``path`` holds no finished run; an unknown label in ``only``; a sweep whose runs
        come from different code (unless ``allow_mixed_code``).
    """
    t0 = time.perf_counter()
    data = ReportData.load(path, options)
    from ..version import mixed_code

    mixed = mixed_code(data.table) if data.kind == "sweep" else None
    if mixed and not allow_mixed_code:
        msg = (f"{path}: {mixed}; rerun the older runs (delete their run directories and run "
               "the sweep again) or pass --allow-mixed-code to mark the report instead")
        raise ValueError(msg)
    if mixed:
        log.warning("%s: %s (marked in index.md and paired.md)", path, mixed)
    if out is not None:
        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
    else:  # inside the run or sweep directory (data): never through a link out of it
        from ..rundir import own_folder

        folder = own_folder(data.root / "report")
    from .counterfactual import LABEL as CF_LABEL
    from .counterfactual import fig_counterfactual

    labels = [lab for lab, _ in FIGURES] + [CF_LABEL]
    # + the counterfactual diagnostics when the runs have them (or it is asked for)
    cf = "cf_epochs" in data.table.columns or bool(only and CF_LABEL in only)
    figures = [*FIGURES, *([(CF_LABEL, fig_counterfactual)] if cf else [])]
    if only:
        bad = [o for o in only if o not in labels]
        if bad:
            msg = f"unknown figure(s) {', '.join(bad)}; known: {', '.join(labels)}"
            raise ValueError(msg)
    rep = Report(folder)
    if data.kind == "run":
        t1 = time.perf_counter()
        rep.dashboard = write_dashboard(data, str(data.table["run_dir"].iloc[0]), folder)
        log.info("dashboard %s (%.1f s)", rep.dashboard.html, time.perf_counter() - t1)
    for label, fn in figures:
        if only and label not in only:
            continue
        t1 = time.perf_counter()
        res = build_figure(label, fn, data, folder)
        rep.figures.append(res)
        if res.file is not None:
            write_caption(res.file, title=res.title, notes=res.notes, label=label,
                          source=source_lines(data),
                          command=f"python -m sumo_ridepool report {data.root}")
        if progress:
            what = res.file.name if res.file else f"skipped: {res.skipped}"
            print(f"  {label:<24} {what} ({time.perf_counter() - t1:.1f} s)", flush=True)
    from ..batch.paired import write_paired

    rep.paired = write_paired(data.table, data.axes, folder, baseline=baseline)
    rep.index = write_index(data, rep.figures, folder)
    if mixed:
        text = rep.index.read_text(encoding="utf-8")
        head, _, rest = text.partition("\n")
        rep.index.write_text(f"{head}\n\n**WARNING: {mixed}.**\n{rest}", encoding="utf-8")
    rep.seconds = time.perf_counter() - t0
    return rep


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``python -m sumo_ridepool report``."""
    p.add_argument(
        "dir",
        type=Path,
        help="run directory (dashboard.html + the figures one run gives) or sweep directory "
        "(the paper's figures)",
    )
    p.add_argument("--out", type=Path, help="output folder (default DIR/report)")
    p.add_argument(
        "--only",
        action="append",
        metavar="LABEL",
        help="build only this figure (repeatable), e.g. Img:Mismatch",
    )
    p.add_argument(
        "--strict", action="store_true", help="never draw against a substitute axis (skip instead)"
    )
    p.add_argument(
        "--t-max",
        type=float,
        help="t_M of the zones in s (default the runs' rates.t_max, else 150)",
    )
    p.add_argument(
        "--mismatch-window",
        type=float,
        help="r_z counts requests of this many seconds before the snapshot (default 10 epochs)",
    )
    p.add_argument(
        "--baseline",
        action="append",
        default=[],
        metavar="COLUMN=VALUE",
        help="baseline runs of paired.md (default technique none or Θ = 0), e.g. variant=base",
    )
    p.add_argument("--dpi", type=int, default=110, help="resolution of the PNGs (110)")
    p.add_argument("--vector", type=_vector_formats, default=VECTOR_FORMATS, metavar="FORMATS",
                   help="formats of the paper-ready copies beside every PNG: pdf,svg (default), "
                   "pdf, svg, or none (PNGs only: a quicker report)")
    p.add_argument("--allow-mixed-code", action="store_true",
                   help="report a sweep whose runs come from different code (version, commit, "
                   "dirty flag in summary.json), marked as such, instead of refusing it")
    p.add_argument("--quiet", action="store_true", help="no line per figure")


def _vector_formats(text: str) -> tuple[str, ...]:
    """``--vector``'s value (argparse reports a bad one as a usage error, exit 2)."""
    try:
        return parse_formats(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def run(args: argparse.Namespace) -> int:
    """Run ``report``."""
    opts = ReportOptions(
        strict=args.strict, t_max=args.t_max, mismatch_window_s=args.mismatch_window, dpi=args.dpi,
        vector=args.vector,
    )
    if not args.quiet:
        print(f"report of {args.dir}:", flush=True)
    from ..batch.paired import parse_filters

    rep = make_report(args.dir, args.out, opts, only=args.only, progress=not args.quiet,
                      baseline=parse_filters(args.baseline or []) or None,
                      allow_mixed_code=args.allow_mixed_code)
    n = sum(r.file is not None for r in rep.figures)
    print(
        f"{n} figures written, {len(rep.figures) - n} skipped, in {rep.seconds:.1f} s: {rep.index}"
    )
    if rep.dashboard is not None:
        print(f"dashboard: {rep.dashboard.html}")
    if rep.paired is not None:
        print(f"paired differences (method − baseline, 95 % t interval over seeds): {rep.paired}")
    return 0
