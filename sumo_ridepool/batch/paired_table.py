"""Markdown table of a sweep: KPI means per setting and paired differences against a baseline.

    python benchmarks/paired_table.py SWEEP_DIR [SWEEP_DIR ...] \\
        --by anticipation.theta anticipation.rate --baseline anticipation.theta=0.0 \\
        --pair scenario.seed

Rows are the distinct values of the ``--by`` columns of ``SWEEP_DIR/sweep.parquet`` (or
``sweep.csv`` when there is no Parquet table, as in the stored sweeps of ``docs/sweeps/``;
done runs only). For every row and KPI it prints the mean over the paired units (``--pair``:
the seed, or the ``variant`` column for sweeps whose seeds are variants) and, for non-baseline
rows, the mean paired difference to the baseline run of the same unit (the baseline row is the
one matching ``--baseline`` in every other ``--by`` column, or the only baseline row) with a
95 % Student-t confidence interval. ``late pickups %`` is ``wait_violations / served``, ``late
delay %`` (``--kpis late_delay_share``) ``delay_violations / served``. ``--where COL=V1,V2``
keeps only some rows (several sweeps can be given: their tables are concatenated). ``--means
COL ...`` adds the mean of other numeric columns of the sweep table (e.g. ``reposition_moves``)
per row. ``--relative KPI [KPI ...]`` adds a second table: the paired relative change of each
KPI against the baseline, ``100 (x / x_base - 1)`` per unit, its mean with a 95 % t interval,
and the value of every unit. ``--marginal`` adds the marginal cost of the extra served
requests: Δ served, Δ VHT, ΔVHT/Δserved with its 95 % Fieller interval and the baseline's VHT
per served request (:func:`~.paired.marginal_stat`, as in a sweep's ``paired.md``).

The statistics are those of :mod:`sumo_ridepool.batch.paired` (:func:`~.paired.paired_stat`);
``python -m sumo_ridepool doc-tables`` (:mod:`sumo_ridepool.report.doc_tables`) writes these
tables into the docs from stored sweeps.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..parquet import read_frame
from .paired import marginal_stat, paired_stat

KPIS = {
    "rejection_rate": ("rejection %", 100.0),
    "late_share": ("late pickups %", 100.0),
    "mean_wait_s": ("mean wait s", 1.0),
    "mean_delay_s": ("mean delay s", 1.0),
    "vht_h": ("VHT h", 1.0),
    "late_delay_share": ("late delay %", 100.0),
    "served": ("served", 1.0),
}
#: The KPIs printed without ``--kpis``.
DEFAULT_KPIS = ["rejection_rate", "late_share", "mean_wait_s", "mean_delay_s", "vht_h"]


def _ci(d: np.ndarray) -> str:
    """``mean [low, high]`` of the paired differences ``d`` (t interval of :func:`paired_stat`)."""
    d = np.asarray(d, dtype=float)
    st = paired_stat(np.zeros_like(d).tolist(), d.tolist())
    if st.n == 0:
        return "–"
    if st.n < 2:
        return f"{st.mean:+.2f}"
    return f"{st.mean:+.2f} [{st.low:+.2f}, {st.high:+.2f}]"


def _same(a: object, b: str) -> bool:
    """``a == b`` as numbers where both are numbers (``0`` matches ``0.0``), else as text."""
    try:
        fa, fb = float(a), float(b)  # type: ignore[arg-type]
        return (math.isnan(fa) and math.isnan(fb)) or math.isclose(
            fa, fb, rel_tol=1e-9, abs_tol=1e-12
        )
    except (TypeError, ValueError):
        return str(a) == b


def _check_columns(df: pd.DataFrame, cols: Sequence[str], what: str) -> None:
    missing = [c for c in cols if c not in df.columns]
    if missing:
        msg = f"{what} {', '.join(map(repr, missing))} not a column of the sweep table"
        raise ValueError(msg)


def _prepare(df: pd.DataFrame, by: list[str], where: dict[str, list[str]] | None) -> pd.DataFrame:
    _check_columns(df, ["status", *by, *(where or {})], "column")
    df = df[df["status"] == "done"].copy()
    for col, values in (where or {}).items():
        df = df[df[col].map(lambda x, vs=values: any(_same(x, v) for v in vs))]
    if "wait_violations" in df and "served" in df:
        df["late_share"] = df["wait_violations"] / df["served"].where(df["served"] > 0)
    if "delay_violations" in df and "served" in df:
        df["late_delay_share"] = df["delay_violations"] / df["served"].where(df["served"] > 0)
    for c in by:  # (pandas 3 keeps NaN through astype(str): an unset setting prints as "–")
        df[c] = df[c].map(lambda x: "–" if pd.isna(x) else str(x)).astype(object)
    return df


def _paired(df: pd.DataFrame, by: list[str], baseline: dict[str, str]
            ) -> Iterator[tuple[tuple, pd.DataFrame, pd.DataFrame, bool]]:
    """``(key, group, baseline rows for it, is_baseline)`` for every ``--by`` group."""
    def is_base(row: pd.Series) -> bool:
        return all(_same(row[k], v) for k, v in baseline.items())

    base = df[df.apply(is_base, axis=1)] if len(df) else df
    for group_key, g in df.groupby(by, sort=True):
        key = group_key if isinstance(group_key, tuple) else (group_key,)
        row = dict(zip(by, key, strict=True))
        b = base
        for c in by:
            if c not in baseline and base[c].nunique() > 1:
                b = b[b[c] == row[c]]
        yield key, g, b, is_base(pd.Series(row))


def _matched(g: pd.DataFrame, b: pd.DataFrame, pair: str, cols: list[str]) -> pd.DataFrame:
    """The rows of ``g`` and of its baseline ``b`` side by side by unit (``COL``/``COL_base``)."""
    return g.set_index(pair)[cols].merge(b.set_index(pair)[cols], left_index=True,
                                         right_index=True, suffixes=("", "_base"))


def relative(
    df: pd.DataFrame,
    by: list[str],
    baseline: dict[str, str],
    pair: str,
    kpi: str | Sequence[str],
    where: dict[str, list[str]] | None = None,
) -> str:
    """Markdown table of the paired relative change of each of ``kpi`` (module docstring)."""
    kpis = [kpi] if isinstance(kpi, str) else list(kpi)
    names = [KPIS[k][0] for k in kpis]
    df = _prepare(df, by, where)
    _check_columns(df, [pair, *kpis], "column")
    head = [*by]
    for name in names:
        head += [f"relative change of {name}, % (95 % CI)", f"per {pair}"]
    lines = ["| " + " | ".join([*head, "n"]) + " |", "|" + "---|" * (len(head) + 1)]
    for key, g, b, base in _paired(df, by, baseline):
        if base:
            continue
        m = _matched(g, b, pair, kpis)
        cells, n = list(key), 0
        for k in kpis:
            r = (m[k] / m[f"{k}_base"] - 1.0) * 100.0
            cells += [_ci(r.to_numpy(float)), ", ".join(f"{u}: {v:+.1f}" for u, v in r.items())]
            n = max(n, int(np.isfinite(r).sum()))
        lines.append("| " + " | ".join(cells) + f" | {n} |")
    return "\n".join(lines)


def marginal(
    df: pd.DataFrame,
    by: list[str],
    baseline: dict[str, str],
    pair: str,
    where: dict[str, list[str]] | None = None,
) -> str:
    """Markdown table of ΔVHT/Δserved per group (see the module docstring)."""
    df = _prepare(df, by, where)
    cols = ["vht_h", "served"]
    _check_columns(df, [pair, *cols], "column")
    lines = ["| " + " | ".join(by) + " | Δ served (95 % CI) | Δ VHT h (95 % CI) | ΔVHT/Δserved h "
             "[95 % Fieller CI] | baseline VHT per served h | marginal / average | n |",
             "|" + "---|" * (len(by) + 6)]
    for key, g, b, base in _paired(df, by, baseline):
        if base:
            continue
        m = _matched(g, b, pair, cols)
        st = marginal_stat(m["vht_h_base"], m["served_base"], m["vht_h"], m["served"])
        ci = f"[{st.low:.3f}, {st.high:.3f}]" if st.bounded else "[–]"
        share = st.ratio / st.base_avg * 100 if st.base_avg > 0 else float("nan")
        lines.append("| " + " | ".join(key)
                     + f" | {_ci((m['served'] - m['served_base']).to_numpy(float))}"
                     f" | {_ci((m['vht_h'] - m['vht_h_base']).to_numpy(float))}"
                     f" | {st.ratio:.3f} {ci} | {st.base_avg:.3f} | {share:.0f} % | {st.n} |")
    return "\n".join(lines)


def table(
    df: pd.DataFrame,
    by: list[str],
    baseline: dict[str, str],
    pair: str,
    kpis: list[str],
    where: dict[str, list[str]] | None = None,
    *,
    means: Sequence[str] = (),
) -> str:
    """The markdown table (see the module docstring); ``means``: extra columns averaged."""
    df = _prepare(df, by, where)
    _check_columns(df, [pair, *kpis, *means], "column")
    head = (by + [f"{KPIS[k][0]}" for k in kpis] + [f"Δ {KPIS[k][0]} (95 % CI)" for k in kpis]
            + [f"{c} (mean)" for c in means])
    lines = ["| " + " | ".join(head) + " | n |", "|" + "---|" * (len(head) + 1)]
    for key, g, b, base in _paired(df, by, baseline):
        cells = [f"{g[k].mean() * KPIS[k][1]:.2f}" for k in kpis]
        if base:
            cells += ["(baseline)"] * len(kpis)
        else:
            m = _matched(g, b, pair, kpis)
            cells += [_ci((m[k] - m[f"{k}_base"]).to_numpy(float) * KPIS[k][1]) for k in kpis]
        cells += [f"{pd.to_numeric(g[c], errors='coerce').mean():.1f}" for c in means]
        lines.append("| " + " | ".join(list(key) + cells) + f" | {len(g)} |")
    return "\n".join(lines)


def read_sweeps(dirs: Sequence[Path]) -> pd.DataFrame:
    """The concatenated sweep tables of ``dirs`` (``sweep.parquet``, else ``sweep.csv``).

    Raises
    ------
    FileNotFoundError
        If a directory has neither table.
    """
    frames = []
    for d in map(Path, dirs):
        if (d / "sweep.parquet").is_file():
            frames.append(read_frame(d / "sweep.parquet"))
        elif (d / "sweep.csv").is_file():
            frames.append(pd.read_csv(d / "sweep.csv", low_memory=False))
        else:
            msg = f"{d}: no sweep.parquet or sweep.csv (not a sweep directory)"
            raise FileNotFoundError(msg)
    return pd.concat(frames, ignore_index=True)


def add_table_arguments(p: argparse.ArgumentParser) -> None:
    """The options of the table (everything but the sweep directories)."""
    p.add_argument("--by", nargs="+", required=True)
    p.add_argument("--baseline", nargs="+", required=True, metavar="COL=VALUE")
    p.add_argument("--pair", default="scenario.seed")
    p.add_argument("--where", action="append", default=[], metavar="COL=V1,V2",
                   help="keep only rows whose COL is one of the values")
    p.add_argument("--kpis", nargs="+", default=DEFAULT_KPIS, choices=list(KPIS))
    p.add_argument("--means", nargs="+", default=[], metavar="COL",
                   help="also print the mean of these numeric columns per row")
    p.add_argument("--relative", nargs="+", choices=list(KPIS), default=None, metavar="KPI",
                   help="also print the paired relative change of these KPIs")
    p.add_argument("--marginal", action="store_true",
                   help="also print ΔVHT/Δserved with its Fieller interval")


def render(df: pd.DataFrame, a: argparse.Namespace) -> str:
    """The table(s) of the parsed options ``a`` for the sweep table ``df``.

    Raises
    ------
    ValueError
        On a ``--baseline`` / ``--where`` item without ``=`` or a column the table lacks.
    """
    for item in [*a.baseline, *a.where]:
        if "=" not in item:
            msg = f"{item!r} must be COLUMN=VALUE"
            raise ValueError(msg)
    baseline = dict(x.split("=", 1) for x in a.baseline)
    where = {w.split("=", 1)[0]: w.split("=", 1)[1].split(",") for w in a.where}
    out = table(df, a.by, baseline, a.pair, a.kpis, where, means=a.means)
    if a.relative:
        out += "\n\n" + relative(df, a.by, baseline, a.pair, a.relative, where)
    if getattr(a, "marginal", False):
        out += "\n\n" + marginal(df, a.by, baseline, a.pair, where)
    return out


def main(argv: list[str] | None = None) -> int:
    """Print the table of the sweep directories named on the command line."""
    p = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    p.add_argument("sweep", type=Path, nargs="+", help="sweep directories (tables concatenated)")
    add_table_arguments(p)
    a = p.parse_args(argv)
    try:
        df = read_sweeps(a.sweep)
    except FileNotFoundError as exc:
        print(f"FAILED: {exc}: no table", file=sys.stderr)
        return 1
    if "status" in df and not (df["status"] == "done").any():  # every run failed: no figure
        print(f"FAILED: no finished run in {', '.join(map(str, a.sweep))}: no table",
              file=sys.stderr)
        return 1
    print(render(df, a))
    return 0
