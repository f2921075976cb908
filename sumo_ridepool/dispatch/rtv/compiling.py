"""Whether the RTV dispatcher's numba kernels still compile in this process (progress bar)."""

from __future__ import annotations

from . import kernels, routing, rv, trips
from ._jit import pending_compilation


def rtv_kernels_pending() -> bool:
    """:func:`~._jit.pending_compilation` of the RTV dispatcher's kernel modules."""
    return pending_compilation((kernels, routing, rv, trips))
