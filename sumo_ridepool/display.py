"""Whether sumo-gui can open a window: checked before SUMO is started.

Without a usable X display sumo-gui exits at once and TraCI keeps retrying to connect to it
for about 45 s before failing; :func:`display_problem` answers at once instead.
"""

from __future__ import annotations

import os
import re
import shutil
import sys
from pathlib import Path

from .errors import ToolError


def display_problem(display: str | None = None) -> str | None:
    """Why sumo-gui cannot open a window (``None``: it can, as far as can be told).

    Parameters
    ----------
    display
        The X display to check (default ``$DISPLAY``). Only Linux and the BSDs need one; a
        local display ``:N`` must have its socket ``/tmp/.X11-unix/XN``.
    """
    if sys.platform.startswith(("win", "darwin")):
        return None
    value = display if display is not None else os.environ.get("DISPLAY", "")
    if not value:
        if os.environ.get("WAYLAND_DISPLAY"):
            return None
        return "there is no X display (DISPLAY is not set)"
    m = re.fullmatch(r"(?:unix)?:(\d+)(?:\.\d+)?", value)
    if m and not Path(f"/tmp/.X11-unix/X{m.group(1)}").exists():
        return f"the X display {value} does not exist (no /tmp/.X11-unix/X{m.group(1)})"
    return None


def xvfb_hint(*, installed: bool | None = None) -> str:
    """How to get a virtual display here: the Xvfb binary is there, or how to install it
    (``installed``: what the caller found, default: whether ``Xvfb`` is on the PATH)."""
    if installed is None:
        installed = shutil.which("Xvfb") is not None
    if installed:
        return "Xvfb is installed: run it under a virtual display, e.g. `xvfb-run -a COMMAND`"
    return "Xvfb is not installed (Debian: `apt-get install -y xvfb`, then `xvfb-run -a COMMAND`)"


def require_display(what: str, instead: str, *, xvfb_installed: bool | None = None) -> None:
    """Raise at once when sumo-gui cannot open a window (``xvfb_installed``: as
    :func:`xvfb_hint`).

    Raises
    ------
    ToolError
        Naming the problem, ``instead`` (what to do without a display) and the virtual
        display (Xvfb) option.
    """
    problem = display_problem()
    if problem is not None:
        msg = (f"{what} needs a display and {problem}: {instead}; "
               f"or {xvfb_hint(installed=xvfb_installed)}")
        raise ToolError(msg)
