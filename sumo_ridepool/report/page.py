"""The report's summary page (``index.md``): every figure, skipped ones with the reason,
the mismatch table and a KPI table of the runs."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from .data import ReportData, aggregate, axis_label, label_value
from .figures import FigureResult

KPI_COLUMNS = (
    ("requests", "requests", 1.0, "{:.0f}"),
    ("rejection_rate", "rejected %", 100.0, "{:.1f}"),
    ("users_cost", "users' cost $", 1.0, "{:.3f}"),
    ("vht_h", "VHT h", 1.0, "{:.2f}"),
    ("mean_wait_s", "wait s", 1.0, "{:.1f}"),
    ("mean_detour_s", "detour s", 1.0, "{:.1f}"),
)


def kpi_table(data: ReportData, max_rows: int = 200) -> str:
    """Markdown table of the main KPIs per grid point (mean over seeds)."""
    keys = data.other_axes()
    df = data.table
    header = [axis_label(k) for k in keys] + [c[1] for c in KPI_COLUMNS] + ["runs"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    base = aggregate(df, keys, "rejection_rate") if keys else None
    groups = df.groupby(keys, dropna=False, sort=True) if keys else [((), df)]
    for n, (group_key, g) in enumerate(groups):
        if n >= max_rows:
            lines.append(f"| … {len(base) - max_rows if base is not None else 0} more |")
            break
        key = group_key if isinstance(group_key, tuple) else (group_key,)
        cells = [label_value(k, v).split("=", 1)[-1] for k, v in zip(keys, key, strict=False)]
        for col, _, factor, fmt in KPI_COLUMNS:
            v = pd.to_numeric(g[col], errors="coerce").mean() * factor if col in g else float("nan")
            cells.append(fmt.format(v) if pd.notna(v) else "–")
        cells.append(str(len(g)))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_index(data: ReportData, results: list[FigureResult], out: Path) -> Path:
    """Write ``index.md`` listing every figure (or why it was skipped)."""
    written = [r for r in results if r.file is not None]
    lines = [
        f"# Report: {data.root.name}",
        "",
        f"Source: {data.kind} `{data.root}` — {len(data.table)} finished runs"
        + (f" of {data.n_rows} ({data.n_failed} failed)" if data.kind == "sweep" else ""),
        "",
        f"Axes: {', '.join(f'`{a}`' for a in data.axes) or 'none'}"
        + (
            ""
            if data.anticipation_sweep or not data.axes
            else " (generic sweep: missing paper axes are substituted where possible)"
        ),
        "",
        f"Figures: {len(written)} written, {len(results) - len(written)} skipped.",
        "",
        "| figure | file | built from / why skipped |",
        "|---|---|---|",
    ]
    for r in results:
        cell = "; ".join(r.notes) if r.file is not None else f"**skipped**: {r.skipped}"
        link = f"[{r.file.name}]({r.file.name})" if r.file is not None else "–"
        lines.append(f"| `{r.label}` | {link} | {cell.replace('|', '/')} |")
    lines += ["", "## Runs (mean over seeds)", "", kpi_table(data), ""]
    for r in results:
        lines += [f"## {r.label}", "", r.title, ""]
        if r.file is None:
            lines += [f"*Skipped: {r.skipped}*", ""]
            continue
        lines += [f"![{r.label}]({r.file.name})", ""]
        lines += [f"- {n}" for n in r.notes] + [""]
        if r.table_md:
            lines += ["### tab:Mismatch", "", r.table_md, ""]
    path = out / "index.md"
    path.write_text("\n".join(lines))
    return path
