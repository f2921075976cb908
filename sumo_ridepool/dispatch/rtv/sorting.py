"""Lexicographic orders of the dispatcher's arrays, by successive stable sorts.

``np.lexsort`` sorts each key with a comparison merge sort. The same order (the last key
primary, ties by position) comes from one stable ``argsort`` per key, first key first;
integer keys whose values fit in 16 bits (vehicle numbers, pool indices, trip sizes)
are sorted as ``int16``, for which numpy's stable sort is a radix sort: on the
8x Manhattan epochs (300,000 columns) the ILP's lexicographic orders take a quarter of
``np.lexsort``'s time (issue 21, eighth session in docs/results.md). Both sorts are
stable and compare values alike (NaN last), so the permutation is ``np.lexsort``'s
exactly (``tests/dispatch/rtv/test_rtv_trips.py``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

_I16 = np.iinfo(np.int16)


def lexsort(keys: Sequence[np.ndarray]) -> np.ndarray:
    """The permutation ``np.lexsort(keys)``: sorted by the last key, then the one before,
    ..., ties by position. A key ``np.arange(n)`` as the first (the tie-break by position)
    is implied and may be left out."""
    if not len(keys):
        msg = "lexsort needs at least one key"
        raise ValueError(msg)
    n = len(keys[0])
    order = np.arange(n, dtype=np.intp)
    for k in keys:
        v = np.asarray(k)
        if len(v) != n:
            msg = f"lexsort keys differ in length ({len(v)} != {n})"
            raise ValueError(msg)
        v = v[order]
        if n and v.dtype.kind in "iu" and _I16.min <= v.min() and v.max() <= _I16.max:
            v = v.astype(np.int16)
        order = order[np.argsort(v, kind="stable")]
    return order
