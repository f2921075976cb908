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

The marginal cost
-----------------
What the extra served requests cost the fleet: with ``dV_k``, ``dS_k`` the paired differences
of VHT (h) and of served requests, the marginal VHT per extra served request is the ratio of
the mean differences ``R = mean(dV) / mean(dS)`` (h per request), beside the baseline's
average ``VHT per served request = Σ V_base / Σ S_base`` over the same pairs. Its interval is
Fieller's, on the same paired t statistic as every other interval here: ``r`` is inside
exactly when the t interval of the paired differences ``dV_k − r·dS_k`` contains 0, i.e.
``(mean(dV) − r·mean(dS))² ≤ t² · var(dV − r·dS) / n``, a quadratic inequality in ``r``. When
``mean(dS)`` is itself inside noise the set is not a bounded interval: the bounds are NaN and
``note`` says so. The row (``metric`` = :data:`MARGINAL`, unit ``h/req``) has
``baseline_mean`` / ``method_mean`` = each side's VHT per served request, ``mean_diff`` = R,
``rel_diff_pct`` = R as a percentage of the baseline's average (100 % = an extra request
costs what an average one does), and the verdict ``below average`` / ``above average`` when
the interval lies below / above the baseline's average (else ``inside noise``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

#: (summary column, label, factor, unit) of the compared metrics.
METRICS: tuple[tuple[str, str, float, str], ...] = (
    ("rejection_rate", "rejection rate", 100.0, "pp"),
    ("vht_h", "VHT", 1.0, "h"),
    ("mean_wait_s", "mean wait", 1.0, "s"),
    ("mean_detour_s", "mean detour", 1.0, "s"),
    ("mean_delay_s", "mean delay", 1.0, "s"),
    ("users_cost", "users' cost", 1.0, "$"),
    ("served", "served requests", 1.0, "req"),
)

#: ``metric`` of the marginal rows of :func:`compare` (module docstring, "The marginal cost").
MARGINAL = "ΔVHT/Δserved"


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


@dataclass(frozen=True)
class MarginalStat:
    """Marginal VHT per extra served request (module docstring, "The marginal cost").

    Attributes
    ----------
    n
        Pairs with finite VHT and served on both sides.
    ratio
        ``mean(dV) / mean(dS)`` (nan when ``mean(dS) = 0``).
    low, high
        Fieller bounds (nan when the set is unbounded or ``n < 2``).
    base_avg, method_avg
        VHT per served request of each side over the pairs (``Σ V / Σ S``).
    bounded
        Whether ``low``/``high`` are a finite interval.
    """

    n: int
    ratio: float
    low: float
    high: float
    base_avg: float
    method_avg: float
    bounded: bool


def marginal_stat(base_vht: ArrayLike, base_served: ArrayLike, method_vht: ArrayLike,
                  method_served: ArrayLike, *,
                  level: float = LEVEL) -> MarginalStat:
    """ΔVHT/Δserved over paired replicates with its Fieller interval (module docstring).

    Raises
    ------
    ValueError
        If the four samples differ in length.
    """
    from scipy import stats

    arrays = [np.asarray(a, dtype=float) for a in (base_vht, base_served, method_vht,
                                                   method_served)]
    if len({a.shape for a in arrays}) != 1:
        msg = "marginal_stat needs four samples of equal length"
        raise ValueError(msg)
    ok = np.logical_and.reduce([np.isfinite(a) for a in arrays])
    bv, bs, mv, ms = (a[ok] for a in arrays)
    n = len(bv)
    nan = float("nan")

    def avg(v: np.ndarray, s: np.ndarray) -> float:
        return float(v.sum() / s.sum()) if n and s.sum() > 0 else nan

    dv, ds = mv - bv, ms - bs
    mdv, mds = (float(dv.mean()), float(ds.mean())) if n else (nan, nan)
    ratio = mdv / mds if n and mds != 0 else nan
    low = high = nan
    bounded = False
    if n >= 2:
        t2 = float(stats.t.ppf(0.5 + level / 2, n - 1)) ** 2 / n
        cov = np.cov(np.vstack([dv, ds]), ddof=1)
        svv, svs, sss = float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 1])
        a = mds ** 2 - t2 * sss
        b = -2.0 * (mdv * mds - t2 * svs)
        c = mdv ** 2 - t2 * svv
        disc = b * b - 4 * a * c
        if a > 0 and disc >= 0:
            root = math.sqrt(disc)
            low, high = (-b - root) / (2 * a), (-b + root) / (2 * a)
            bounded = True
    return MarginalStat(n, ratio, low, high, avg(bv, bs), avg(mv, ms), bounded)


def _marginal_row(b: pd.DataFrame, m: pd.DataFrame, common: list, level: float
                  ) -> dict[str, Any]:
    def col(df: pd.DataFrame, name: str) -> np.ndarray:
        return pd.to_numeric(df.loc[common, name], errors="coerce").to_numpy(float)

    st = marginal_stat(col(b, "vht_h"), col(b, "served"), col(m, "vht_h"), col(m, "served"),
                       level=level)
    avg = st.base_avg

    def rel(x: float) -> float:
        return 100.0 * x / avg if avg and math.isfinite(avg) else float("nan")

    if st.n < 2:
        verdict, note = "n < 2", ""
    elif not st.bounded:
        verdict, note = "inside noise", "interval unbounded: Δserved is inside noise"
    elif st.high < avg:
        verdict, note = "below average", ""
    elif st.low > avg:
        verdict, note = "above average", ""
    else:
        verdict, note = "inside noise", ""
    if st.n < MIN_PAIRS:
        note = "; ".join(x for x in (note, f"only {st.n} pairs (< {MIN_PAIRS})") if x)
    return {"metric": MARGINAL, "unit": "h/req", "n_pairs": st.n, "baseline_mean": avg,
            "method_mean": st.method_avg, "mean_diff": st.ratio, "ci_low": st.low,
            "ci_high": st.high, "rel_diff_pct": rel(st.ratio), "rel_ci_low_pct": rel(st.low),
            "rel_ci_high_pct": rel(st.high), "sd_diff": float("nan"), "verdict": verdict,
            "note": note}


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
        if "vht_h" in df.columns and "served" in df.columns:
            rows.append({"comparison": label, "baseline": base_label or "baseline",
                         **_marginal_row(b, m, common, level)})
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
    for r in paired[paired["metric"] != MARGINAL].itertuples(index=False):
        delta = f"{_fmt(r.mean_diff)} [{_fmt(r.ci_low)}, {_fmt(r.ci_high)}] {r.unit}"
        rel = (f"{_fmt(r.rel_diff_pct, 1)} [{_fmt(r.rel_ci_low_pct, 1)}, "
               f"{_fmt(r.rel_ci_high_pct, 1)}]")
        bm = f"{r.baseline_mean:.2f}" if math.isfinite(r.baseline_mean) else "–"
        mm = f"{r.method_mean:.2f}" if math.isfinite(r.method_mean) else "–"
        verdict = r.verdict + (f" ({r.note})" if r.note else "")
        lines.append("| " + " | ".join([str(r.comparison), str(r.baseline), r.metric,
                                          str(r.n_pairs), bm, mm, delta, rel, verdict]) + " |")
    marginal = marginal_markdown(paired, level)
    return "\n".join(lines) + ("\n\n" + marginal if marginal else "")


def _num(x: float, digits: int = 3) -> str:
    return f"{x:.{digits}f}" if math.isfinite(x) else "–"


def marginal_markdown(paired: pd.DataFrame, level: float = LEVEL) -> str:
    """The marginal-cost table of :func:`compare`'s rows ("" when it has none): per
    comparison Δserved and ΔVHT beside ΔVHT/Δserved and the baseline's VHT per served."""
    marg = paired[paired["metric"] == MARGINAL]
    if marg.empty:
        return ""
    pct = round(level * 100)
    rows = paired.set_index(["comparison", "metric"])
    head = ["comparison", "vs", "pairs", f"Δ served [{pct} % CI]", f"Δ VHT h [{pct} % CI]",
            f"ΔVHT/Δserved h per request [{pct} % Fieller CI]", "baseline VHT per served h",
            "marginal / average", "verdict"]
    lines = ["Marginal cost of the extra served requests (ΔVHT/Δserved = ratio of the mean "
             "paired differences; vs the baseline's VHT per served request):", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def diff(metric: str, comparison: str) -> str:
        if (comparison, metric) not in rows.index:
            return "–"
        r = rows.loc[(comparison, metric)]
        return f"{_fmt(r['mean_diff'])} [{_fmt(r['ci_low'])}, {_fmt(r['ci_high'])}]"

    for r in marg.itertuples(index=False):
        ratio = f"{_num(r.mean_diff)} [{_num(r.ci_low)}, {_num(r.ci_high)}]"
        share = f"{r.rel_diff_pct:.0f} %" if math.isfinite(r.rel_diff_pct) else "–"
        verdict = r.verdict + (f" ({r.note})" if r.note else "")
        lines.append("| " + " | ".join([
            str(r.comparison), str(r.baseline), str(r.n_pairs),
            diff("served requests", r.comparison), diff("VHT", r.comparison), ratio,
            _num(r.baseline_mean), share, verdict]) + " |")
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
    "points; Δ %: relative to the baseline mean. ΔVHT/Δserved: the mean paired VHT difference "
    "over the mean paired difference in served requests (h per extra served request), its "
    "interval Fieller's over the same pairs; *marginal / average*: it over the baseline's VHT "
    "per served request (100 % = an extra passenger costs what an average one does). See "
    "`sumo_ridepool/batch/paired.py`.\n"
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
