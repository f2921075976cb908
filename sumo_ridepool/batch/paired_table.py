"""Markdown table of a sweep: KPI means per setting and paired differences against a baseline.

    python benchmarks/paired_table.py SWEEP_DIR [SWEEP_DIR ...] \\
        --by anticipation.theta anticipation.rate --baseline anticipation.theta=0.0 \\
        --pair scenario.seed

Rows are the distinct values of the ``--by`` columns of ``SWEEP_DIR/sweep.parquet`` (or
``sweep.csv`` when there is no Parquet table, as in the stored sweeps of ``docs/sweeps/``; done
runs only). For every row and KPI it prints the mean over the paired units (``--pair``: the
seed, or the ``variant`` column for sweeps whose seeds are variants) and, for non-baseline
rows, the mean paired difference to the baseline run of the same unit (the baseline row is the
one matching ``--baseline`` in every other ``--by`` column, or the only baseline row) with a 95
% Student-t confidence interval. ``late pickups %`` is ``wait_violations / served``, ``late
delay %`` (``--kpis late_delay_share``) ``delay_violations / served``. ``--where COL=V1,V2``
keeps only some rows. Several sweeps can be given: their tables are concatenated; a run that
two of them hold (the same ``--by`` values and unit with the same KPIs) counts once, the same
keys with different KPIs are an error. ``--means COL ...`` adds the mean of other numeric
columns of the sweep table (e.g. ``reposition_moves``) per row. ``--relative KPI [KPI ...]``
adds a second table: the paired relative change of each KPI against the baseline, ``100 (x /
x_base - 1)`` per unit, its mean with a 95 % t interval, and the value of every unit.
``--marginal`` adds the marginal cost of the extra served requests: Δ served, Δ VHT,
ΔVHT/Δserved with its 95 % Fieller interval and the baseline's VHT per served request
(:func:`~.paired.marginal_stat`, as in a sweep's ``paired.md``).

``--budgets B1 B2 ... --family LABEL=V1,V2,... --family LABEL=V1,V2,...`` prints instead a
table of VHT budgets (one ``--by`` column): for every budget (a relative VHT change in %) and
each of the two families of ``--by`` values (the first the reference, e.g. today's rule at
several settings, the second the challenger), the setting with the lowest mean relative
change of the rejection rate among those whose mean relative VHT change is within the budget
(none: the baseline itself, 0 %), with its interval, its VHT change and its ΔVHT/Δserved; then
the challenger against the reference paired per unit (``100 (rej / rej_ref - 1)``) and
whether the challenger's interval excludes the reference's mean.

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


def _dedupe(df: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """``df`` with each run given by several sweeps once (the same ``keys`` and the same
    KPIs: a stored run reused beside a later sweep).

    Raises
    ------
    ValueError
        If two rows with the same ``keys`` differ in a KPI (they are not the same run).
    """
    if not set(keys) <= set(df.columns) or not df.duplicated(keys).any():
        return df
    kpis = [k for k in (*KPIS, "served", "wait_violations", "delay_violations") if k in df]
    clash = df.drop_duplicates([*keys, *kpis]).duplicated(keys, keep=False)
    if clash.any():
        row = df.drop_duplicates([*keys, *kpis])[clash].iloc[0]
        msg = (f"{', '.join(f'{k}={row[k]}' for k in keys)} appears in several sweeps with "
               "different results: give only one of them")
        raise ValueError(msg)
    return df.drop_duplicates(keys)


def _prepare(df: pd.DataFrame, by: list[str], where: dict[str, list[str]] | None,
             pair: str | None = None) -> pd.DataFrame:
    _check_columns(df, ["status", *by, *(where or {})], "column")
    df = df[df["status"] == "done"].copy()
    for col, values in (where or {}).items():
        df = df[df[col].map(lambda x, vs=values: any(_same(x, v) for v in vs))]
    if pair is not None:
        df = _dedupe(df, [*by, pair])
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
    df = _prepare(df, by, where, pair)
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
    df = _prepare(df, by, where, pair)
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
    df = _prepare(df, by, where, pair)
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


def _budget_units(df: pd.DataFrame, by: list[str], baseline: dict[str, str], pair: str
                  ) -> dict[str, pd.DataFrame]:
    """Per non-baseline row: its units beside the baseline's, with ``rej``/``vht`` (relative
    changes, %) and the variant's own ``rejection_rate``."""
    cols = ["rejection_rate", "vht_h", "served"]
    _check_columns(df, [pair, *cols], "column")
    out: dict[str, pd.DataFrame] = {}
    for key, g, b, base in _paired(df, by, baseline):
        if base:
            continue
        m = _matched(g, b, pair, cols)
        m["rej"] = (m["rejection_rate"] / m["rejection_rate_base"] - 1.0) * 100.0
        m["vht"] = (m["vht_h"] / m["vht_h_base"] - 1.0) * 100.0
        out[key[0]] = m
    return out


def _best_within(units: dict[str, pd.DataFrame], family: Sequence[str], budget: float
                 ) -> str | None:
    """The member of ``family`` with the lowest mean ``rej`` whose mean ``vht`` ≤ ``budget``."""
    ok = [v for v in family if v in units and units[v]["vht"].mean() <= budget]
    return min(ok, key=lambda v: units[v]["rej"].mean()) if ok else None


def _budget_cells(m: pd.DataFrame | None, name: str | None) -> list[str]:
    """``setting | Δ rejections % | Δ VHT % | ΔVHT/Δserved (÷ average)`` of one choice."""
    if m is None or name is None:
        return ["baseline (none within)", "0", "0", "–"]
    st = marginal_stat(m["vht_h_base"], m["served_base"], m["vht_h"], m["served"])
    share = st.ratio / st.base_avg * 100 if st.base_avg > 0 else float("nan")
    ci = f" [{st.low:.3f}, {st.high:.3f}]" if st.bounded else ""
    return [name, _ci(m["rej"].to_numpy(float)), _ci(m["vht"].to_numpy(float)),
            f"{st.ratio:.3f}{ci} ({share:.0f} %)"]


def budgets(
    df: pd.DataFrame,
    by: list[str],
    baseline: dict[str, str],
    pair: str,
    *,
    limits: Sequence[float],
    families: Sequence[tuple[str, Sequence[str]]],
    where: dict[str, list[str]] | None = None,
) -> str:
    """Markdown table of the best setting of two families within VHT budgets (module
    docstring).

    Raises
    ------
    ValueError
        Unless ``by`` has one column and there are two families.
    """
    if len(by) != 1 or len(families) != 2:
        msg = "--budgets needs one --by column and two --family LABEL=V1,V2,..."
        raise ValueError(msg)
    df = _prepare(df, by, where, pair)
    units = _budget_units(df, by, baseline, pair)
    (ref, ref_f), (new, new_f) = families
    head = ["VHT budget"]
    for label in (ref, new):
        head += [f"{label}: best setting", "Δ rejections %, relative (95 % CI)",
                 "Δ VHT %, relative (95 % CI)", "ΔVHT/Δserved h [95 % Fieller CI] (÷ average)"]
    head += [f"{new} vs {ref}: rejections, relative % (95 % CI)",
             f"{new}'s interval excludes {ref}'s figure", "n"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for limit in limits:
        a, b = _best_within(units, ref_f, limit), _best_within(units, new_f, limit)
        ma = units[a] if a else None
        mb = units[b] if b else None
        cells = [f"+{limit:g} %", *_budget_cells(ma, a), *_budget_cells(mb, b)]
        if mb is None:
            cells += ["–", "no" if ma is not None else "–", "0"]
        else:
            ref_rate = ma["rejection_rate"] if ma is not None else mb["rejection_rate_base"]
            both = pd.concat([mb["rejection_rate"], ref_rate.rename("ref")], axis=1,
                             join="inner")
            vs = (both.iloc[:, 0] / both["ref"] - 1.0) * 100.0
            hi = paired_stat(np.zeros(len(mb)).tolist(), mb["rej"].tolist()).high
            ref_mean = float(ma["rej"].mean()) if ma is not None else 0.0
            cells += [_ci(vs.to_numpy(float)), "yes" if hi < ref_mean else "no",
                      str(len(both))]
        lines.append("| " + " | ".join(cells) + " |")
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
    p.add_argument("--budgets", nargs="+", type=float, default=None, metavar="PCT",
                   help="print instead the best setting of each --family within these "
                        "relative VHT changes (%%)")
    p.add_argument("--family", action="append", default=[], metavar="LABEL=V1,V2",
                   help="with --budgets (twice: the reference, then the challenger): a "
                        "label and its --by values")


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
    if getattr(a, "budgets", None):
        fams = []
        for f in a.family:
            label, sep, values = f.partition("=")
            if not sep or not label or not values:
                msg = f"--family {f!r} must be LABEL=V1,V2,..."
                raise ValueError(msg)
            fams.append((label, values.split(",")))
        return budgets(df, a.by, baseline, a.pair, limits=a.budgets, families=fams,
                       where=where)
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
