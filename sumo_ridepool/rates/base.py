"""The rate protocol shared by every generation/rejection rate (paper §4, SPEC §5).

Calling convention
------------------
A rate model is created once per run (:func:`sumo_ridepool.rates.make_rate`) and then called
once per decision epoch :math:`\\tau_i`, **before** the assignment of that epoch::

    rates = model.update(tau_i, generated, rejected)

``generated``
    Node numbers (``int`` array, repeats allowed) of the origins of the requests that
    emerged since the previous assignment (:math:`\\mathcal{R}_{e,\\tau_i}` new requests).
``rejected``
    Origin node numbers of the requests rejected **in the previous assignment**
    (:math:`Rej(\\tau_{i-1}, u)`; empty at the first epoch).

The node of a request is ``net.edge_to[origin_edge]`` (see :mod:`sumo_ridepool.network`).
The return value is a ``float64`` array of length ``n_nodes``: the rate of every node.
Generation models (``kind == "gen"``) ignore ``rejected``, rejection models ignore
``generated``; the historical model only uses ``time``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..settings import RATE_NAMES  # noqa: F401 - re-exported: the paper's seven rates


@runtime_checkable
class RateModel(Protocol):
    """A generation or rejection rate updated once per decision epoch.

    Attributes
    ----------
    name
        One of :data:`RATE_NAMES`, e.g. ``"gen_b"``.
    kind
        ``"gen"`` (uses the emerged requests) or ``"rej"`` (uses the rejected ones).
    """

    name: str
    kind: str

    def update(self, time: float, generated: np.ndarray, rejected: np.ndarray) -> np.ndarray:
        """Advance to epoch ``time`` and return the rate of every node.

        Parameters
        ----------
        time
            Decision time :math:`\\tau_i` (s, simulation clock); non-decreasing between calls.
        generated
            Origin node numbers of the requests that emerged since the last assignment.
        rejected
            Origin node numbers of the requests rejected in the previous assignment.

        Returns
        -------
        numpy.ndarray
            ``float64`` array of shape ``(n_nodes,)``.
        """
        ...


def merge_params(
    name: str, defaults: Mapping[str, Any], params: Mapping[str, Any] | None
) -> dict[str, Any]:
    """Defaults overridden by ``params``; unknown keys are an error.

    Raises
    ------
    ValueError
        If ``params`` has a key that ``defaults`` lacks.
    """
    out = dict(defaults)
    for key, value in (params or {}).items():
        if key not in defaults:
            allowed = ", ".join(sorted(defaults)) or "none"
            msg = f"rate {name!r}: unknown parameter {key!r} (allowed: {allowed})"
            raise ValueError(msg)
        out[key] = value
    return out


def positive_float(name: str, key: str, value: Any, *, allow_zero: bool = False) -> float:
    """``value`` as a finite float > 0 (or >= 0).

    Raises
    ------
    ValueError
        If the value is not a number, not finite, or out of range.
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        msg = f"rate {name!r}: parameter {key!r} must be a number, got {value!r}"
        raise ValueError(msg) from None
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        msg = f"rate {name!r}: parameter {key!r} must be finite and {bound}, got {value!r}"
        raise ValueError(msg)
    return v


def positive_int(name: str, key: str, value: Any) -> int:
    """``value`` as an int >= 1.

    Raises
    ------
    ValueError
        If the value is not an integer >= 1.
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        msg = f"rate {name!r}: parameter {key!r} must be an integer >= 1, got {value!r}"
        raise ValueError(msg)
    return int(value)


def node_array(nodes: np.ndarray | list[int] | None, n_nodes: int, what: str) -> np.ndarray:
    """Validate an array of node numbers (``None`` means empty).

    Raises
    ------
    ValueError
        If the array is not 1-D integral or holds a number outside ``[0, n_nodes)``.
    """
    if nodes is None:
        return np.zeros(0, dtype=np.int64)
    arr = np.asarray(nodes)
    if arr.size == 0:
        return np.zeros(0, dtype=np.int64)
    if arr.ndim != 1:
        msg = f"{what}: expected a 1-D array of node numbers, got shape {arr.shape}"
        raise ValueError(msg)
    if not np.issubdtype(arr.dtype, np.integer) and (
            not np.issubdtype(arr.dtype, np.floating) or not np.all(arr == np.round(arr))):
            msg = f"{what}: node numbers must be integers, got dtype {arr.dtype}"
            raise ValueError(msg)
    arr = arr.astype(np.int64)
    if arr.min() < 0 or arr.max() >= n_nodes:
        bad = arr[(arr < 0) | (arr >= n_nodes)][0]
        msg = f"{what}: node number {bad} outside [0, {n_nodes})"
        raise ValueError(msg)
    return arr


def node_counts(nodes: np.ndarray, n_nodes: int) -> np.ndarray:
    """Number of occurrences of each node number (``float64``, length ``n_nodes``)."""
    return np.bincount(nodes, minlength=n_nodes).astype(np.float64)


def check_time(name: str, last: float | None, time: float) -> float:
    """Validate that epochs do not go back in time.

    Raises
    ------
    ValueError
        If ``time`` is not finite or is earlier than ``last``.
    """
    t = float(time)
    if not np.isfinite(t):
        msg = f"rate {name!r}: epoch time must be finite, got {time!r}"
        raise ValueError(msg)
    if last is not None and t < last:
        msg = f"rate {name!r}: epoch time {t} is earlier than the previous epoch {last}"
        raise ValueError(msg)
    return t
