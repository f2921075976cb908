"""Road network: a SUMO ``.net.xml`` turned into the dispatcher's graph and travel-time matrix.

Locations
---------
The dispatcher places every request end and every stop on a directed SUMO edge; a stop on
edge ``e`` is at the *end* of ``e`` (``endPos`` = lane length), so it is reached exactly when
a vehicle reaches ``to(e)`` through ``e``. The travel time between two locations is therefore

``loc_time(a, b) = 0`` if ``a == b`` else ``T[to(a), from(b)] + tt(b)``,

with ``T`` the node x node shortest-path matrix (float32, seconds) and ``tt`` the edge travel
times. Unreachable pairs are ``inf``. The *node* of a location (used for rates, zones and
rewards) is ``to(e)``.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

log = logging.getLogger(__name__)

CACHE_VERSION = 4  # 4: meta (network hash, settings, array checksum)


def cache_dir() -> Path:
    """Return the on-disk cache folder (``$SUMO_RIDEPOOL_CACHE`` or ``~/.cache/sumo_ridepool``)."""
    root = os.environ.get("SUMO_RIDEPOOL_CACHE")
    path = Path(root) if root else Path.home() / ".cache" / "sumo_ridepool"
    path.mkdir(parents=True, exist_ok=True)
    return path


def file_hash(path: str | Path) -> str:
    """SHA-256 of a file's bytes (hex, first 16 characters)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()[:16]


@dataclass(eq=False)
class RoadNetwork:
    """Directed road graph with all-pairs travel times.

    Parameters
    ----------
    node_ids
        SUMO junction ids, index = node number.
    node_xy
        ``(n, 2)`` SUMO cartesian coordinates (m).
    edge_ids
        SUMO edge ids, index = edge number.
    edge_from, edge_to
        Node numbers of each edge's ends.
    edge_time
        Travel time of each edge (s) used by the dispatcher.
    edge_length
        Length of each edge (m).
    times
        ``(n, n)`` float32 shortest travel times between nodes (s), ``inf`` if unreachable.
    predecessors
        ``(n, n)`` int32 predecessor matrix of the shortest-path trees (``-9999`` none).
    net_file
        The ``.net.xml`` the network came from (``None`` for synthetic graphs).
    """

    node_ids: list[str]
    node_xy: np.ndarray
    edge_ids: list[str]
    edge_from: np.ndarray
    edge_to: np.ndarray
    edge_time: np.ndarray
    edge_length: np.ndarray
    times: np.ndarray
    predecessors: np.ndarray
    net_file: Path | None = None
    missing_turns: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int32))
    _edge_index: dict[str, int] = field(default_factory=dict, repr=False)
    _best_edge: dict[tuple[int, int], int] = field(default_factory=dict, repr=False)
    _missing: set = field(default_factory=set, repr=False)
    _sumo_net: object = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self._edge_index = {e: i for i, e in enumerate(self.edge_ids)}
        best: dict[tuple[int, int], int] = {}
        for i, (u, w) in enumerate(zip(self.edge_from.tolist(), self.edge_to.tolist())):
            k = (u, w)
            if k not in best or self.edge_time[i] < self.edge_time[best[k]]:
                best[k] = i
        self._best_edge = best
        self._missing = set(map(tuple, self.missing_turns.tolist()))

    def turn_allowed(self, a: int, b: int) -> bool:
        """Whether SUMO has a connection from edge ``a`` to edge ``b`` (``to(a) == from(b)``).

        The node matrix assumes every turn at a node is allowed; pairs SUMO does not connect
        are listed in ``missing_turns`` (the adapter routes around them with SUMO's router).
        """
        return (a, b) not in self._missing

    # ------------------------------------------------------------------ sizes and lookups
    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return len(self.node_ids)

    @property
    def n_edges(self) -> int:
        """Number of edges."""
        return len(self.edge_ids)

    def edge_index(self, edge_id: str) -> int:
        """Edge number of a SUMO edge id.

        Raises
        ------
        KeyError
            If the edge is not a usable edge of this network.
        """
        try:
            return self._edge_index[edge_id]
        except KeyError:
            msg = f"edge {edge_id!r} is not a drivable edge of {self.net_file or 'the network'}"
            raise KeyError(msg) from None

    def has_edge(self, edge_id: str) -> bool:
        """Whether ``edge_id`` is a usable edge."""
        return edge_id in self._edge_index

    def loc_node(self, edge: int | np.ndarray) -> int | np.ndarray:
        """Node of a location (the end node of its edge)."""
        return self.edge_to[edge]

    # ------------------------------------------------------------------ travel times
    def loc_time(self, a: int, b: int) -> float:
        """Travel time (s) from a stop at the end of edge ``a`` to one at the end of ``b``."""
        if a == b:
            return 0.0
        return float(self.times[self.edge_to[a], self.edge_from[b]] + self.edge_time[b])

    def loc_times(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`loc_time` (broadcasting ``a`` against ``b``)."""
        a = np.asarray(a)
        b = np.asarray(b)
        t = self.times[self.edge_to[a], self.edge_from[b]] + self.edge_time[b]
        return np.where(a == b, np.float32(0.0), t)

    # ------------------------------------------------------------------ paths
    def node_path(self, u: int, w: int) -> list[int]:
        """Nodes of the shortest path ``u -> w`` (both included); empty if unreachable."""
        if u == w:
            return [u]
        pred = self.predecessors[u]
        if pred[w] < 0:
            return []
        path = [w]
        while path[-1] != u:
            path.append(int(pred[path[-1]]))
        path.reverse()
        return path

    def path_edges(self, a: int, b: int) -> list[int]:
        """Edges driven from the end of edge ``a`` to the end of edge ``b`` (``b`` included).

        Returns ``[]`` when ``a == b`` (already there).

        Raises
        ------
        ValueError
            If ``b`` cannot be reached from ``a``.
        """
        if a == b:
            return []
        nodes = self.node_path(int(self.edge_to[a]), int(self.edge_from[b]))
        if not nodes:
            msg = f"edge {self.edge_ids[b]} is unreachable from edge {self.edge_ids[a]}"
            raise ValueError(msg)
        edges = [self._best_edge[(u, w)] for u, w in zip(nodes[:-1], nodes[1:])]
        edges.append(b)
        return edges

    # ------------------------------------------------------------------ geometry
    def sumo_net(self):
        """The sumolib net object (loaded lazily, needs ``net_file``)."""
        if self._sumo_net is None:
            if self.net_file is None:
                msg = "this network was not built from a SUMO .net.xml file"
                raise ValueError(msg)
            import sumolib

            self._sumo_net = sumolib.net.readNet(str(self.net_file), withInternal=False)
        return self._sumo_net

    def largest_scc_edges(self) -> np.ndarray:
        """Edge numbers whose both ends lie in the largest strongly connected component."""
        n = self.n_nodes
        adj = csr_matrix(
            (np.ones(self.n_edges), (self.edge_from, self.edge_to)), shape=(n, n)
        )
        _, labels = connected_components(adj, directed=True, connection="strong")
        big = np.bincount(labels).argmax()
        ok = (labels[self.edge_from] == big) & (labels[self.edge_to] == big)
        return np.flatnonzero(ok)


def all_pairs(
    n: int, edge_from: np.ndarray, edge_to: np.ndarray, edge_time: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """All-pairs shortest travel times and predecessors with scipy's Dijkstra.

    Parallel edges keep their minimum time (``csr_matrix`` would sum duplicates).
    """
    order = np.lexsort((edge_time, edge_to, edge_from))
    f, t, w = edge_from[order], edge_to[order], edge_time[order]
    first = np.ones(len(f), dtype=bool)
    first[1:] = (f[1:] != f[:-1]) | (t[1:] != t[:-1])
    # zero-time edges would vanish from a sparse matrix: give them a tiny positive weight
    w = np.maximum(w[first].astype(np.float64), 1e-6)
    graph = csr_matrix((w, (f[first], t[first])), shape=(n, n))
    dist, pred = dijkstra(graph, directed=True, return_predecessors=True)
    return dist.astype(np.float32), pred.astype(np.int32)


def from_arrays(
    node_ids: list[str],
    node_xy: np.ndarray,
    edge_ids: list[str],
    edge_from: np.ndarray,
    edge_to: np.ndarray,
    edge_time: np.ndarray,
    edge_length: np.ndarray | None = None,
) -> RoadNetwork:
    """Build a :class:`RoadNetwork` from plain arrays (tests, synthetic graphs)."""
    edge_from = np.asarray(edge_from, dtype=np.int32)
    edge_to = np.asarray(edge_to, dtype=np.int32)
    edge_time = np.asarray(edge_time, dtype=np.float32)
    if edge_length is None:
        edge_length = edge_time * 10.0
    times, pred = all_pairs(len(node_ids), edge_from, edge_to, edge_time)
    return RoadNetwork(
        node_ids=list(node_ids),
        node_xy=np.asarray(node_xy, dtype=np.float64),
        edge_ids=list(edge_ids),
        edge_from=edge_from,
        edge_to=edge_to,
        edge_time=edge_time,
        edge_length=np.asarray(edge_length, dtype=np.float32),
        times=times,
        predecessors=pred,
    )


def load_network(
    net_file: str | Path,
    *,
    vclass: str = "passenger",
    time_factor: float = 1.0,
    edge_penalty_s: float = 0.0,
    use_cache: bool = True,
) -> RoadNetwork:
    """Load a SUMO network and its travel-time matrix (cached on disk by file hash).

    Parameters
    ----------
    net_file
        Path of the ``.net.xml`` (optionally gzipped).
    vclass
        Vehicle class that must be allowed on an edge for it to be used.
    time_factor
        Multiplies every edge's free-flow time ``length / speed`` (calibration).
    edge_penalty_s
        Seconds added to every edge's time (calibration of junction/acceleration losses).
    use_cache
        Read/write the matrix cache in :func:`cache_dir`.

    Returns
    -------
    RoadNetwork

    Raises
    ------
    FileNotFoundError
        If ``net_file`` does not exist.
    ValueError
        If the network has no usable edge.
    """
    net_file = Path(net_file)
    if not net_file.is_file():
        msg = f"network file not found: {net_file}"
        raise FileNotFoundError(msg)
    net_hash = file_hash(net_file)
    settings = {"vclass": vclass, "time_factor": float(time_factor),
                "edge_penalty_s": float(edge_penalty_s)}
    key = json.dumps([CACHE_VERSION, net_hash, vclass, float(time_factor), float(edge_penalty_s)])
    cache_file = cache_dir() / f"net-{hashlib.sha256(key.encode()).hexdigest()[:20]}.npz"
    if use_cache and cache_file.is_file():
        net = _read_cache(cache_file, net_file, net_hash, settings)
        if net is not None:
            log.info("network %s loaded from cache %s", net_file.name, cache_file)
            return net
    import sumolib

    sumo_net = sumolib.net.readNet(str(net_file), withInternal=False)
    node_ids: list[str] = []
    node_index: dict[str, int] = {}
    node_xy: list[tuple[float, float]] = []
    edge_ids, ef, et, tt, ln = [], [], [], [], []
    for edge in sumo_net.getEdges(withInternal=False):
        if edge.getFunction() == "internal" or not edge.allows(vclass):
            continue
        u, w = edge.getFromNode(), edge.getToNode()
        for node in (u, w):
            if node.getID() not in node_index:
                node_index[node.getID()] = len(node_ids)
                node_ids.append(node.getID())
                node_xy.append(node.getCoord()[:2])
        length = edge.getLength()
        speed = max(edge.getSpeed(), 0.1)
        edge_ids.append(edge.getID())
        ef.append(node_index[u.getID()])
        et.append(node_index[w.getID()])
        tt.append(length / speed * time_factor + edge_penalty_s)
        ln.append(length)
    if not edge_ids:
        msg = f"{net_file}: no edge allows vehicle class {vclass!r}"
        raise ValueError(msg)
    index = {e: i for i, e in enumerate(edge_ids)}
    missing = []
    for edge in sumo_net.getEdges(withInternal=False):
        a = index.get(edge.getID())
        if a is None:
            continue
        outs = {o.getID() for o in edge.getOutgoing()}
        for o in edge.getToNode().getOutgoing():
            b = index.get(o.getID())
            if b is not None and o.getID() not in outs:
                missing.append((a, b))
    net = from_arrays(node_ids, np.array(node_xy), edge_ids, ef, et, tt, ln)
    net.net_file = net_file
    net._sumo_net = sumo_net
    net.missing_turns = np.array(missing, dtype=np.int32).reshape(-1, 2)
    net._missing = set(missing)
    if missing:
        log.warning("%s: %d turns between edges of one node are not connected in SUMO; "
                    "matrix times ignore them, the SUMO adapter routes around them",
                    net_file.name, len(missing))
    if use_cache:
        _write_cache(cache_file, net, net_hash, settings)
    return net


#: Arrays of a cached network (``times`` and ``predecessors`` are the expensive ones).
CACHE_ARRAYS = ("node_ids", "node_xy", "edge_ids", "edge_from", "edge_to", "edge_time",
                "edge_length", "times", "predecessors", "missing_turns")


def _checksum(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for name in CACHE_ARRAYS:
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _write_cache(cache_file: Path, net: RoadNetwork, net_hash: str, settings: dict) -> None:
    arrays = {
        "node_ids": np.array(net.node_ids), "node_xy": net.node_xy,
        "edge_ids": np.array(net.edge_ids), "edge_from": net.edge_from, "edge_to": net.edge_to,
        "edge_time": net.edge_time, "edge_length": net.edge_length, "times": net.times,
        "predecessors": net.predecessors, "missing_turns": net.missing_turns,
    }
    meta = {"version": CACHE_VERSION, "net_hash": net_hash, "settings": settings,
            "checksum": _checksum(arrays)}
    tmp = cache_file.with_suffix(f".{os.getpid()}.tmp.npz")  # parallel runs never share it
    try:
        np.savez(tmp, meta=np.array(json.dumps(meta)), **arrays)
        os.replace(tmp, cache_file)
    except OSError as exc:  # a full or read-only cache folder costs time, not the run
        log.warning("could not write the network cache %s (%s)", cache_file, exc)
        tmp.unlink(missing_ok=True)


def _read_cache(
    cache_file: Path, net_file: Path, net_hash: str, settings: dict
) -> RoadNetwork | None:
    """The cached network, or ``None`` (with a warning) if the cache is unreadable or not
    this network's: any read error, a different network hash or settings, or arrays whose
    checksum differs from the one stored when they were written."""
    try:
        with np.load(cache_file, allow_pickle=False) as z:
            arrays = {name: z[name] for name in CACHE_ARRAYS}
            meta = json.loads(str(z["meta"]))
    except Exception as exc:  # noqa: BLE001 - BadZipFile, EOFError, zlib/CRC errors, KeyError...
        log.warning("rebuilding the network cache %s: unreadable (%s: %s)", cache_file,
                    type(exc).__name__, exc)
        return None
    why = ""
    if not isinstance(meta, dict) or meta.get("version") != CACHE_VERSION:
        why = "another cache version"
    elif meta.get("net_hash") != net_hash:
        why = "made from another network file"
    elif meta.get("settings") != settings:
        why = f"made with other settings ({meta.get('settings')})"
    elif meta.get("checksum") != _checksum(arrays):
        why = "its arrays do not match their checksum (modified or corrupt)"
    if why:
        log.warning("rebuilding the network cache %s: %s", cache_file, why)
        return None
    try:
        return RoadNetwork(
            node_ids=arrays["node_ids"].tolist(), node_xy=arrays["node_xy"],
            edge_ids=arrays["edge_ids"].tolist(), edge_from=arrays["edge_from"],
            edge_to=arrays["edge_to"], edge_time=arrays["edge_time"],
            edge_length=arrays["edge_length"], times=arrays["times"],
            predecessors=arrays["predecessors"], net_file=net_file,
            missing_turns=arrays["missing_turns"],
        )
    except Exception as exc:  # noqa: BLE001 - inconsistent arrays: rebuild
        log.warning("rebuilding the network cache %s: inconsistent (%s)", cache_file, exc)
        return None
