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

Turns
-----
A node matrix assumes that every movement at a junction is allowed. Where SUMO does not connect
an edge ``a`` to an edge ``b`` leaving the same junction (a turn ban, a missing U-turn),
``load_network(turn_aware=True)`` splits that junction (:func:`split_junctions`): the edges
entering it end at *entry nodes* (one per group of entering edges with the same allowed exits),
the edges leaving it start at *exit nodes* (one per group with the same allowed entries), and a
zero-time *junction arc* joins an entry node to an exit node exactly when the movement is
allowed. The node matrix of that graph is the exact line-graph (edge x edge) shortest time,
what SUMO's router finds, with the loc_time formula above unchanged. Junctions without a
missing turn are not touched, so a network without turn bans is the same either way. Junction
arcs are not edges: paths skip them.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import logging
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

log = logging.getLogger(__name__)

CACHE_VERSION = 5  # 4: meta (network hash, settings, array checksum); 5: junction arcs


def cache_dir() -> Path:
    """Return the on-disk cache folder (``$SUMO_RIDEPOOL_CACHE`` or ``~/.cache/sumo_ridepool``;
    :mod:`sumo_ridepool.cache` lists, cleans and bounds it)."""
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
    missing_turns
        ``(k, 2)`` edge pairs ``(a, b)`` with ``to(a) == from(b)`` (at the junction) that SUMO
        does not connect.
    arc_from, arc_to
        Junction arcs of split junctions (zero time, no SUMO edge; see the module docstring):
        empty unless the network was built turn-aware.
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
    arc_from: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int32))
    arc_to: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int32))
    _edge_index: dict[str, int] = field(default_factory=dict, repr=False)
    _best_edge: dict[tuple[int, int], int] = field(default_factory=dict, repr=False)
    _missing: set = field(default_factory=set, repr=False)
    _sumo_net: object = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self._edge_index = {e: i for i, e in enumerate(self.edge_ids)}
        self.arc_from = np.asarray(self.arc_from, dtype=np.int32)
        self.arc_to = np.asarray(self.arc_to, dtype=np.int32)
        self.update_best_edges()
        self._missing = set(map(tuple, self.missing_turns.tolist()))

    def update_best_edges(self) -> None:
        """Recompute the fastest edge of every node pair (after the edge times changed)."""
        best: dict[tuple[int, int], int] = {}
        pairs = zip(self.edge_from.tolist(), self.edge_to.tolist(), strict=True)
        for i, (u, w) in enumerate(pairs):
            k = (u, w)
            if k not in best or self.edge_time[i] < self.edge_time[best[k]]:
                best[k] = i
        self._best_edge.clear()
        self._best_edge.update(best)

    def turn_allowed(self, a: int, b: int) -> bool:
        """Whether SUMO has a connection from edge ``a`` to edge ``b`` (``to(a) == from(b)``).

        Pairs SUMO does not connect are listed in ``missing_turns``. A turn-aware network's
        paths never use one; otherwise the node matrix assumes every turn at a node is allowed
        and the adapter routes around them with SUMO's router.
        """
        return (a, b) not in self._missing

    @property
    def turn_aware(self) -> bool:
        """Whether junctions with missing turns were split (the matrix respects every turn)."""
        return len(self.arc_from) > 0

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
        edges = self.node_path_edges(nodes)
        edges.append(b)
        return edges

    def node_path_edges(self, nodes: list[int]) -> list[int]:
        """Edges along a node path (the fastest edge of each step; junction arcs skipped)."""
        best = self._best_edge
        return [best[p] for p in itertools.pairwise(nodes) if p in best]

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
        f = np.concatenate([self.edge_from, self.arc_from])
        t = np.concatenate([self.edge_to, self.arc_to])
        adj = csr_matrix((np.ones(len(f)), (f, t)), shape=(n, n))
        _, labels = connected_components(adj, directed=True, connection="strong")
        big = np.bincount(labels).argmax()
        ok = (labels[self.edge_from] == big) & (labels[self.edge_to] == big)
        return np.flatnonzero(ok)


def all_pairs(
    n: int, edge_from: np.ndarray, edge_to: np.ndarray, edge_time: np.ndarray, *,
    arc_from: np.ndarray | None = None, arc_to: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """All-pairs shortest travel times and predecessors with scipy's Dijkstra.

    Parallel edges keep their minimum time (``csr_matrix`` would sum duplicates). Junction
    arcs (``arc_from``/``arc_to``, see :func:`split_junctions`) take exactly zero time (an
    explicitly stored zero is an arc for scipy's csgraph); they never share a node pair with
    an edge (they leave entry nodes, which no edge leaves).
    """
    order = np.lexsort((edge_time, edge_to, edge_from))
    f, t, w = edge_from[order], edge_to[order], edge_time[order]
    first = np.ones(len(f), dtype=bool)
    first[1:] = (f[1:] != f[:-1]) | (t[1:] != t[:-1])
    # zero-time edges would vanish from a sparse matrix: give them a tiny positive weight
    w = np.maximum(w[first].astype(np.float64), 1e-6)
    f, t = f[first], t[first]
    if arc_from is not None and len(arc_from):
        f = np.concatenate([f, np.asarray(arc_from, dtype=f.dtype)])
        t = np.concatenate([t, np.asarray(arc_to, dtype=t.dtype)])
        w = np.concatenate([w, np.zeros(len(arc_from))])
    graph = csr_matrix((w, (f, t)), shape=(n, n))
    dist, pred = dijkstra(graph, directed=True, return_predecessors=True)
    return dist.astype(np.float32), pred.astype(np.int32)


@dataclass(frozen=True, slots=True)
class SplitGraph:
    """A graph whose junctions with missing turns are split (:func:`split_junctions`)."""

    node_ids: list[str]
    node_xy: np.ndarray
    edge_from: np.ndarray
    edge_to: np.ndarray
    arc_from: np.ndarray
    arc_to: np.ndarray


def split_junctions(
    node_ids: list[str],
    node_xy: np.ndarray,
    edge_from: np.ndarray,
    edge_to: np.ndarray,
    missing_turns: np.ndarray,
) -> SplitGraph:
    """Split every junction with a missing turn into entry and exit nodes (module docstring).

    At a junction ``J`` with entering edges ``I`` and leaving edges ``O``, the entering edges
    are grouped by the set of leaving edges they may turn into and the leaving edges by the set
    of entering edges that may turn into them; each group gets one node. A junction arc joins
    an entry group to an exit group when its movements are allowed (all or none of a pair of
    groups are, by construction). The first entry node keeps ``J``'s number and id, the others
    are appended (ids ``J#in1``, ``J#out0``, ...) at ``J``'s coordinates. Junctions without a
    missing turn keep their node.

    Parameters
    ----------
    node_ids, node_xy, edge_from, edge_to
        The junction graph.
    missing_turns
        ``(k, 2)`` edge pairs ``(a, b)``, ``edge_to[a] == edge_from[b]``, that are not allowed.

    Raises
    ------
    ValueError
        If a pair's edges do not meet at one junction.
    """
    ef = np.array(edge_from, dtype=np.int32)
    et = np.array(edge_to, dtype=np.int32)
    ids, xy = list(node_ids), [tuple(p) for p in np.asarray(node_xy, dtype=np.float64)]
    banned = {(int(a), int(b)) for a, b in np.asarray(missing_turns).reshape(-1, 2)}
    for a, b in banned:
        if edge_to[a] != edge_from[b]:
            msg = f"missing turn ({a}, {b}): edge {a} does not end where edge {b} starts"
            raise ValueError(msg)
    af: list[int] = []
    at: list[int] = []
    for j in sorted({int(edge_to[a]) for a, _ in banned}):
        ins = np.flatnonzero(np.asarray(edge_to) == j).tolist()
        outs = np.flatnonzero(np.asarray(edge_from) == j).tolist()
        exits = {a: frozenset(b for b in outs if (a, b) not in banned) for a in ins}
        entries = {b: frozenset(a for a in ins if (a, b) not in banned) for b in outs}
        in_group: dict[frozenset, int] = {}
        for a in ins:  # in edge order: deterministic numbering
            if exits[a] not in in_group:
                k = len(in_group)
                in_group[exits[a]] = j if k == 0 else len(ids)
                if k:
                    ids.append(f"{ids[j]}#in{k}")
                    xy.append(xy[j])
            et[a] = in_group[exits[a]]
        out_group: dict[frozenset, int] = {}
        out_rep: dict[int, int] = {}
        for b in outs:
            if entries[b] not in out_group:
                out_group[entries[b]] = len(ids)
                out_rep[len(ids)] = b
                ids.append(f"{ids[j]}#out{len(out_group) - 1}")
                xy.append(xy[j])
            ef[b] = out_group[entries[b]]
        for allowed, u in in_group.items():
            for w, b in out_rep.items():
                if b in allowed:
                    af.append(u)
                    at.append(w)
    return SplitGraph(ids, np.array(xy, dtype=np.float64).reshape(-1, 2), ef, et,
                      np.array(af, dtype=np.int32), np.array(at, dtype=np.int32))


def from_arrays(
    node_ids: list[str],
    node_xy: np.ndarray,
    edge_ids: list[str],
    edge_from: ArrayLike,
    edge_to: ArrayLike,
    edge_time: ArrayLike,
    edge_length: ArrayLike | None = None,
    *,
    missing_turns: np.ndarray | list | None = None,
    turn_aware: bool = False,
) -> RoadNetwork:
    """Build a :class:`RoadNetwork` from plain arrays (tests, synthetic graphs).

    ``missing_turns``: edge pairs ``(a, b)`` meeting at a junction that are not allowed; with
    ``turn_aware`` their junctions are split (:func:`split_junctions`) so the matrix respects
    them, else they are only recorded (:meth:`RoadNetwork.turn_allowed`).
    """
    edge_from = np.asarray(edge_from, dtype=np.int32)
    edge_to = np.asarray(edge_to, dtype=np.int32)
    edge_time = np.asarray(edge_time, dtype=np.float32)
    missing = np.asarray(missing_turns if missing_turns is not None else [],
                         dtype=np.int32).reshape(-1, 2)
    if edge_length is None:
        edge_length = edge_time * 10.0
    node_ids, node_xy = list(node_ids), np.asarray(node_xy, dtype=np.float64)
    arc_from = arc_to = np.zeros(0, dtype=np.int32)
    if turn_aware and len(missing):
        g = split_junctions(node_ids, node_xy, edge_from, edge_to, missing)
        node_ids, node_xy, edge_from, edge_to = g.node_ids, g.node_xy, g.edge_from, g.edge_to
        arc_from, arc_to = g.arc_from, g.arc_to
    times, pred = all_pairs(len(node_ids), edge_from, edge_to, edge_time,
                            arc_from=arc_from, arc_to=arc_to)
    return RoadNetwork(
        node_ids=node_ids,
        node_xy=node_xy,
        edge_ids=list(edge_ids),
        edge_from=edge_from,
        edge_to=edge_to,
        edge_time=edge_time,
        edge_length=np.asarray(edge_length, dtype=np.float32),
        times=times,
        predecessors=pred,
        missing_turns=missing,
        arc_from=arc_from,
        arc_to=arc_to,
    )


def _missing_turns(sumo_net: Any, edge_ids: list[str], *, vclass: str,
                   turn_aware: bool) -> list[tuple[int, int]]:
    """Pairs of used edges meeting at a node that SUMO does not connect (for ``vclass`` if
    ``turn_aware``: a connection counts if ``vclass`` may use both of its lanes)."""
    index = {e: i for i, e in enumerate(edge_ids)}
    missing = []
    for edge in sumo_net.getEdges(withInternal=False):
        a = index.get(edge.getID())
        if a is None:
            continue
        if turn_aware:
            outs = {o.getID() for o, conns in edge.getOutgoing().items()
                    if any(c.getFromLane().allows(vclass) and c.getToLane().allows(vclass)
                           for c in conns)}
        else:
            outs = {o.getID() for o in edge.getOutgoing()}
        for o in edge.getToNode().getOutgoing():
            b = index.get(o.getID())
            if b is not None and o.getID() not in outs:
                missing.append((a, b))
    return missing


def load_network(
    net_file: str | Path,
    *,
    vclass: str = "passenger",
    time_factor: float = 1.0,
    edge_penalty_s: float = 0.0,
    turn_aware: bool = False,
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
    turn_aware
        Split the junctions where SUMO does not connect two edges for ``vclass`` (no
        connection from a lane ``vclass`` may use to one it may use), so the matrix never
        turns where SUMO cannot (module docstring). Default: every movement at a junction is
        assumed allowed and only the edge pairs without any connection are recorded.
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
                "edge_penalty_s": float(edge_penalty_s), "turn_aware": bool(turn_aware)}
    key = json.dumps([CACHE_VERSION, net_hash, vclass, float(time_factor), float(edge_penalty_s),
                      bool(turn_aware)])
    cache_file = cache_dir() / f"net-{hashlib.sha256(key.encode()).hexdigest()[:20]}.npz"
    if use_cache and cache_file.is_file():
        net = _read_cache(cache_file, net_file, net_hash, settings)
        if net is not None:
            from .cache import touch

            touch(cache_file)  # last use: the cache evicts the least recently used first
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
    missing = _missing_turns(sumo_net, edge_ids, vclass=vclass, turn_aware=turn_aware)
    net = from_arrays(node_ids, np.array(node_xy), edge_ids, ef, et, tt, ln,
                      missing_turns=missing, turn_aware=turn_aware)
    net.net_file = net_file
    net._sumo_net = sumo_net
    if missing and turn_aware:
        log.info("%s: %d turns between edges of one junction are not connected in SUMO for "
                 "%s; %d junction arcs make the matrix respect them (%d nodes)",
                 net_file.name, len(missing), vclass, len(net.arc_from), net.n_nodes)
    elif missing:
        log.warning("%s: %d turns between edges of one node are not connected in SUMO; "
                    "matrix times ignore them, the SUMO adapter routes around them "
                    "(network.turn_aware = true respects them)", net_file.name, len(missing))
    if use_cache:
        _write_cache(cache_file, net, net_hash, settings)
    return net


#: Arrays of a cached network (``times`` and ``predecessors`` are the expensive ones).
CACHE_ARRAYS = ("node_ids", "node_xy", "edge_ids", "edge_from", "edge_to", "edge_time",
                "edge_length", "times", "predecessors", "missing_turns", "arc_from", "arc_to")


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
        "arc_from": net.arc_from, "arc_to": net.arc_to,
    }
    # net_file: what `cache list` shows (not checked: the hash is)
    meta = {"version": CACHE_VERSION, "net_hash": net_hash, "settings": settings,
            "checksum": _checksum(arrays), "net_file": str(net.net_file)}
    tmp = cache_file.with_suffix(f".{os.getpid()}.tmp.npz")  # parallel runs never share it
    try:
        # numpy's stub types **kwds as the allow_pickle flag; the arrays are keyword arrays
        np.savez(tmp, meta=np.array(json.dumps(meta)), **arrays)  # type: ignore[arg-type]
        os.replace(tmp, cache_file)
    except OSError as exc:  # a full or read-only cache folder costs time, not the run
        log.warning("could not write the network cache %s (%s)", cache_file, exc)
        tmp.unlink(missing_ok=True)
        return
    from .cache import enforce_limit

    enforce_limit(keep=cache_file, root=cache_file.parent)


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
            missing_turns=arrays["missing_turns"], arc_from=arrays["arc_from"],
            arc_to=arrays["arc_to"],
        )
    except Exception as exc:  # noqa: BLE001 - inconsistent arrays: rebuild
        log.warning("rebuilding the network cache %s: inconsistent (%s)", cache_file, exc)
        return None
