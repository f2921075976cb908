"""Single-run dashboard: ``python -m sumo_ridepool report RUN_DIR``.

One page (``dashboard.html``, PNGs beside it, and the same panels as one grid in
``dashboard.png``) for one run:

- fleet status over time: vehicles idle / to pickup / occupied / repositioning, from
  ``positions.parquet`` (recorded every 5th epoch);
- occupancy distribution: share of the vehicle-time with 0, 1, 2... passengers on board,
  from the pickups and drop-offs of ``requests.parquet``;
- served / rejected requests per hour of request time (per 10 min when the horizon is under
  two hours; the axis says which);
- distributions of the waiting time and of the detour of the served requests;
- a map of the rejections: origin of every rejected request on the network;
- the generation-rate maps of the paper's ``Img:GenRates`` (Gen_B, Gen_S, Gen_PF at the last
  epoch of the horizon) computed from the run's requests with the project's rate models, plus
  the rate the run itself used when it recorded ``rates.parquet``.
"""

from __future__ import annotations

import html
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import spatial

log = logging.getLogger(__name__)

STATES = ("idle", "to pickup", "occupied", "repositioning")
STATE_COLORS = ("0.6", "gold", "tab:blue", "magenta")  # the replay's colours
GEN_RATES = ("gen_b", "gen_s", "gen_pf")


@dataclass
class Panel:
    """One panel of the dashboard.

    Attributes
    ----------
    key
        File stem (``dash_fleet`` → ``dash_fleet.png``).
    title
        What it shows.
    file
        The PNG, or ``None`` when the run lacks the data.
    note
        How it was computed, or why it is missing.
    """

    key: str
    title: str
    file: Path | None = None
    note: str = ""


@dataclass
class Dashboard:
    """A written dashboard: the page, the grid PNG and the panels."""

    html: Path
    png: Path | None
    panels: list[Panel] = field(default_factory=list)


# ---------------------------------------------------------------------- quantities
def fleet_status(positions: pd.DataFrame) -> pd.DataFrame:
    """Vehicles per state at every recorded time: index ``time_s``, one column per state."""
    if positions.empty:
        return pd.DataFrame(columns=list(STATES), dtype=float)
    counts = positions.groupby(["time_s", "state"]).size().unstack(fill_value=0)
    counts = counts.reindex(columns=range(len(STATES)), fill_value=0)
    counts.columns = list(STATES)
    return counts.sort_index()


def occupancy_distribution(requests: pd.DataFrame, fleet: int, t_end: float) -> np.ndarray:
    """Share of the vehicle-time ``[0, t_end]`` spent with ``k`` passengers on board.

    A served request adds its passengers to its vehicle from ``t_pickup`` to ``t_dropoff``;
    vehicles that served nobody count as empty all along. Returns an array indexed by ``k``
    that sums to 1.
    """
    if fleet <= 0 or t_end <= 0:
        msg = f"fleet ({fleet}) and t_end ({t_end}) must be positive"
        raise ValueError(msg)
    served = requests[requests["status"] == "served"].dropna(subset=["t_pickup", "t_dropoff"])
    time_at = np.zeros(1)
    busy_vehicles = 0
    for _, g in served.groupby("vehicle"):
        busy_vehicles += 1
        t = np.concatenate([g["t_pickup"].to_numpy(float), g["t_dropoff"].to_numpy(float)])
        d = np.concatenate([g["passengers"].to_numpy(int), -g["passengers"].to_numpy(int)])
        order = np.lexsort((d, t))  # drop-offs before pickups at the same second
        t, d = np.clip(t[order], 0, t_end), d[order]
        load = np.cumsum(d)
        spans = np.diff(np.concatenate([[0.0], t, [t_end]]))
        levels = np.concatenate([[0], load])
        if levels.max() + 1 > len(time_at):
            time_at = np.pad(time_at, (0, levels.max() + 1 - len(time_at)))
        np.add.at(time_at, levels, spans)
    time_at[0] += (fleet - busy_vehicles) * t_end
    return time_at / time_at.sum()


#: Bin widths (s) tried, longest first, so that the bins tile the horizon.
BIN_CHOICES = (3600.0, 1800.0, 1200.0, 900.0, 600.0, 300.0, 120.0, 60.0)


def time_bin(horizon: float) -> float:
    """Bin width of the per-time panels: an hour from a 2-h horizon on, else 10 min, or the
    longest shorter width of :data:`BIN_CHOICES` that divides the horizon (so no last bin
    runs past it and seems to halve the demand); the preferred width when none does."""
    preferred = 3600.0 if horizon >= 7200 else 600.0
    for b in BIN_CHOICES:
        if b <= preferred and horizon > 0 and math.isclose(horizon % b, 0.0, abs_tol=1e-6):
            return b
    return preferred


def _bin_unit(bin_s: float) -> str:
    return "1 hour" if bin_s == 3600 else f"{bin_s / 60:g} min"


def _widths(starts: np.ndarray, bin_s: float, horizon: float | None) -> np.ndarray:
    """Bar widths (s): a bin is cut at the horizon (a partial bin is drawn partial)."""
    if horizon is None or horizon <= 0:
        return np.full(len(starts), bin_s)
    return np.clip(horizon - starts, 0.0, bin_s)


def _legend_outside(ax: Any, fontsize: float = 7) -> None:
    """The legend right of the axes: it never covers a bar (constrained layout makes room)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=fontsize, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                  borderaxespad=0.0, frameon=False)


def requests_per_bin(requests: pd.DataFrame, bin_s: float) -> pd.DataFrame:
    """Requests per bin of request time: index bin start (s), columns served/rejected/open."""
    b = (requests["time_s"] // bin_s * bin_s).rename("bin")
    counts = requests.groupby([b, requests["status"]]).size().unstack(fill_value=0)
    return counts.reindex(columns=["served", "rejected", "open"], fill_value=0)


def generation_rates(
    net: Any, requests: pd.DataFrame, zones: Any, *, delta_s: float, at_s: float, seed: int
) -> dict[str, np.ndarray]:
    """Gen_B, Gen_S and Gen_PF of every node at the last epoch ``<= at_s``.

    The rates are fed epoch by epoch (every ``delta_s``) with the origins of the requests that
    emerged in it, as the simulation feeds them.
    """
    from ..rates.factory import make_rate

    nodes = spatial.edge_nodes(net, requests["origin_edge"])
    times = requests["time_s"].to_numpy(float)
    ok = nodes >= 0
    nodes, times = nodes[ok], times[ok]
    out: dict[str, np.ndarray] = {}
    n_epochs = max(int(at_s // delta_s), 1)
    none = np.zeros(0, dtype=np.int64)
    for name in GEN_RATES:
        rate = make_rate(name, net, seed=seed, zones=zones if name == "gen_pf" else None)
        values = np.zeros(net.n_nodes)
        for k in range(1, n_epochs + 1):
            t = k * delta_s
            new = nodes[(times > t - delta_s) & (times <= t)]
            values = rate.update(t, new, none)
        out[name] = np.asarray(values, dtype=float)
    return out


# ---------------------------------------------------------------------- drawing
def _fig(width: float = 5.0, height: float = 3.6):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    return fig, fig.subplots()


def _draw_fleet(ax: Any, status: pd.DataFrame, fleet: int) -> None:
    t = status.index.to_numpy(float) / 60.0
    if len(t) > 1:
        ax.stackplot(t, status.to_numpy(float).T, labels=STATES, colors=STATE_COLORS,
                     alpha=0.9, step="post")
    else:  # one sample: stacked bars
        bottom = np.zeros(len(t))
        for name, color in zip(STATES, STATE_COLORS, strict=True):
            v = status[name].to_numpy(float)
            ax.bar(t, v, bottom=bottom, width=0.8, color=color, label=name)
            bottom += v
    ax.set_xlabel("time (min); sampled every 5th epoch (positions.parquet)")
    ax.set_ylabel(f"vehicles (fleet {fleet})")
    ax.set_ylim(0, max(fleet, 1))
    _legend_outside(ax)
    ax.grid(alpha=0.3)


def _draw_occupancy(ax: Any, share: np.ndarray, capacity: int) -> None:
    k = np.arange(len(share))
    ax.bar(k, share * 100.0, color="tab:blue")
    ax.set_xticks(k)
    ax.set_xlabel(f"passengers on board (capacity {capacity})")
    ax.set_ylabel("share of vehicle-time (%)")
    mean = float((k * share).sum())
    ax.set_title(f"mean occupancy {mean:.2f}", fontsize=9)
    ax.grid(alpha=0.3, axis="y")


def _draw_per_bin(ax: Any, counts: pd.DataFrame, bin_s: float,
                  horizon: float | None = None) -> None:
    scale = 3600.0 if bin_s >= 3600 else 60.0
    starts = counts.index.to_numpy(float)
    widths = _widths(starts, bin_s, horizon)
    x, w = starts / scale, widths / scale * 0.9
    bottom = np.zeros(len(counts))
    for col, color in (("served", "tab:green"), ("rejected", "tab:red"), ("open", "0.6")):
        v = counts[col].to_numpy(float)
        if col == "open" and not v.any():
            continue
        ax.bar(x, v, width=w, bottom=bottom, align="edge", color=color, label=col)
        bottom += v
    unit = _bin_unit(bin_s)
    partial = widths < bin_s - 1e-9
    label = f"request time ({'h' if scale == 3600 else 'min'}), bins of {unit}"
    if partial.any():
        label += f"; last bin {widths[partial][-1] / 60:g} min (cut at the horizon)"
    ax.set_xlabel(label)
    ax.set_ylabel(f"requests per {unit.removeprefix('1 ')}")
    if len(bottom):
        ax.set_ylim(0, max(float(bottom.max()), 1.0) * 1.08)
    if horizon:
        ax.set_xlim(0, horizon / scale)
    _legend_outside(ax)
    ax.grid(alpha=0.3, axis="y")


def _draw_hist(ax: Any, values: np.ndarray, what: str, color: str, limit: float | None) -> None:
    values = values[np.isfinite(values)]
    if not len(values):
        ax.text(0.5, 0.5, "no served request", ha="center", va="center",
                transform=ax.transAxes)
    ax.hist(values, bins=30, color=color, alpha=0.85)
    if len(values):
        ax.axvline(values.mean(), color="black", linewidth=1.2,
                   label=f"mean {values.mean():.0f} s")
    if limit:
        ax.axvline(limit, color="tab:red", linestyle="--", linewidth=1.0,
                   label=f"limit {limit:g} s")
    ax.set_xlabel(f"{what} (s)")
    ax.set_ylabel("served requests")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    ax.grid(alpha=0.3)


def _draw_rejections(ax: Any, net: Any, requests: pd.DataFrame) -> int:
    spatial.draw_network(ax, net)
    rej = requests[requests["status"] == "rejected"]
    nodes = spatial.edge_nodes(net, rej["origin_edge"])
    nodes = nodes[nodes >= 0]
    xy = np.asarray(net.node_xy)
    if len(nodes):
        u, c = np.unique(nodes, return_counts=True)
        sc = ax.scatter(xy[u, 0], xy[u, 1], s=spatial.dot_size(net) * (0.5 + c / c.max() * 2),
                        c=c, cmap="Reds", vmin=0, linewidths=0.3, edgecolors="darkred", zorder=3)
        ax.figure.colorbar(sc, ax=ax, shrink=0.7, label="rejected requests at the node")
    ax.set_title(f"{len(rej)} rejected requests by origin", fontsize=9)
    return len(rej)


def rejection_reasons_per_bin(requests: pd.DataFrame, bin_s: float) -> pd.DataFrame:
    """Rejected requests per bin of request time (index, s) and reason (columns)."""
    rej = requests[requests["status"] == "rejected"]
    reason = rej["reason"].replace("", "unknown") if "reason" in rej else pd.Series(
        "unknown", index=rej.index)
    b = (rej["time_s"] // bin_s * bin_s).rename("bin")
    return rej.groupby([b, reason.rename("reason")]).size().unstack(fill_value=0)


def _draw_reasons(ax: Any, counts: pd.DataFrame, bin_s: float,
                  horizon: float | None = None) -> None:
    if counts.empty:
        ax.text(0.5, 0.5, "no rejected request", ha="center", va="center",
                transform=ax.transAxes)
        return
    scale = 3600.0 if bin_s >= 3600 else 60.0
    starts = counts.index.to_numpy(float)
    x, w = starts / scale, _widths(starts, bin_s, horizon) / scale * 0.9
    bottom = np.zeros(len(counts))
    for i, col in enumerate(counts.columns):
        v = counts[col].to_numpy(float)
        ax.bar(x, v, width=w, bottom=bottom, align="edge",
               color=f"C{i % 10}", label=f"{col} ({int(v.sum())})")
        bottom += v
    unit = _bin_unit(bin_s)
    ax.set_xlabel(f"request time ({'h' if scale == 3600 else 'min'}), bins of {unit}")
    ax.set_ylabel("rejected requests")
    if horizon:
        ax.set_xlim(0, horizon / scale)
    _legend_outside(ax, fontsize=6)
    ax.grid(alpha=0.3, axis="y")


def _draw_reason_map(ax: Any, net: Any, requests: pd.DataFrame) -> None:
    spatial.draw_network(ax, net)
    rej = requests[requests["status"] == "rejected"]
    nodes = spatial.edge_nodes(net, rej["origin_edge"])
    reasons = rej["reason"].replace("", "unknown").to_numpy() if "reason" in rej else (
        np.full(len(rej), "unknown"))
    xy = np.asarray(net.node_xy)
    names = sorted(set(reasons.tolist()))
    # the same colours as the reasons-over-time panel (columns sorted by name there too)
    for i, name in enumerate(names):
        m = (reasons == name) & (nodes >= 0)
        if m.any():
            ax.scatter(xy[nodes[m], 0], xy[nodes[m], 1], s=spatial.dot_size(net) * 1.5,
                       color=f"C{i % 10}", label=f"{name} ({int(m.sum())})", linewidths=0,
                       alpha=0.8, zorder=3)
    if names:
        ax.legend(fontsize=6, loc="best")
    ax.set_title(f"{len(rej)} rejected requests by origin and reason", fontsize=9)


def _draw_rate(ax: Any, net: Any, values: np.ndarray, title: str) -> None:
    from matplotlib.collections import LineCollection

    xy = np.asarray(net.node_xy, dtype=float)
    ax.set_facecolor("black")
    segs = np.stack([xy[net.edge_from], xy[net.edge_to]], axis=1)
    ax.add_collection(LineCollection(segs, colors="#555555", linewidths=0.3, zorder=1))  # type: ignore[arg-type]
    order = np.argsort(values, kind="stable")
    top = float(values.max()) or 1.0
    # few bright nodes stay visible
    size = spatial.dot_size(net) * (1.0 + 9.0 * values[order] / top)
    sc = ax.scatter(xy[order, 0], xy[order, 1], c=values[order], cmap="inferno", vmin=0,
                    vmax=top, s=size, linewidths=0, zorder=2)
    ax.figure.colorbar(sc, ax=ax, shrink=0.7)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=9)


# ---------------------------------------------------------------------- page
def write_dashboard(data: Any, run_dir: str, out: Path) -> Dashboard:
    """Write the dashboard of one run of ``data`` (a :class:`~.data.ReportData`) into ``out``.

    Panels whose input file is missing are listed on the page with the reason.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    dpi = data.options.dpi
    s = data.summary(run_dir)
    settings = s.get("settings", {})
    fleet = int(s.get("fleet") or settings.get("fleet", {}).get("size", 0))
    capacity = int(s.get("capacity") or settings.get("fleet", {}).get("capacity", 0))
    horizon = data.horizon(run_dir)
    delta = data.delta(run_dir)
    t_end = float(s.get("simulated_until_s") or horizon)
    req = data.requests(run_dir)
    panels: list[Panel] = []
    draws: list[tuple[Panel, Any]] = []  # (panel, function drawing it on an axis)

    from .paper import save_vector, source_lines, write_caption

    source = source_lines(data)

    def add(key: str, title: str, fn: Any, note: str) -> None:
        p = Panel(key, title, note=note)
        fig, ax = _fig()
        fn(ax)
        p.file = out / f"{key}.png"
        fig.savefig(p.file, dpi=dpi)
        # + PDF/SVG (options.vector) and a caption file (report/paper.py)
        save_vector(fig, p.file, formats=data.options.vector)
        write_caption(p.file, title=title, notes=[note], source=source,
                      command=f"python -m sumo_ridepool report {data.root}")
        panels.append(p)
        draws.append((p, fn))

    def missing(key: str, title: str, why: str) -> None:
        log.warning("dashboard: %s not drawn: %s", title, why)
        panels.append(Panel(key, title, note=why))

    try:
        status = fleet_status(data.positions(run_dir))
        times = status.index
        add("dash_fleet", "Fleet status over time",
            lambda ax: _draw_fleet(ax, status, fleet),
            f"positions.parquet: every 5th epoch, {len(times)} samples; state at the sample")
    except (FileNotFoundError, ValueError) as exc:
        missing("dash_fleet", "Fleet status over time", f"no positions ({exc})")
    share = occupancy_distribution(req, fleet, t_end)
    add("dash_occupancy", "Occupancy distribution",
        lambda ax: _draw_occupancy(ax, share, capacity),
        f"from the pickups and drop-offs of the served requests over [0, {t_end:g} s]")
    bin_s = time_bin(horizon)
    counts = requests_per_bin(req, bin_s)
    add("dash_per_hour", f"Served and rejected requests per {_bin_unit(bin_s).removeprefix('1 ')}",
        lambda ax: _draw_per_bin(ax, counts, bin_s, horizon),
        f"{len(req)} requests by request time")
    reasons = rejection_reasons_per_bin(req, bin_s)
    add("dash_reasons", "Why requests were rejected, over time",
        lambda ax: _draw_reasons(ax, reasons, bin_s, horizon),
        "reason recorded where the rejection happened (docs/outputs.md, rejection reasons)")
    served = req[req["status"] == "served"]
    c = settings.get("constraints", {})
    add("dash_wait", "Waiting time of the served requests",
        lambda ax: _draw_hist(ax, served["wait_s"].to_numpy(float), "waiting time", "tab:orange",
                              c.get("omega_w_s")),
        f"{len(served)} served requests; dashed: Ω_w")
    add("dash_detour", "Detour of the served requests",
        lambda ax: _draw_hist(ax, served["detour_s"].to_numpy(float),
                              "detour (in-vehicle − direct time)", "tab:purple", None),
        f"{len(served)} served requests")
    try:
        net = data.network(run_dir)
    except (FileNotFoundError, ValueError, KeyError, OSError) as exc:
        net = None
        missing("dash_rejections", "Map of the rejections", f"the run's network is unreadable "
                                                            f"({exc})")
    if net is not None:
        add("dash_rejections", "Map of the rejections",
            lambda ax: _draw_rejections(ax, net, req),
            "dot at the origin node of the rejected requests, size and colour by count")
        add("dash_reason_map", "Map of the rejection reasons",
            lambda ax: _draw_reason_map(ax, net, req), "origin node of every rejected request, "
            "coloured by its reason")
        _rate_panels(data, run_dir, net, req, delta, horizon, int(s.get("seed") or 1), add, missing)
    grid = _grid_png(draws, out / "dashboard.png", dpi,
                     title=f"{s.get('scenario', '')}: run {Path(run_dir).name}")
    page = _write_html(out / "dashboard.html", s, run_dir, panels, grid)
    return Dashboard(page, grid, panels)


def _rate_panels(data, run_dir, net, req, delta, horizon, seed, add, missing) -> None:
    title = "Generation rate"
    try:
        zones = data.zones(run_dir)
    except (ValueError, FileNotFoundError) as exc:
        missing("dash_genrates", "Generation rates", f"no zones ({exc})")
        return
    from .figures import zone_warning

    warn = zone_warning(zones)
    at = (horizon // delta) * delta
    rates = generation_rates(net, req, zones, delta_s=delta, at_s=at, seed=seed)
    names = {"gen_b": "Gen_B (basic)", "gen_s": "Gen_S (smooth)", "gen_pf": "Gen_PF (particle "
                                                                            "filter)"}
    for name, values in rates.items():
        add(f"dash_rate_{name}", f"{title} {names[name]}",
            lambda ax, v=values, n=name: _draw_rate(
                ax, net, v, f"{names[n]}, last epoch t = {at:g} s"
                + (f"\nWARNING: {warn}" if warn and n == "gen_pf" else "")),
            f"the run's requests fed every δ = {delta:g} s into the project's {name} model"
            + (f" on {zones.n_zones} zones; the paper's fourth rate, Gen_H, needs past days "
               "(rates.history_files) and is left out" if name == "gen_pf" else "")
            + (f"; WARNING: {warn}" if warn and name == "gen_pf" else ""))
    path = Path(run_dir) / "rates.parquet"
    if path.is_file():
        from ..rates.record import rates_at, read_rates

        frame, meta = read_rates(path)
        if not frame.empty:
            last = int(frame["epoch"].max())
            when = float(frame.loc[frame["epoch"] == last, "time"].iloc[0])
            v = rates_at(frame, last, net.n_nodes)
            add("dash_rate_run", f"The run's own rate ({meta.get('rate', '?')})",
                lambda ax: _draw_rate(ax, net, v, f"{meta.get('rate', '?')} used by the run, "
                                      f"t = {when:g} s"),
                "rates.parquet: the rate the anticipation used, last recorded epoch")


def _grid_png(draws: list, path: Path, dpi: int, title: str) -> Path | None:
    """All panels on one figure (3 columns)."""
    if not draws:
        return None
    from matplotlib.figure import Figure

    cols = 3
    rows = -(-len(draws) // cols)
    fig = Figure(figsize=(5.0 * cols, 3.8 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax, (panel, fn) in zip(axes, draws, strict=False):
        fn(ax)
        ax.set_title(panel.title if not ax.get_title() else f"{panel.title}\n{ax.get_title()}",
                     fontsize=8)
    for ax in axes[len(draws):]:
        ax.set_visible(False)
    fig.suptitle(title, fontsize=10)
    fig.savefig(path, dpi=dpi)
    return path


KPI_ROWS = (
    ("requests", "requests"), ("served", "served"), ("rejected", "rejected"),
    ("rejection_rate", "rejection rate"), ("mean_wait_s", "mean wait (s)"),
    ("mean_detour_s", "mean detour (s)"), ("mean_delay_s", "mean delay (s)"),
    ("vht_h", "VHT (h)"), ("users_cost", "users' cost ($/request)"),
    ("aposteriori_cost", "a-posteriori cost ($)"),
)


def _write_html(path: Path, s: dict, run_dir: str, panels: list[Panel], grid: Path | None) -> Path:
    e = html.escape
    rows = "".join(
        f"<tr><td>{e(lab)}</td><td>{e(_fmt(s.get(k)))}</td></tr>" for k, lab in KPI_ROWS if k in s
    )
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        f"<title>sumo_ridepool run {e(str(s.get('scenario', '')))}</title>",
        "<style>body{font-family:sans-serif;margin:1em}figure{display:inline-block;"
        "width:31%;min-width:320px;vertical-align:top;margin:.5em}img{width:100%}"
        "figcaption{font-size:.8em;color:#444}td{padding:0 1em 0 0}</style></head><body>",
        f"<h1>Run {e(str(s.get('scenario', '')))}</h1>",
        f"<p>{e(run_dir)}: dispatcher {e(str(s.get('dispatcher', '')))}, anticipation "
        f"{e(str(s.get('anticipation', '')))}, mover {e(str(s.get('mover', '')))}, fleet "
        f"{e(str(s.get('fleet', '')))} × {e(str(s.get('capacity', '')))} seats, seed "
        f"{e(str(s.get('seed', '')))}"
        + ("" if s.get("complete", True) else " — <b>run not complete</b>") + "</p>",
        f"<table>{rows}</table>",
    ]
    for p in panels:
        if p.file is None:
            parts.append(f"<figure><b>{e(p.title)}</b><figcaption>not drawn: {e(p.note)}"
                         "</figcaption></figure>")
        else:
            parts.append(f"<figure><b>{e(p.title)}</b><img src='{e(p.file.name)}' "
                         f"alt='{e(p.title)}'>"
                         f"<figcaption>{e(p.note)}</figcaption></figure>")
    if grid is not None:
        parts.append(f"<p>All panels in one image: <a href='{e(grid.name)}'>{e(grid.name)}</a></p>")
    parts.append("</body></html>")
    path.write_text("\n".join(parts), encoding="utf-8")
    return path


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)
