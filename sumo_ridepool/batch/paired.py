"""Paired comparisons of sweep runs: mean paired difference with a t confidence interval.

A claim that one setting beats another rests on paired seeds (BRIEF, issue 13): runs of a
method and of its baseline that share a *replicate* (``scenario.seed``, and the ``day`` /
``build.window_start`` / ``requests.file`` when those vary) see the same demand and the same
initial fleet, so their difference removes most of the seed-to-seed noise.

For each method group and metric, with ``d_k = method_k − baseline_k`` over the ``n`` common
replicates::

    mean = Σ d_k / n,   sd = sample standard deviation of d_k,
    CI   = mean ± t_{0.975, n−1} · sd / √n        (scipy.stats.t)

The verdict is ``inside noise`` when the interval contains 0, else ``lower`` / ``higher``.
With fewer than 2 pairs there is no interval (``n < 2``). The relative change is
``mean / baseline mean`` (its interval the CI divided by the baseline mean, i.e. the baseline
mean is taken as fixed). Fewer than :data:`MIN_PAIRS` pairs are flagged in ``note``.

Groups and the baseline
-----------------------
Rows are grouped by every axis except the replicate axes. A group is a *baseline* when it is
the ``variant`` named ``baseline``/``none``/``no_anticipation`` if there is one; else when its
runs have ``anticipation.technique = none``, or ``rewards`` with ``Θ = 0`` and no adaptive Θ
(bit-identical to ``none``, see the tests); or,
when ``baseline`` filters are given, when every filter matches. Each other group is compared
with the baseline group that agrees with it on the *context* axes (those not under
``anticipation.``: fleet size, Ω_w, capacity, ...). The ``variant`` axis holds the methods
when one variant is named ``baseline``/``none`` (or the baseline filters name it), and is a
context axis otherwise (e.g. ``--variant "w120:constraints.omega_w_s=120,..."`` bundles, each
compared with its own Θ = 0 runs).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

#: (summary column, label, factor, unit) of the compared metrics.
METRICS: tuple[tuple[str, str, float, str], ...] = (
    ("rejection_rate", "rejection rate", 100.0, "pp"),
    ("vht_h", "VHT", 1.0, "h"),
    ("mean_wait_s", "mean wait", 1.0, "s"),
    ("mean_detour_s", "mean detour", 1.0, "s"),
    ("mean_delay_s", "mean delay", 1.0, "s"),
    ("users_cost", "users' cost", 1.0, "$"),
)

#: Replicate columns (paired on), in order of preference.
REPLICATE_COLUMNS = ("scenario.seed", "day", "build.window_start", "requests.file")

#: Fewer pairs than this get a note (the issue asks for >= 5 seeds).
MIN_PAIRS = 5

LEVEL = 0.95

BASELINE_VARIANTS = ("baseline", "none", "no_anticipation")


@dataclass(frozen=True)
class PairedStat:
    """Mean paired difference of one metric.

    Attributes
    ----------
    n
        Number of pairs with a finite value on both sides.
    mean, sd
        Mean and sample standard deviation of the differences (method − baseline).
    low, high
        Bounds of the ``level`` t interval (nan when ``n < 2``).
    base_mean, method_mean
        Means of the two sides over the pairs.
    """

    n: int
    mean: float
    sd: float
    low: float
    high: float
    base_mean: float
    method_mean: float

    @property
    def verdict(self) -> str:
        """``inside noise``, ``lower``, ``higher`` or ``n < 2``."""
        if self.n < 2 or not math.isfinite(self.low):
            return "n < 2"
        if self.low <= 0.0 <= self.high:
            return "inside noise"
        return "lower" if self.high < 0 else "higher"


def paired_stat(base: Sequence[float], method: Sequence[float], *,
                level: float = LEVEL) -> PairedStat:
    """Mean of ``method − base`` over pairs with its t interval.

    Parameters
    ----------
    base, method
        Values of the same replicates in the same order; pairs with a non-finite side are
        left out.
    level
        Confidence level.

    Raises
    ------
    ValueError
        If the lengths differ or ``level`` is not in (0, 1).
    """
    from scipy import stats

    b = np.asarray(base, dtype=float)
    m = np.asarray(method, dtype=float)
    if b.shape != m.shape:
        msg = f"paired samples need equal lengths, got {len(b)} and {len(m)}"
        raise ValueError(msg)
    if not 0 < level < 1:
        msg = f"level must be in (0, 1), got {level}"
        raise ValueError(msg)
    ok = np.isfinite(b) & np.isfinite(m)
    b, m = b[ok], m[ok]
    n = len(b)
    if n == 0:
        nan = float("nan")
        return PairedStat(0, nan, nan, nan, nan, nan, nan)
    d = m - b
    mean = float(d.mean())
    if n < 2:
        return PairedStat(n, mean, float("nan"), float("nan"), float("nan"),
                          float(b.mean()), float(m.mean()))
    sd = float(d.std(ddof=1))
    half = float(stats.t.ppf(0.5 + level / 2, n - 1)) * sd / math.sqrt(n)
    return PairedStat(n, mean, sd, mean - half, mean + half, float(b.mean()), float(m.mean()))


def replicate_columns(table: pd.DataFrame, axes: Sequence[str]) -> list[str]:
    """The replicate axes of a sweep (paired on)."""
    return [c for c in REPLICATE_COLUMNS if c in axes and c in table.columns]


def _technique(df: pd.DataFrame) -> pd.Series:
    if "anticipation.technique" in df.columns:
        return df["anticipation.technique"].fillna("none").astype(str)
    return pd.Series("none", index=df.index)


def baseline_mask(df: pd.DataFrame, filters: Mapping[str, Any] | None = None) -> pd.Series:
    """Rows that are a baseline (module docstring)."""
    if filters:
        mask = pd.Series(True, index=df.index)
        for col, value in filters.items():
            if col not in df.columns:
                msg = f"baseline filter {col!r} is not a column of the sweep table"
                raise ValueError(msg)
            mask &= _equals(df[col], value)
        return mask
    if _variant_is_method(df, None):
        return df["variant"].astype(str).str.lower().isin(BASELINE_VARIANTS)
    tech = _technique(df)
    mask = tech == "none"
    theta = pd.to_numeric(df.get("anticipation.theta", pd.Series(0.0, index=df.index)),
                          errors="coerce").fillna(0.0)
    adaptive = df.get("anticipation.adaptive", pd.Series(False, index=df.index))
    adaptive = adaptive.astype(str).str.lower().isin(["true", "1"])
    mask |= (tech == "rewards") & (theta == 0) & ~adaptive
    return mask


def _equals(col: pd.Series, value: Any) -> pd.Series:
    """``col == value``, numerically when both are numbers, else as lower-case text."""
    try:
        fv = float(value)
    except (TypeError, ValueError):
        fv = None
    num = pd.to_numeric(col, errors="coerce")
    if fv is not None and not isinstance(value, bool) and num.notna().all():
        return num == fv
    return col.astype(str).str.lower() == str(value).lower()


def _variant_is_method(df: pd.DataFrame, filters: Mapping[str, Any] | None) -> bool:
    """Whether the variants are the methods (a baseline is named among them) or a context
    (e.g. Ω_w/Ω_d bundles, each compared with its own Θ = 0 runs)."""
    if "variant" not in df.columns:
        return False
    if filters:
        return "variant" in filters
    return bool(df["variant"].astype(str).str.lower().isin(BASELINE_VARIANTS).any())


def _label(cols: Sequence[str], key: Sequence) -> str:
    if not cols:
        return "method"
    parts = []
    for c, v in zip(cols, key, strict=False):
        name = c.split(".", 1)[-1] if c.startswith("anticipation.") else c
        shown = int(v) if isinstance(v, float) and v.is_integer() else v
        parts.append(f"{name}={shown}")
    return ", ".join(parts)


def compare(
    table: pd.DataFrame,
    axes: Sequence[str],
    *,
    baseline: Mapping[str, Any] | None = None,
    metrics: Sequence[tuple[str, str, float, str]] = METRICS,
    level: float = LEVEL,
) -> pd.DataFrame:
    """Every method group against its baseline, paired by replicate.

    Parameters
    ----------
    table
        Sweep table (finished runs are those with ``status = done`` when the column exists).
    axes
        The sweep's axes (``sweep.json``), replicate axes included.
    baseline
        Column → value filters selecting the baseline runs (default: module docstring).
    metrics
        ``(column, label, factor, unit)`` to compare.
    level
        Confidence level.

    Returns
    -------
    pandas.DataFrame
        One row per (comparison, metric): ``comparison, baseline, metric, unit, n_pairs,
        baseline_mean, method_mean, mean_diff, ci_low, ci_high, rel_diff_pct,
        rel_ci_low_pct, rel_ci_high_pct, sd_diff, verdict, note``. Empty when there is no
        baseline or no method.
    """
    df = table
    if "status" in df.columns:
        df = df[df["status"] == "done"]
    df = df.reset_index(drop=True)
    reps = replicate_columns(df, axes)
    groups = [a for a in axes if a in df.columns and a not in reps]
    context = [g for g in groups if not g.startswith("anticipation.")
               and not (g == "variant" and _variant_is_method(df, baseline))]
    is_base = baseline_mask(df, baseline)
    rows: list[dict[str, Any]] = []
    if df.empty or not is_base.any():
        return pd.DataFrame(rows, columns=_COLUMNS)
    keyed = df.assign(_pair=_pair_keys(df, reps))
    by_group = list(keyed.groupby(groups, dropna=False, sort=True)) if groups else [((), keyed)]
    base_groups = [(k if isinstance(k, tuple) else (k,), g) for k, g in by_group
                   if is_base.loc[g.index].all()]
    for group_key, g in by_group:
        key = group_key if isinstance(group_key, tuple) else (group_key,)
        if is_base.loc[g.index].all():
            continue
        ctx = {c: v for c, v in zip(groups, key, strict=False) if c in context}
        match = [(bk, bg) for bk, bg in base_groups
                 if all(str(dict(zip(groups, bk, strict=False))[c]) == str(v)
                        for c, v in ctx.items())]
        if not match:
            continue
        bk, bg = match[0]
        free = [c for c in groups if c not in context]
        label = _label(free, [v for c, v in zip(groups, key, strict=False) if c not in context])
        if ctx:
            label += "; " + _label(list(ctx), list(ctx.values()))
        base_label = _label(free, [v for c, v in zip(groups, bk, strict=False) if c not in context])
        b = bg.drop_duplicates("_pair").set_index("_pair")
        m = g.drop_duplicates("_pair").set_index("_pair")
        common = sorted(set(b.index) & set(m.index))
        for col, name, factor, unit in metrics:
            if col not in df.columns:
                continue
            bv = pd.to_numeric(b.loc[common, col], errors="coerce").to_numpy(float) * factor
            mv = pd.to_numeric(m.loc[common, col], errors="coerce").to_numpy(float) * factor
            st = paired_stat(bv, mv, level=level)
            bm = st.base_mean

            def rel(x: float, bm: float = bm) -> float:
                return 100.0 * x / bm if bm and math.isfinite(bm) else float("nan")

            rows.append({
                "comparison": label, "baseline": base_label or "baseline", "metric": name,
                "unit": unit, "n_pairs": st.n, "baseline_mean": bm, "method_mean": st.method_mean,
                "mean_diff": st.mean, "ci_low": st.low, "ci_high": st.high,
                "rel_diff_pct": rel(st.mean), "rel_ci_low_pct": rel(st.low),
                "rel_ci_high_pct": rel(st.high), "sd_diff": st.sd, "verdict": st.verdict,
                "note": "" if st.n >= MIN_PAIRS else f"only {st.n} pairs (< {MIN_PAIRS})",
            })
    return pd.DataFrame(rows, columns=_COLUMNS)


_COLUMNS = ["comparison", "baseline", "metric", "unit", "n_pairs", "baseline_mean",
            "method_mean", "mean_diff", "ci_low", "ci_high", "rel_diff_pct", "rel_ci_low_pct",
            "rel_ci_high_pct", "sd_diff", "verdict", "note"]


def _pair_keys(df: pd.DataFrame, reps: Sequence[str]) -> list[str]:
    if not reps:
        return ["all"] * len(df)
    return ["|".join(str(v) for v in vals) for vals in zip(*(df[c] for c in reps), strict=True)]


def _fmt(x: float, digits: int = 2) -> str:
    return f"{x:+.{digits}f}" if math.isfinite(x) else "–"


def to_markdown(paired: pd.DataFrame, level: float = LEVEL) -> str:
    """Markdown table of :func:`compare` (Δ = method − baseline)."""
    pct = round(level * 100)
    head = ["comparison", "vs", "metric", "pairs", "baseline", "method",
            f"Δ [{pct} % CI]", f"Δ % [{pct} % CI]", "verdict"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in paired.itertuples(index=False):
        delta = f"{_fmt(r.mean_diff)} [{_fmt(r.ci_low)}, {_fmt(r.ci_high)}] {r.unit}"
        rel = (f"{_fmt(r.rel_diff_pct, 1)} [{_fmt(r.rel_ci_low_pct, 1)}, "
               f"{_fmt(r.rel_ci_high_pct, 1)}]")
        bm = f"{r.baseline_mean:.2f}" if math.isfinite(r.baseline_mean) else "–"
        mm = f"{r.method_mean:.2f}" if math.isfinite(r.method_mean) else "–"
        verdict = r.verdict + (f" ({r.note})" if r.note else "")
        lines.append("| " + " | ".join([str(r.comparison), str(r.baseline), r.metric,
                                          str(r.n_pairs), bm, mm, delta, rel, verdict]) + " |")
    return "\n".join(lines)


def write_paired(table: pd.DataFrame, axes: Sequence[str], out: Path, *,
                 baseline: Mapping[str, Any] | None = None) -> Path | None:
    """Write ``paired.csv`` and ``paired.md`` into ``out``; ``None`` when nothing to compare."""
    paired = compare(table, axes, baseline=baseline)
    if paired.empty:
        return None
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tmp = out / "paired.csv.tmp"
    paired.to_csv(tmp, index=False)
    tmp.replace(out / "paired.csv")
    md = out / "paired.md"
    from ..version import mixed_code

    mixed = mixed_code(table)
    warn = (f"**WARNING: {mixed}; the differences mix code changes with the settings "
            "compared.**\n\n") if mixed else ""
    md.write_text("# Paired differences (method − baseline, same seeds)\n\n" + warn
                  + to_markdown(paired) + "\n\n" + _LEGEND)
    return md


_LEGEND = (
    "Δ: mean over the common replicates of (method − baseline); interval: t interval over the "
    "paired differences; *inside noise*: the interval contains 0. Rejection rate in percentage "
    "points; Δ %: relative to the baseline mean. See `sumo_ridepool/batch/paired.py`.\n"
)


def parse_filters(items: Sequence[str]) -> dict[str, str]:
    """``["anticipation.theta=0", ...]`` → filters for :func:`compare` (values compared as text).

    Raises
    ------
    ValueError
        On an item without ``=``.
    """
    out: dict[str, str] = {}
    for it in items:
        key, sep, value = it.partition("=")
        if not sep or not key.strip():
            msg = f"baseline filter {it!r} must be COLUMN=VALUE"
            raise ValueError(msg)
        out[key.strip()] = value.strip()
    return out
