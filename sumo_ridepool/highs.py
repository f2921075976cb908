"""HiGHS helpers shared by the RTV ILP and the zones ILP."""

from __future__ import annotations

import functools
import os
import sys


@functools.cache
def silence_banner() -> None:
    """Swallow the copyright banner HiGHS prints on stdout at its first use in a process.

    The banner comes from C++ (``Highs()`` construction, once per process) whatever the
    ``output_flag``; it would corrupt the JSON summary the CLI prints. Call this before any
    HiGHS model is built.
    """
    import highspy

    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no real stdout (e.g. some notebooks): nothing to protect
        highspy.Highs()
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
