"""Recording rates per epoch and drawing rate maps.

Storage
-------
:class:`RateRecorder` keeps, for every epoch, the **nonzero** entries of the rate vector as a
long table ``epoch (int32), time (float32, s), node (int32), value (float32)`` and writes it to
Parquet (:meth:`RateRecorder.write`). Zero rates are implicit, so a Gen_B hour of Manhattan
takes a few thousand rows; dense rates (Gen_S, zone rates) take ``n_nodes`` rows per epoch.
:func:`read_rates` and :func:`rates_at` give the table and one epoch's dense vector back.

Figure
------
:func:`plot_rate_map` draws the network (edges as thin grey lines between ``node_xy``) on a
dark background with every node coloured by its rate (brighter = higher), like the paper's
``Img:GenRates``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..network import RoadNetwork
from ..parquet import read_arrow
from .base import RateModel

COLUMNS = ("epoch", "time", "node", "value")


class RateRecorder:
    """Accumulate nonzero rates per epoch.

    Parameters
    ----------
    name
        Rate name stored with the table (Parquet metadata ``rate``).
    n_nodes
        Number of nodes (checked on every :meth:`record`).
    """

    def __init__(self, name: str, n_nodes: int) -> None:
        self.name = name
        self.n_nodes = int(n_nodes)
        self._parts: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        self.n_epochs = 0

    def record(self, epoch: int, time: float, rates: np.ndarray) -> None:
        """Store the nonzero entries of one epoch's rate vector.

        Raises
        ------
        ValueError
            If ``rates`` does not have length ``n_nodes``.
        """
        rates = np.asarray(rates)
        if rates.shape != (self.n_nodes,):
            msg = f"rates must have shape ({self.n_nodes},), got {rates.shape}"
            raise ValueError(msg)
        nodes = np.flatnonzero(rates).astype(np.int32)
        k = len(nodes)
        self._parts.append(
            (
                np.full(k, epoch, dtype=np.int32),
                np.full(k, time, dtype=np.float32),
                nodes,
                rates[nodes].astype(np.float32),
            )
        )
        self.n_epochs += 1

    def to_frame(self) -> pd.DataFrame:
        """The long table (columns :data:`COLUMNS`)."""
        if not self._parts:
            return pd.DataFrame(
                {
                    "epoch": np.zeros(0, np.int32),
                    "time": np.zeros(0, np.float32),
                    "node": np.zeros(0, np.int32),
                    "value": np.zeros(0, np.float32),
                }
            )
        cols = [np.concatenate([p[i] for p in self._parts]) for i in range(4)]
        return pd.DataFrame(dict(zip(COLUMNS, cols, strict=True)))

    def write(self, path: str | Path) -> Path:
        """Write the table to Parquet (metadata: ``rate``, ``n_nodes``)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        table = pa.Table.from_pandas(self.to_frame(), preserve_index=False)
        meta = dict(table.schema.metadata or {})
        meta.update({b"rate": self.name.encode(), b"n_nodes": str(self.n_nodes).encode()})
        pq.write_table(table.replace_schema_metadata(meta), path, compression="zstd")
        return path


class RecordingRate:
    """Wrap a :class:`~.base.RateModel` so that every update is also recorded.

    Parameters
    ----------
    model
        The rate model.
    n_nodes
        Number of nodes.
    """

    def __init__(self, model: RateModel, n_nodes: int) -> None:
        self.model = model
        self.name = model.name
        self.kind = model.kind
        self.recorder = RateRecorder(model.name, n_nodes)

    def update(self, time: float, generated: np.ndarray, rejected: np.ndarray) -> np.ndarray:
        """Update the wrapped model and record its output."""
        rates = self.model.update(time, generated, rejected)
        self.recorder.record(self.recorder.n_epochs, time, rates)
        return rates


def read_rates(path: str | Path) -> tuple[pd.DataFrame, dict[str, str]]:
    """Read a table written by :meth:`RateRecorder.write`; returns ``(frame, metadata)``."""
    table = read_arrow(path)  # a `k=v` folder is no column
    meta = {
        k.decode(): v.decode()
        for k, v in (table.schema.metadata or {}).items()
        if k in (b"rate", b"n_nodes")
    }
    return table.to_pandas(), meta


def rates_at(frame: pd.DataFrame, epoch: int, n_nodes: int) -> np.ndarray:
    """Dense ``float64`` rate vector of one epoch from a recorded table."""
    sel = frame[frame["epoch"] == epoch]
    out = np.zeros(n_nodes, dtype=np.float64)
    out[sel["node"].to_numpy()] = sel["value"].to_numpy(dtype=np.float64)
    return out


def plot_rate_map(
    net: RoadNetwork,
    rates: np.ndarray,
    path: str | Path,
    *,
    title: str | None = None,
    cmap: str = "inferno",
    vmax: float | None = None,
    node_size: float | None = None,
    dpi: int = 150,
) -> Path:
    """Draw the network with nodes coloured by rate and write a PNG.

    Parameters
    ----------
    net
        The network (``node_xy``, ``edge_from``, ``edge_to``).
    rates
        ``(n_nodes,)`` rate of every node at one epoch.
    path
        Output PNG.
    title
        Figure title.
    cmap
        Matplotlib colour map (dark for 0, bright for high, as in the paper).
    vmax
        Top of the colour scale (default: the maximum rate, or 1 if all are 0).
    node_size
        Marker area (default scales with the number of nodes).
    dpi
        Resolution.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    ValueError
        If ``rates`` does not have one value per node or has non-finite values.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    rates = np.asarray(rates, dtype=np.float64)
    if rates.shape != (net.n_nodes,):
        msg = f"rates must have shape ({net.n_nodes},), got {rates.shape}"
        raise ValueError(msg)
    if not np.all(np.isfinite(rates)):
        msg = "rates must be finite to be drawn"
        raise ValueError(msg)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    xy = np.asarray(net.node_xy, dtype=np.float64)
    top = float(rates.max()) if vmax is None else float(vmax)
    if top <= 0:
        top = 1.0
    size = node_size if node_size is not None else float(np.clip(4000 / net.n_nodes, 2, 40))
    fig, ax = plt.subplots(figsize=(6, 8), facecolor="black")
    ax.set_facecolor("black")
    segs = np.stack([xy[net.edge_from], xy[net.edge_to]], axis=1)
    ax.add_collection(LineCollection(segs, colors="#555555", linewidths=0.3, zorder=1))  # type: ignore[arg-type]
    order = np.argsort(rates, kind="stable")  # bright nodes on top
    sc = ax.scatter(
        xy[order, 0], xy[order, 1], c=rates[order], s=size, cmap=cmap, vmin=0.0, vmax=top,
        linewidths=0, zorder=2,
    )
    cb = fig.colorbar(sc, ax=ax, fraction=0.04, pad=0.02)
    cb.ax.yaxis.set_tick_params(color="white", labelcolor="white")
    cb.outline.set_edgecolor("white")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xticks([])
    ax.set_yticks([])
    for spine in ax.spines.values():
        spine.set_visible(False)
    if title:
        ax.set_title(title, color="white")
    fig.savefig(path, dpi=dpi, facecolor=fig.get_facecolor(), bbox_inches="tight")
    plt.close(fig)
    return path
