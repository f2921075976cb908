"""Markdown table of a sweep: KPI means per setting and paired differences against a baseline.

    python benchmarks/paired_table.py SWEEP_DIR [SWEEP_DIR ...] --by anticipation.theta anticipation.rate \\
        --baseline anticipation.theta=0.0 --pair scenario.seed

Rows are the distinct values of the ``--by`` columns of ``SWEEP_DIR/sweep.parquet`` (done runs
only). For every row and KPI it prints the mean over the paired units (``--pair``: the seed,
or the ``variant`` column for sweeps whose seeds are variants) and, for non-baseline rows,
the mean paired difference to the baseline run of the same unit (the baseline row is the one
matching ``--baseline`` in every other ``--by`` column, or the only baseline row) with a 95 %
Student-t confidence interval. ``late pickups %`` is ``wait_violations / served``, ``late
delay %`` (``--kpis late_delay_share``) ``delay_violations / served``. ``--where COL=V1,V2``
keeps only some rows (several sweeps can be given: their tables are concatenated; a directory
without ``sweep.parquet`` is read from its ``sweep.csv``, as stored under ``docs/sweeps/``).
``--relative KPI [KPI ...]`` adds a table per KPI: the paired relative change of that KPI
against the baseline, ``100 (x / x_base - 1)`` per unit, its mean with a 95 % t interval, and
the value of every unit. ``--marginal`` adds the marginal cost of the extra served requests:
Δ served, Δ VHT, ΔVHT/Δserved with its 95 % Fieller interval and the baseline's VHT per served
request (:func:`sumo_ridepool.batch.paired.marginal_stat`, as in a sweep's ``paired.md``).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

KPIS = {
    "rejection_rate": ("rejection %", 100.0),
    "late_share": ("late pickups %", 100.0),
    "mean_wait_s": ("mean wait s", 1.0),
    "mean_delay_s": ("mean delay s", 1.0),
    "vht_h": ("VHT h", 1.0),
    "late_delay_share": ("late delay %", 100.0),
}
#: The KPIs printed without ``--kpis``.
DEFAULT_KPIS = ["rejection_rate", "late_share", "mean_wait_s", "mean_delay_s", "vht_h"]


def _ci(d: np.ndarray) -> str:
    d = d[np.isfinite(d)]
    if len(d) == 0:
        return "–"
    m = float(d.mean())
    if len(d) < 2:
        return f"{m:+.2f}"
    half = float(stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / math.sqrt(len(d)))
    return f"{m:+.2f} [{m - half:+.2f}, {m + half:+.2f}]"


def _same(a: object, b: str) -> bool:
    """``a == b`` as numbers where both are numbers (``0`` matches ``0.0``), else as text."""
    try:
        fa, fb = float(a), float(b)
        return (math.isnan(fa) and math.isnan(fb)) or math.isclose(
            fa, fb, rel_tol=1e-9, abs_tol=1e-12
        )
    except (TypeError, ValueError):
        return str(a) == b


def _prepare(df: pd.DataFrame, by: list[str], where: dict[str, list[str]] | None) -> pd.DataFrame:
    df = df[df["status"] == "done"].copy()
    for col, values in (where or {}).items():
        df = df[df[col].map(lambda x, vs=values: any(_same(x, v) for v in vs))]
    df["late_share"] = df["wait_violations"] / df["served"].where(df["served"] > 0)
    if "delay_violations" in df:
        df["late_delay_share"] = df["delay_violations"] / df["served"].where(df["served"] > 0)
    for c in by:  # (pandas 3 keeps NaN through astype(str): an unset setting prints as "–")
        df[c] = df[c].map(lambda x: "–" if pd.isna(x) else str(x)).astype(object)
    return df


def _paired(df: pd.DataFrame, by: list[str], baseline: dict[str, str]):
    """``(key, group, baseline rows for it, is_baseline)`` for every ``--by`` group."""
    def is_base(row: pd.Series) -> bool:
        return all(_same(row[k], v) for k, v in baseline.items())

    base = df[df.apply(is_base, axis=1)]
    for key, g in df.groupby(by, sort=True):
        key = key if isinstance(key, tuple) else (key,)
        row = dict(zip(by, key))
        b = base
        for c in by:
            if c not in baseline and base[c].nunique() > 1:
                b = b[b[c] == row[c]]
        yield key, g, b, is_base(pd.Series(row))


def relative(
    df: pd.DataFrame,
    by: list[str],
    baseline: dict[str, str],
    pair: str,
    kpi: str,
    where: dict[str, list[str]] | None = None,
) -> str:
    """Markdown table of the paired relative change of ``kpi`` (see the module docstring)."""
    df = _prepare(df, by, where)
    name = KPIS[kpi][0]
    lines = ["| " + " | ".join(by) + f" | relative change of {name}, % (95 % CI) | per "
             f"{pair} | n |", "|" + "---|" * (len(by) + 3)]
    for key, g, b, base in _paired(df, by, baseline):
        if base:
            continue
        m = g.set_index(pair)[[kpi]].merge(b.set_index(pair)[[kpi]], left_index=True,
                                           right_index=True, suffixes=("", "_base"))
        r = (m[kpi] / m[f"{kpi}_base"] - 1.0) * 100.0
        each = ", ".join(f"{u}: {v:+.1f}" for u, v in r.items())
        lines.append("| " + " | ".join(key) + f" | {_ci(r.to_numpy(float))} | {each} | "
                     f"{int(np.isfinite(r).sum())} |")
    return "\n".join(lines)


def marginal(
    df: pd.DataFrame,
    by: list[str],
    baseline: dict[str, str],
    pair: str,
    where: dict[str, list[str]] | None = None,
) -> str:
    """Markdown table of ΔVHT/Δserved per group (see the module docstring)."""
    from sumo_ridepool.batch.paired import marginal_stat

    df = _prepare(df, by, where)
    lines = ["| " + " | ".join(by) + " | Δ served (95 % CI) | Δ VHT h (95 % CI) | ΔVHT/Δserved h "
             "[95 % Fieller CI] | baseline VHT per served h | marginal / average | n |",
             "|" + "---|" * (len(by) + 6)]
    cols = ["vht_h", "served"]
    for key, g, b, base in _paired(df, by, baseline):
        if base:
            continue
        m = g.set_index(pair)[cols].merge(b.set_index(pair)[cols], left_index=True,
                                          right_index=True, suffixes=("", "_base"))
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
) -> str:
    """The markdown table (see the module docstring)."""
    df = _prepare(df, by, where)
    head = by + [f"{KPIS[k][0]}" for k in kpis] + [f"Δ {KPIS[k][0]} (95 % CI)" for k in kpis]
    lines = ["| " + " | ".join(head) + " | n |", "|" + "---|" * (len(head) + 1)]
    for key, g, b, base in _paired(df, by, baseline):
        means = [f"{g[k].mean() * KPIS[k][1]:.2f}" for k in kpis]
        if base:
            diffs = ["(baseline)"] * len(kpis)
        else:
            m = g.set_index(pair)[kpis].merge(
                b.set_index(pair)[kpis], left_index=True, right_index=True, suffixes=("", "_base")
            )
            diffs = [_ci((m[k] - m[f"{k}_base"]).to_numpy(float) * KPIS[k][1]) for k in kpis]
        lines.append("| " + " | ".join(list(key) + means + diffs) + f" | {len(g)} |")
    return "\n".join(lines)


def _read_sweep(folder: Path) -> pd.DataFrame:
    """``sweep.parquet`` of a sweep directory, else its ``sweep.csv`` (a stored copy)."""
    if (folder / "sweep.parquet").is_file():
        return pd.read_parquet(folder / "sweep.parquet")
    return pd.read_csv(folder / "sweep.csv")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("sweep", type=Path, nargs="+", help="sweep directories (tables concatenated)")
    p.add_argument("--by", nargs="+", required=True)
    p.add_argument("--baseline", nargs="+", required=True, metavar="COL=VALUE")
    p.add_argument("--pair", default="scenario.seed")
    p.add_argument(
        "--where",
        action="append",
        default=[],
        metavar="COL=V1,V2",
        help="keep only rows whose COL is one of the values",
    )
    p.add_argument("--kpis", nargs="+", default=DEFAULT_KPIS, choices=list(KPIS))
    p.add_argument("--relative", nargs="+", choices=list(KPIS), default=[], metavar="KPI",
                   help="also print the paired relative change of these KPIs")
    p.add_argument("--marginal", action="store_true",
                   help="also print ΔVHT/Δserved with its Fieller interval")
    a = p.parse_args(argv)
    df = pd.concat([_read_sweep(d) for d in a.sweep], ignore_index=True)
    baseline = dict(x.split("=", 1) for x in a.baseline)
    where = {w.split("=", 1)[0]: w.split("=", 1)[1].split(",") for w in a.where}
    print(table(df, a.by, baseline, a.pair, a.kpis, where))
    for kpi in a.relative:
        print()
        print(relative(df, a.by, baseline, a.pair, kpi, where))
    if a.marginal:
        print()
        print(marginal(df, a.by, baseline, a.pair, where))
    return 0


if __name__ == "__main__":
    sys.exit(main())
