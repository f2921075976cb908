"""Optional numba: ``njit`` compiles with numba when it is importable, else returns the function.

The kernels are written in the subset of Python that numba compiles, so the pure-Python
fallback runs the very same source and gives identical results (only slower). A compiled
function keeps its Python source as ``.py_func``; :func:`pure` returns it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from types import ModuleType
from typing import Any, TypeVar, cast

F = TypeVar("F", bound=Callable)

_numba: Any
try:  # pragma: no cover - depends on the environment
    import numba as _numba

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    _numba = None
    HAVE_NUMBA = False


def njit(func: F) -> F:
    """Compile ``func`` with ``numba.njit(cache=True)`` if numba is available."""
    if _numba is None:
        return func
    return cast(F, _numba.njit(cache=True, nogil=True)(func))


def pure(func: Callable) -> Callable:
    """The pure-Python version of a (possibly compiled) kernel."""
    return getattr(func, "py_func", func)


def pending_compilation(modules: Iterable[ModuleType]) -> bool:
    """Whether a compiled kernel of ``modules`` has not run in this process yet: its first
    call compiles it (or loads numba's on-disk cache), which makes the first epoch slow."""
    if _numba is None:
        return False
    from numba.core.registry import CPUDispatcher

    return any(isinstance(obj, CPUDispatcher) and not obj.signatures
               for mod in modules for obj in vars(mod).values())


def rtv_kernels_pending() -> bool:
    """:func:`pending_compilation` of the RTV dispatcher's kernel modules."""
    from . import kernels, routing, rv, trips

    return pending_compilation((kernels, routing, rv, trips))
