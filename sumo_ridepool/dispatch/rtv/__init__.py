"""Alonso-Mora RTV assignment (RV graph, trips by size, ILP, reassignment, rebalancing).

Modules: :mod:`.epoch` (pool, fixed prefixes), :mod:`.arrays` (the named tuples the compiled
kernels take), :mod:`.kernels` (route search, numba optional), :mod:`.routing` (task batches,
hook adjustment), :mod:`.rv` (RV/RR graphs, pruning), :mod:`.trips` (trips by size),
:mod:`.ilp` (assignment ILP, solvers, greedy), :mod:`.rebalance`, :mod:`.dispatcher`
(:class:`RTVDispatcher`), :mod:`.hooks` (the seam for rewards and artificial requests),
:mod:`.params` (:class:`RTVParams`).
"""

from __future__ import annotations

from .dispatcher import RTVDispatcher
from .hooks import AssignmentHooks, IdleValues, NodeAdjustment
from .params import RTVParams

__all__ = ["AssignmentHooks", "IdleValues", "NodeAdjustment", "RTVDispatcher", "RTVParams"]
