"""The paper's figures (§6), one function each, named after the paper's labels.

Every function takes the :class:`~sumo_ridepool.report.data.ReportData` and the output folder
and returns a :class:`FigureResult`: the PNG written (``Img_IdleVSFinal.png`` for
``Img:IdleVSFinal``) or the reason it was skipped. KPIs are averaged over seeds (shaded band:
± one standard deviation where there are several).

============================  =========================================================
``Img:IdleVSFinal``           users' cost, rejection %, VHT vs Θ, LN vs IN (Gen_B)
``Img:7methods``              the same vs Θ for each rate (solid Gen_*, dotted Rej_*; LN)
``Img:TWDetour``              wait and detour vs Θ (Gen_B and Rej_PF where present)
``Img:ResultsArtificial1``    rejection %, VHT vs Γ per generation rate, baseline black
``Img:ResultsArtificial2``    wait, detour vs Γ per generation rate, baseline black
``Img:RejVHT10Days``          rejection %, VHT per day for each method (variant/technique)
``Img:TWDet10Days``           wait, detour per day for each method
``fig:RejInTime``             baseline − method accumulated rejections over the epochs
``Img:WhereVeh``              per zone, vehicles at the end: method − baseline
``Img:WhereRej``              per origin zone, rejection rate: method − baseline
``Img:Mismatch``              M_z per zone for the baseline and the methods (+ tab:Mismatch)
``Img:PaperWalking``          per node rejection rate, mean wait, mean delay (baseline)
============================  =========================================================

Baseline and methods (``fig:RejInTime`` and the spatial figures): the baseline is the variant
without anticipation (``technique = none``), else the runs with ``technique = none``, else
Θ = 0, else Γ = 0; each method is a group of the remaining runs (by rate, node, variant...)
at its best Θ/Γ (fewest rejections), LN only and Gen_B and Rej_PF only where present (the
paper's choices); at most four. In a generic sweep the baseline is the first value of the first
axis.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import spatial
from .data import (
    MIN_ZONES,
    ROLE_COLUMNS,
    ReportData,
    ReportOptions,
    aggregate,
    axis_label,
    label_value,
    series_label,
)

log = logging.getLogger(__name__)

KPI = {
    "users_cost": ("Average users' cost ($/request)", 1.0),
    "rejection_rate": ("Rejected requests (%)", 100.0),
    "vht_h": ("VHT (h)", 1.0),
    "mean_wait_s": ("Average waiting time (s)", 1.0),
    "mean_detour_s": ("Average detour (s)", 1.0),
}
PAPER_RATES = ("gen_b", "rej_pf")
MAX_METHODS = 4


@dataclass
class FigureResult:
    """One figure of the report.

    Attributes
    ----------
    label
        The paper's label (``Img:IdleVSFinal``).
    title
        What it shows.
    file
        The PNG written, or ``None`` when skipped.
    skipped
        Why it was skipped (empty when written).
    notes
        How it was built (axes used, substitutions, runs).
    extra
        Other files written (``tab_Mismatch.csv``...).
    table_md
        A Markdown table to show with it (``tab:Mismatch``).
    """

    label: str
    title: str
    file: Path | None = None
    skipped: str = ""
    notes: list[str] = field(default_factory=list)
    extra: list[Path] = field(default_factory=list)
    table_md: str = ""


class Skip(Exception):
    """A figure cannot be built from the data present (the message says why)."""


def file_name(label: str) -> str:
    """``Img:IdleVSFinal`` → ``Img_IdleVSFinal.png``."""
    return label.replace(":", "_").replace("/", "_") + ".png"


def _figure(n: int, width: float = 4.3, height: float = 3.6):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width * n, height), layout="constrained")
    axes = fig.subplots(1, n, squeeze=False)[0]
    return fig, list(axes)


def _save(fig: Any, out: Path, label: str, options: ReportOptions) -> Path:
    """The PNG (with its heading), and the paper-ready PDF/SVG without it (:mod:`.paper`) in
    the formats of ``options.vector``."""
    from .paper import save_vector

    path = out / file_name(label)
    fig.savefig(path, dpi=options.dpi)
    save_vector(fig, path, formats=options.vector)
    return path


# ---------------------------------------------------------------------- KPI line figures
def _x_column(data: ReportData, role: str) -> tuple[str, list[str]]:
    """The x column for ``role`` (or the generic substitute)."""
    c = data.col(role)
    if c:
        return c, []
    fb = data.fallback_x()
    if fb:
        note = f"no {ROLE_COLUMNS[role][0]} axis in this generic sweep: drawn against {fb} instead"
        return fb, [note]
    why = f"the sweep has no {ROLE_COLUMNS[role][0]} axis (needs at least two values)"
    if data.kind == "run":
        why = f"a single run has no {ROLE_COLUMNS[role][0]} axis"
    raise Skip(why)


def _technique_split(
    data: ReportData, df: pd.DataFrame, on: tuple[str, ...]
) -> tuple[pd.DataFrame, pd.DataFrame, list[str]]:
    """(runs with the technique, baseline runs without anticipation, notes)."""
    tc = data.col("technique")
    if not tc:
        return df, df.iloc[0:0], []
    treat = df[df[tc].isin(on)]
    base = df[df[tc] == "none"]
    if treat.empty:
        treat = df[df[tc] != "none"]
    return treat, base, [f"{tc} in {sorted(set(treat[tc]))}; baseline: {len(base)} runs with none"]


def _keep(
    df: pd.DataFrame, col: str | None, values: tuple[str, ...], notes: list[str]
) -> pd.DataFrame:
    """Restrict ``col`` to ``values`` where any is present."""
    if not col or col not in df.columns:
        return df
    present = [v for v in values if v in set(df[col].astype(str).str.lower())]
    if not present or set(df[col].astype(str).str.lower()) <= set(present):
        return df
    notes.append(f"{col} restricted to {', '.join(present)} (as in the paper)")
    return df[df[col].astype(str).str.lower().isin(present)]


def _hue(
    data: ReportData, df: pd.DataFrame, x: str, first: tuple[str | None, ...] = ()
) -> list[str]:
    cols = [c for c in data.other_axes(x) if c in df.columns and df[c].astype(str).nunique() > 1]
    lead = [c for c in first if c and c in cols]
    return lead + [c for c in cols if c not in lead]


def _with_zero(treat: pd.DataFrame, base: pd.DataFrame, x: str, hue: list[str]) -> pd.DataFrame:
    """Add the baseline runs at x = 0 to every series that has no x = 0 point."""
    if base.empty or not pd.api.types.is_numeric_dtype(treat[x]):
        return treat
    parts = [treat]
    for key, grp in treat.groupby(hue, dropna=False) if hue else [((), treat)]:
        if (pd.to_numeric(grp[x], errors="coerce") == 0).any():
            continue
        add = base.copy()
        add[x] = 0.0
        for c, v in zip(hue, key if isinstance(key, tuple) else (key,), strict=False):
            add[c] = v
        parts.append(add)
    return pd.concat(parts, ignore_index=True)


def _style(hue: list[str], values: tuple) -> dict[str, Any]:
    style: dict[str, Any] = {"linestyle": "-"}
    for c, v in zip(hue, values, strict=False):
        if c == "anticipation.rate":
            style["linestyle"] = ":" if str(v).lower().startswith("rej") else "-"
        if c in ("variant", "anticipation.technique") and str(v).lower() in ("baseline", "none"):
            style["color"] = "black"  # the paper draws the baseline in black
    return style


def _heading(fig: Any, title: str, notes: list[str]) -> None:
    """Write on the figure itself what it shows and, below, what stands in for what
    (substitute axes, a missing baseline, too few zones)."""
    import textwrap

    width = int(fig.get_figwidth() * 15)
    lines = [textwrap.fill(title, width)] + [textwrap.fill("NOTE: " + n, width) for n in notes]
    fig.suptitle("\n".join(lines), fontsize=8 if notes else 9)



def zone_warning(zones: Any) -> str:
    """A warning (logged too) when a zone map has fewer than :data:`MIN_ZONES` zones."""
    if zones.n_zones >= MIN_ZONES:
        return ""
    msg = (f"only {zones.n_zones} zone(s) at t_M = {zones.t_max:g} s on this network: a zone "
           "map says little (use a smaller --t-max)")
    log.warning(msg)
    return msg


def _stand_ins(notes: list[str], zones: Any = None) -> list[str]:
    """The notes that say what stands in for what (drawn on the figure); a zone warning is
    also added to ``notes``."""
    out = [n for n in notes if n.startswith(("generic sweep", "no comparison"))]
    warn = zone_warning(zones) if zones is not None else ""
    if warn:
        notes.append("WARNING: " + warn)  # in index.md too
        out.append(warn)
    return out


def _kpi_lines(
    data: ReportData,
    df: pd.DataFrame,
    x: str,
    hue: list[str],
    metrics: list[str],
    out: Path,
    label: str,
    *,
    baseline: pd.DataFrame | None = None,
    suptitle: str = "",
    caption: list[str] | None = None,
) -> Path:
    fig, axes = _figure(len(metrics), height=3.6 + 0.3 * len(caption or []))
    numeric = pd.api.types.is_numeric_dtype(df[x])
    cats = sorted(df[x].astype(str).unique()) if not numeric else []
    for ax, metric in zip(axes, metrics, strict=False):
        name, factor = KPI[metric]
        agg = aggregate(df, [x, *hue], metric, factor)
        groups = agg.groupby(hue, dropna=False, sort=True) if hue else [((), agg)]
        for group_key, group in groups:
            key = group_key if isinstance(group_key, tuple) else (group_key,)
            g = group.sort_values(x)
            xs = g[x].to_numpy(float) if numeric else np.array([cats.index(str(v)) for v in g[x]])
            (line,) = ax.plot(
                xs, g["mean"], marker="o", ms=4,
                label=series_label(hue, key) if hue else "all runs",
                **_style(hue, key),
            )
            if (g["count"] > 1).any():
                ax.fill_between(
                    xs,
                    g["mean"] - g["std"],
                    g["mean"] + g["std"],
                    color=line.get_color(),
                    alpha=0.15,
                    linewidth=0,
                )
        if baseline is not None and not baseline.empty:
            b = pd.to_numeric(baseline[metric], errors="coerce").mean() * factor
            ax.axhline(b, color="black", linewidth=1.5, label="baseline (no anticipation)")
        if not numeric:
            ax.set_xticks(
                range(len(cats)),
                [label_value(x, c) for c in cats],
                rotation=30,
                ha="right",
                fontsize=8,
            )
        ax.set_xlabel(axis_label(x))
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    # one legend for every panel, below them (the series are the same in each panel)
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 4),
                   fontsize=7, title="shaded: ± 1 std over seeds" if (df.groupby([x, *hue],
                   dropna=False).size() > 1).any() else None, title_fontsize=7)
    _heading(fig, f"{label}: {suptitle}" if suptitle else label, list(caption or []))
    return _save(fig, out, label, data.options)


@dataclass(frozen=True)
class LineFigure:
    """Spec of one KPI-vs-parameter figure (the paper's line plots).

    Attributes
    ----------
    label, title
        The paper's label and what the figure shows.
    x
        Role of the x axis: ``theta``, ``gamma`` or ``day``.
    metrics
        KPI columns, one panel each (see :data:`KPI`).
    techniques
        Runs of these ``anticipation.technique`` values are drawn (the rest is the baseline).
    keep
        ``(role, values)``: restrict that column to the values where present (paper's choices).
    first
        Roles whose columns lead the series (hue) order.
    baseline
        ``"zero"``: baseline runs added at x = 0 (Θ = 0 is the baseline); ``"line"``: a black
        horizontal baseline line; ``""``: none (the methods are the series).
    """

    label: str
    title: str
    x: str
    metrics: tuple[str, ...]
    techniques: tuple[str, ...] = ()
    keep: tuple[tuple[str, tuple[str, ...]], ...] = ()
    first: tuple[str, ...] = ()
    baseline: str = ""


THREE = ("users_cost", "rejection_rate", "vht_h")
WAIT_DETOUR = ("mean_wait_s", "mean_detour_s")
REWARDS = ("rewards", "both")
LINE_FIGURES: tuple[LineFigure, ...] = (
    LineFigure("Img:IdleVSFinal", "Users' cost, rejection % and VHT vs Θ: last (LN) vs idle "
               "node (IN), basic rate Gen_B", "theta", THREE, REWARDS,
               (("rate", ("gen_b",)),), ("node",), "zero"),
    LineFigure("Img:7methods", "Users' cost, rejection % and VHT vs Θ for each rate "
               "(solid: generation, dotted: rejection rates)", "theta", THREE, REWARDS,
               (("node", ("ln",)),), ("rate",), "zero"),
    LineFigure("Img:TWDetour", "Average waiting time and detour vs Θ (Gen_B and Rej_PF)",
               "theta", WAIT_DETOUR, REWARDS, (("node", ("ln",)), ("rate", PAPER_RATES)),
               ("rate",), "zero"),
    LineFigure("Img:ResultsArtificial1", "Rejection % and VHT vs Γ with artificial requests, "
               "per generation rate (baseline in black)", "gamma", ("rejection_rate", "vht_h"),
               ("artificial",), (), ("rate",), "line"),
    LineFigure("Img:ResultsArtificial2", "Average waiting time and detour vs Γ with artificial "
               "requests, per generation rate (baseline in black)", "gamma", WAIT_DETOUR,
               ("artificial",), (), ("rate",), "line"),
    LineFigure("Img:RejVHT10Days", "Rejection % and VHT per day for each method", "day",
               ("rejection_rate", "vht_h"), (), (), ("variant", "technique")),
    LineFigure("Img:TWDet10Days", "Average waiting time and detour per day for each method",
               "day", WAIT_DETOUR, (), (), ("variant", "technique")),
)


def _baseline_runs(data: ReportData, base: pd.DataFrame) -> tuple[pd.DataFrame, str]:
    """Runs without anticipation, else rewards runs at Θ = 0 (identical by construction)."""
    if not base.empty:
        return base, f"baseline: {len(base)} runs with technique = none"
    tc, th = data.column("technique"), data.column("theta")
    df = data.table
    if th and th in df.columns:
        zero = df[pd.to_numeric(df[th], errors="coerce") == 0]
        if tc:
            zero = zero[zero[tc].isin(REWARDS)]
        if not zero.empty:
            return zero, f"baseline: {len(zero)} rewards runs at Θ = 0 (the baseline exactly)"
    return base, ""


def _day_axis(data: ReportData, res: FigureResult, caption: list[str]) -> str:
    x = data.col("day")
    if x:
        return x
    fb = data.seed_col if not data.options.strict and not data.anticipation_sweep else None
    if fb is None:
        why = (
            "a single run has no day axis"
            if data.kind == "run"
            else "the sweep has no day axis (day, build.window_start or requests.file)"
        )
        raise Skip(why)
    note = f"no day axis in this sweep: the seeds ({fb}) stand for the paper's days"
    res.notes.append(note)
    caption.append("Substitute axis: " + note)
    return fb


def line_figure(spec: LineFigure, data: ReportData, out: Path) -> FigureResult:
    """Draw one :class:`LineFigure` (what stands in for what is written on the figure)."""
    res = FigureResult(spec.label, spec.title)
    caption: list[str] = []
    if spec.x == "day":
        x = _day_axis(data, res, caption)
        df = data.table.copy()
        hue = _hue(data, df, x, tuple(data.col(r) for r in spec.first))
        if x == data.seed_col:
            hue = [c for c in hue if c != x]
        df[x] = df[x].astype(str)
        res.notes.append(f"x = {x}; methods = {', '.join(hue) or 'all runs'}; {len(df)} runs")
        res.file = _kpi_lines(data, df, x, hue, list(spec.metrics), out, spec.label,
                              suptitle=spec.title, caption=caption)
        return res
    x, res.notes = _x_column(data, spec.x)
    caption += [f"Substitute axis: {n}" for n in res.notes]
    treat, base, notes = _technique_split(data, data.table, spec.techniques)
    res.notes += notes
    for role, values in spec.keep:
        treat = _keep(treat, data.col(role), values, res.notes)
    hue = _hue(data, treat, x, tuple(data.col(r) for r in spec.first))
    line = None
    if x == data.col(spec.x):
        for role in spec.first:
            if not data.col(role):
                res.notes.append(f"no anticipation.{role} axis: one {role} only")
        if spec.baseline == "zero":
            treat = _with_zero(treat, base, x, hue)
        elif spec.baseline == "line":
            line, why = _baseline_runs(data, base)
            if line.empty:
                msg = ("NO BASELINE: no run without anticipation in this sweep (add "
                       "technique=none to the grid); the paper draws it in black")
                res.notes.append(msg)
                caption.append(msg)
            else:
                res.notes.append(why)
    res.notes.append(f"x = {x}; series = {', '.join(hue) or 'all runs'}; {len(treat)} runs")
    res.file = _kpi_lines(data, treat, x, hue, list(spec.metrics), out, spec.label,
                          baseline=line, suptitle=spec.title, caption=caption)
    return res


def _line(spec: LineFigure) -> Callable[[ReportData, Path], FigureResult]:
    def fn(data: ReportData, out: Path) -> FigureResult:
        return line_figure(spec, data, out)

    fn.__doc__ = f"``{spec.label}``: {spec.title}."
    fn.__name__ = "fig_" + spec.label.split(":")[-1]
    return fn


# ---------------------------------------------------------------------- baseline vs methods
@dataclass
class Group:
    """Runs standing for one method (or the baseline)."""

    label: str
    rows: pd.DataFrame


def _baseline_mask(data: ReportData, notes: list[str]) -> pd.Series | None:
    """Which runs are the baseline (a variant without anticipation, technique none, Θ = 0,
    Γ = 0, or the first value of a generic axis); the choice is noted."""
    df = data.table
    vc, tc, th, ga = (
        data.col("variant"),
        data.col("technique"),
        data.col("theta"),
        data.col("gamma"),
    )
    tech_all = data.column("technique")
    base_mask = None
    if vc:
        names = list(dict.fromkeys(df[vc].astype(str)))
        pick = None
        if tech_all:
            for n in names:
                if (df.loc[df[vc].astype(str) == n, tech_all] == "none").all():
                    pick = n
                    break
        if pick is None:
            pick = next(
                (n for n in names if n.lower() in ("baseline", "none", "no_anticipation")), names[0]
            )
        base_mask = df[vc].astype(str) == pick
        notes.append(f"baseline: variant {pick}")
    elif tc and (df[tc] == "none").any():
        base_mask = df[tc] == "none"
        notes.append("baseline: technique = none")
    elif th and (df[th] == 0).any():
        base_mask = df[th] == 0
        notes.append("baseline: Θ = 0")
    elif ga and (df[ga] == 0).any():
        base_mask = df[ga] == 0
        notes.append("baseline: Γ = 0")
    elif not data.anticipation_sweep and not data.options.strict and data.other_axes():
        a = data.other_axes()[0]
        first = min(df[a].unique())
        base_mask = df[a] == first
        notes.append(
            f"generic sweep: baseline = {label_value(a, first)}, methods = the other values of {a}"
        )
    return base_mask


def comparison(data: ReportData) -> tuple[Group, list[Group], list[str]]:
    """The baseline runs and up to :data:`MAX_METHODS` method groups (see module docstring).

    Raises
    ------
    Skip
        If there is no baseline or no method to compare with it.
    """
    df = data.table
    notes: list[str] = []
    th, ga = data.col("theta"), data.col("gamma")
    base_mask = _baseline_mask(data, notes)
    if base_mask is None:
        raise Skip(
            "no baseline runs (variant/technique none, Θ = 0 or Γ = 0)"
            if data.kind == "sweep"
            else "a single run has nothing to compare with"
        )
    base = Group("baseline", df[base_mask])
    rest = df[~base_mask]
    if rest.empty:
        raise Skip("no runs besides the baseline")
    params = [c for c in (th, ga) if c]
    method_cols = data.other_axes(*params, data.col("day"))
    rest = _keep(rest, data.col("node"), ("ln",), notes)
    rest = _keep(rest, data.col("rate"), PAPER_RATES, notes)
    groups: list[tuple[float, Group]] = []
    by_method = rest.groupby(method_cols, dropna=False) if method_cols else [((), rest)]
    for group_key, group in by_method:
        key = group_key if isinstance(group_key, tuple) else (group_key,)
        g = group
        label = series_label(method_cols, key) if method_cols else "method"
        if params:
            score = g.groupby(params, dropna=False)["rejection_rate"].mean()
            best = score.idxmin()
            best = best if isinstance(best, tuple) else (best,)
            sel = np.ones(len(g), dtype=bool)
            for c, v in zip(params, best, strict=False):
                sel &= (g[c] == v).to_numpy()
            g = g[sel]
            label = (label + ", " if method_cols else "") + ", ".join(
                label_value(c, v) for c, v in zip(params, best, strict=False)
            )
        groups.append((float(pd.to_numeric(g["rejection_rate"]).mean()), Group(label, g)))
    groups.sort(key=lambda t: t[0])
    if len(groups) > MAX_METHODS:
        notes.append(f"{len(groups)} methods: the {MAX_METHODS} with the fewest rejections shown")
    methods = [g for _, g in groups[:MAX_METHODS]]
    notes.append(
        "methods: "
        + "; ".join(f"{m.label} ({len(m.rows)} runs)" for m in methods)
        + f"; baseline {len(base.rows)} runs"
    )
    return base, methods, notes


def fig_rej_in_time(data: ReportData, out: Path) -> FigureResult:
    """``fig:RejInTime``: accumulated rejections of the baseline minus those of each method."""
    res = FigureResult(
        "fig:RejInTime",
        "Difference in accumulated rejections (baseline − method) over the epochs",
    )
    base, methods, res.notes = comparison(data)

    def curve(rows: pd.DataFrame) -> pd.Series:
        cols = [
            data.epochs(d).set_index("epoch")["rejected_cum"].astype(float) for d in rows["run_dir"]
        ]
        return pd.concat(cols, axis=1).sort_index().ffill().mean(axis=1)

    b = curve(base.rows)
    fig, axes = _figure(1, 6.0, 3.8)
    ax = axes[0]
    for k, m in enumerate(methods):
        c = curve(m.rows)
        idx = b.index.union(c.index)
        diff = b.reindex(idx).ffill() - c.reindex(idx).ffill()
        ax.plot(idx, diff, linestyle="-" if k % 2 == 0 else ":", linewidth=1.8, label=m.label)
    ax.axhline(0, color="0.5", linewidth=0.8)
    ax.set_xlabel("iteration (epoch)")
    ax.set_ylabel("rejections saved (baseline − method)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    _heading(fig, f"{res.label}: {res.title}", _stand_ins(res.notes))
    res.file = _save(fig, out, res.label, data.options)
    return res


def _same_network(data: ReportData, rows: pd.DataFrame):
    nets = {id(data.network(d)): data.network(d) for d in rows["run_dir"]}
    if len(nets) > 1:
        raise Skip("the runs do not share one network")
    return next(iter(nets.values()))


def _spatial_panels(data: ReportData, n: int):
    return _figure(n, 4.2, 4.2)


@dataclass(frozen=True)
class ZoneDifference:
    """Spec of a "method − baseline per zone" map (one panel per method, red/blue scale).

    Attributes
    ----------
    label, title
        The paper's label and what the figure shows.
    value
        ``value(data, net, zones, first_run, group)``: the group's per-zone value (mean over
        its runs); the figure draws each method's value minus the baseline's.
    colorbar
        Colour bar label.
    normalise
        ``True``: draw Δ / max|Δ| on [-1, 1]; ``False``: Δ itself on [-max|Δ|, max|Δ|].
    note
        ``note(data, zones, first_run, max|Δ|)``: the figure's note (zones, scale).
    """

    label: str
    title: str
    value: Callable[[ReportData, Any, Any, str, Group], np.ndarray]
    colorbar: str
    normalise: bool
    note: Callable[[ReportData, Any, str, float], str]


def zone_difference(spec: ZoneDifference, data: ReportData, out: Path) -> FigureResult:
    """Draw one :class:`ZoneDifference` figure from the :func:`comparison` of the runs."""
    res = FigureResult(spec.label, spec.title)
    base, methods, res.notes = comparison(data)
    rows = pd.concat([base.rows] + [m.rows for m in methods])
    net = _same_network(data, rows)
    first = rows["run_dir"].iloc[0]
    zones = data.zones(first)
    b = spec.value(data, net, zones, first, base)
    diffs = [spec.value(data, net, zones, first, m) - b for m in methods]
    top = max([float(np.nanmax(np.abs(d))) for d in diffs if np.isfinite(d).any()] + [0.0]) or 1.0
    fig, axes = _spatial_panels(data, len(methods))
    sc = None
    for ax, m, d in zip(axes, methods, diffs, strict=False):
        vals, lim = (d / top, 1.0) if spec.normalise else (d, top)
        sc = spatial.draw_zone_values(ax, net, zones, vals, cmap="bwr", vmin=-lim, vmax=lim)
        ax.set_title(m.label, fontsize=9)
    fig.colorbar(sc, ax=axes, shrink=0.8, label=spec.colorbar)
    res.notes.append(spec.note(data, zones, first, top))
    _heading(fig, f"{res.label}: {res.title}", _stand_ins(res.notes, zones))
    res.file = _save(fig, out, res.label, data.options)
    return res


def _vehicles_at_end(data: ReportData, net: Any, zones: Any, first: str, g: Group) -> np.ndarray:
    t = data.horizon(first)
    return np.mean(
        [spatial.vehicle_shares(net, zones, data.positions(d), t)[1] for d in g.rows["run_dir"]],
        axis=0,
    )


def _rejection_pp(data: ReportData, net: Any, zones: Any, first: str, g: Group) -> np.ndarray:
    req = pd.concat([data.requests(d) for d in g.rows["run_dir"]], ignore_index=True)
    return spatial.zone_rejection_rate(net, zones, req) * 100.0


def _vehicles_note(data: ReportData, zones: Any, first: str, top: float) -> str:
    when = spatial.snapshot(data.positions(first), data.horizon(first))[0]
    return (f"{zones.n_zones} zones (t_M = {zones.t_max:g} s); vehicles at t = {when:g} s; "
            f"max |Δ| = {top:.2f} vehicles")


def _rejection_note(data: ReportData, zones: Any, first: str, top: float) -> str:
    return f"{zones.n_zones} zones (t_M = {zones.t_max:g} s); max |Δ| = {top:.1f} pp"


ZONE_DIFFERENCES: tuple[ZoneDifference, ...] = (
    ZoneDifference("Img:WhereVeh", "Difference in vehicles per zone at the end of the horizon "
                   "(red: more with the method, blue: fewer), normalised", _vehicles_at_end,
                   "Δ vehicles / max |Δ|", True, _vehicles_note),
    ZoneDifference("Img:WhereRej", "Difference in the rejection rate per origin zone (red: more "
                   "rejections with the method, blue: fewer), percentage points", _rejection_pp,
                   "Δ rejection rate (pp)", False, _rejection_note),
)


def _zone_fig(spec: ZoneDifference) -> Callable[[ReportData, Path], FigureResult]:
    def fn(data: ReportData, out: Path) -> FigureResult:
        return zone_difference(spec, data, out)

    fn.__doc__ = f"``{spec.label}``: {spec.title}."
    fn.__name__ = "img_" + spec.label.split(":")[-1]
    return fn


def img_mismatch(data: ReportData, out: Path) -> FigureResult:
    """``Img:Mismatch`` and ``tab:Mismatch``: M_z = |v_z − r_z| per zone, mean and median."""
    res = FigureResult(
        "Img:Mismatch",
        "Mismatch M_z = |v_z − r_z| per zone at the end of the "
        "horizon (brighter: higher), normalised",
    )
    try:
        base, methods, res.notes = comparison(data)
        groups = [base, *methods]
    except Skip as why:
        groups = [Group("this run" if data.kind == "run" else "all runs", data.table)]
        res.notes = [f"no comparison ({why}): one panel"]
    rows = pd.concat([g.rows for g in groups])
    net = _same_network(data, rows)
    first = rows["run_dir"].iloc[0]
    zones = data.zones(first)
    t = data.horizon(first)
    window = data.options.mismatch_window_s or 10.0 * data.delta(first)
    maps, table = [], []
    for g in groups:
        per_run = [
            spatial.mismatch(net, zones, data.positions(d), data.requests(d), t, window)[1]
            for d in g.rows["run_dir"]
        ]
        maps.append(np.mean(per_run, axis=0))
        table.append(
            {
                "method": g.label,
                "mean_Mz": float(np.mean([m.mean() for m in per_run])),
                "median_Mz": float(np.mean([np.median(m) for m in per_run])),
                "runs": len(per_run),
                "zones": zones.n_zones,
            }
        )
    top = max(float(m.max()) for m in maps) or 1.0
    fig, axes = _spatial_panels(data, len(groups))
    sc = None
    for ax, g, m in zip(axes, groups, maps, strict=False):
        sc = spatial.draw_zone_values(ax, net, zones, m / top, cmap="inferno", vmin=0, vmax=1)
        ax.set_title(g.label, fontsize=9)
        ax.set_facecolor("0.15")
    fig.colorbar(sc, ax=axes, shrink=0.8, label="M_z / max M_z")
    _heading(fig, f"{res.label}: {res.title}", _stand_ins(res.notes, zones))
    res.file = _save(fig, out, res.label, data.options)
    tab = pd.DataFrame(table)
    csv = out / "tab_Mismatch.csv"
    tab.to_csv(csv, index=False)
    md = ["| Method | Mean(M_z) | Median(M_z) | runs |", "|---|---|---|---|"]
    md += [
        f"| {r.method} | {r.mean_Mz:.4f} | {r.median_Mz:.4f} | {r.runs} |" for r in tab.itertuples()
    ]
    (out / "tab_Mismatch.md").write_text("\n".join(md) + "\n")
    res.extra = [csv, out / "tab_Mismatch.md"]
    res.table_md = "\n".join(md)
    res.notes.append(
        f"{zones.n_zones} zones (t_M = {zones.t_max:g} s); r_z over the requests of "
        f"the last {window:g} s before t = {t:g} s"
    )
    return res


def img_paper_walking(data: ReportData, out: Path) -> FigureResult:
    """``Img:PaperWalking``: per node rejection rate, mean wait and mean delay."""
    res = FigureResult(
        "Img:PaperWalking",
        "Per departure node: rejection rate, average waiting "
        "time and average delay (no anticipation)",
    )
    try:
        base, _, notes = comparison(data)
        rows = base.rows
        res.notes = [notes[0], f"{len(rows)} baseline runs pooled"]
    except Skip:
        rows = data.table
        res.notes = [f"{len(rows)} runs pooled"]
    net = _same_network(data, rows)
    req = pd.concat([data.requests(d) for d in rows["run_dir"]], ignore_index=True)
    nm = spatial.node_metrics(net, req)
    if nm.empty:
        raise Skip("no requests")
    fig, axes = _spatial_panels(data, 3)
    nodes = nm["node"].to_numpy()
    size = spatial.dot_size(net) * (0.6 + 1.4 * np.sqrt(nm["requests"] / nm["requests"].max()))
    for ax, col, cmap, lab in (
        (axes[0], "rejection_rate", "Reds", "rejection rate"),
        (axes[1], "mean_wait_s", "magma", "mean wait (s)"),
        (axes[2], "mean_delay_s", "magma", "mean delay (s)"),
    ):
        vals = nm[col].to_numpy(float) * (100.0 if col == "rejection_rate" else 1.0)
        sc = spatial.draw_node_values(
            ax,
            net,
            nodes,
            vals,
            cmap=cmap,
            sizes=size.to_numpy(),
            vmin=0.0 if col == "rejection_rate" else None,
        )
        fig.colorbar(sc, ax=ax, shrink=0.7, label=lab + (" (%)" if col == "rejection_rate" else ""))
        ax.set_title(lab, fontsize=9)
    res.notes.append(f"{len(nm)} departure nodes, {len(req)} requests")
    _heading(fig, f"{res.label}: {res.title}", _stand_ins(res.notes))
    res.file = _save(fig, out, res.label, data.options)
    return res


FIGURES: tuple[tuple[str, Callable[[ReportData, Path], FigureResult]], ...] = (
    *((spec.label, _line(spec)) for spec in LINE_FIGURES),
    ("fig:RejInTime", fig_rej_in_time),
    *((spec.label, _zone_fig(spec)) for spec in ZONE_DIFFERENCES),
    ("Img:Mismatch", img_mismatch),
    ("Img:PaperWalking", img_paper_walking),
)
"""Every figure of the report, in the paper's order: (label, function)."""


def build_figure(
    label: str, fn: Callable[[ReportData, Path], FigureResult], data: ReportData, out: Path
) -> FigureResult:
    """Run one figure function; a :class:`Skip` (or a missing per-run file) becomes a skip."""
    try:
        res = fn(data, out)
        log.debug("%s written: %s", label, res.file)
        return res
    except Skip as why:
        log.debug("%s skipped: %s", label, why)
        return FigureResult(label, (fn.__doc__ or "").split("\n")[0], skipped=str(why))
    except FileNotFoundError as exc:
        log.debug("%s skipped: %s", label, exc)
        return FigureResult(
            label, (fn.__doc__ or "").split("\n")[0], skipped=f"a run lacks a file it needs ({exc})"
        )
