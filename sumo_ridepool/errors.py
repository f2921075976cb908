"""Errors that report a problem with the user's input or machine, not a bug.

The command line prints these as one ``error: ...`` line and exits 2; any other exception
(``KeyError``, ``TypeError``, a plain ``RuntimeError`` ...) is a bug: traceback, exit 1.

- :class:`ValueError` (and :class:`ConfigError`, a ``ValueError``):
  a bad setting, file content or value, raised on purpose with a message naming it.
- :class:`OSError`: a file or folder that is missing, unreadable or not writable.
- :class:`ToolError`: an external program (SUMO, sumo-gui, netconvert, netgenerate,
  osmium, Xvfb) is missing or failed on the input it was given.
"""

from __future__ import annotations


class ConfigError(ValueError):
    """A setting is missing, unknown, of the wrong type or impossible (names file and key)."""


class ToolError(RuntimeError):
    """An external program is missing or failed on the input it was given (log named)."""


#: What ``python -m sumo_ridepool`` reports as one line with exit code 2.
USER_ERRORS: tuple[type[BaseException], ...] = (ValueError, OSError, ToolError)
