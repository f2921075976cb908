"""Strong connectivity of SUMO nets at the level SUMO drives: edges linked by connections.

A node-level strongly connected graph can still hold edges a vehicle cannot leave or reach
(a missing turn connection), so these checks use SUMO's own edge-to-edge connections.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from .common import run_tool, say, sumo_binary


def largest_scc_mask(n_nodes: int, edge_from: np.ndarray, edge_to: np.ndarray) -> np.ndarray:
    """Boolean mask of the vertices ``0..n_nodes-1`` in the largest strongly connected component."""
    adj = csr_matrix(
        (
            np.ones(len(edge_from)),
            (np.asarray(edge_from, dtype=np.int64), np.asarray(edge_to, dtype=np.int64)),
        ),
        shape=(n_nodes, n_nodes),
    )
    _, labels = connected_components(adj, directed=True, connection="strong")
    return labels == np.bincount(labels).argmax()


def sumo_edge_scc(net_file: str | Path) -> tuple[set[str], set[str]]:
    """Edge ids of a SUMO net inside / outside the largest SCC of its connections.

    Internal edges are ignored; an edge is a vertex and each connection ``a -> b`` an arc.
    """
    import sumolib

    net = sumolib.net.readNet(str(net_file), withInternal=False)
    edges = [e for e in net.getEdges(withInternal=False) if e.getFunction() != "internal"]
    index = {e.getID(): i for i, e in enumerate(edges)}
    rows, cols = [], []
    for e in edges:
        for succ in e.getOutgoing():
            j = index.get(succ.getID())
            if j is not None:
                rows.append(index[e.getID()])
                cols.append(j)
    if not edges:
        return set(), set()
    mask = largest_scc_mask(
        len(edges), np.array(rows, dtype=np.int64), np.array(cols, dtype=np.int64)
    )
    ids = [e.getID() for e in edges]
    return {i for i, m in zip(ids, mask, strict=True) if m}, {
        i for i, m in zip(ids, mask, strict=True) if not m
    }


def prune_net_to_scc(
    net_file: str | Path,
    log_file: str | Path,
    *,
    internal_links: bool = False,
    max_rounds: int = 5,
    progress: bool = True,
    tag: str = "scc",
) -> int:
    """Rewrite ``net_file`` in place keeping only its largest connection-level SCC.

    A netconvert pass on the net (``--keep-edges.input-file``) removes the other edges;
    repeated until nothing is outside (removing edges can cut further ones off).

    Returns
    -------
    int
        Number of edges removed.

    Raises
    ------
    ValueError
        If the net has no edge or it does not stabilise.
    ToolError
        If netconvert fails.
    """
    net_file = Path(net_file)
    removed = 0
    for _ in range(max_rounds):
        inside, outside = sumo_edge_scc(net_file)
        if not inside:
            msg = f"{net_file}: no edge left (empty strongly connected component)"
            raise ValueError(msg)
        if not outside:
            return removed
        say(progress, f"[{tag}] removing {len(outside)} edges outside the largest SCC")
        removed += len(outside)
        keep_file = net_file.with_name(f".{net_file.name}.{os.getpid()}.keep.txt")
        keep_file.write_text("\n".join(sorted(inside)) + "\n", encoding="utf-8")
        args = [
            sumo_binary("netconvert"),
            "--sumo-net-file",
            str(net_file),
            "--keep-edges.input-file",
            str(keep_file),
            "--output-file",
            str(net_file),
            "--remove-edges.isolated",
        ]
        if not internal_links:
            args.append("--no-internal-links")
        try:
            run_tool(args, Path(log_file), what="netconvert (SCC pass)")
        finally:
            keep_file.unlink(missing_ok=True)
    msg = f"{net_file}: the strongly connected component did not stabilise in {max_rounds} rounds"
    raise ValueError(msg)
