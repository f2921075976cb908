"""Where the project's data sets are looked for: ``$SUMO_RIDEPOOL_DATA``, the per-user data
folder, then ``../shared/data`` next to a checkout.

A leaf module (standard library and platformdirs only) so that the recipes
(:mod:`sumo_ridepool.cities.common`), the data sets (:mod:`sumo_ridepool.datasets`) and the
code version (:mod:`sumo_ridepool.version`) share it without importing each other.
"""

from __future__ import annotations

import os
from pathlib import Path

#: Environment variable naming the shared data folder.
DATA_ENV = "SUMO_RIDEPOOL_DATA"


def repo_root() -> Path:
    """Folder that holds the ``sumo_ridepool`` package (the repository root in a checkout)."""
    return Path(__file__).resolve().parents[1]


def checkout_root() -> Path | None:
    """The repository root when the package runs from a checkout (``pyproject.toml`` next
    to the package), else ``None`` (an installed package: the folder above it is the
    installation's, never a data location)."""
    root = repo_root()
    return root if (root / "pyproject.toml").is_file() and (root / "scenarios").is_dir() else None


def user_data_root() -> Path:
    """The per-user data folder (``platformdirs.user_data_dir``, e.g.
    ``~/.local/share/sumo_ridepool/data`` on Linux; ``$XDG_DATA_HOME`` moves it)."""
    import platformdirs

    return Path(platformdirs.user_data_dir("sumo_ridepool", appauthor=False)) / "data"


def data_root_candidates() -> list[tuple[str, Path]]:
    """Where the shared data folder is looked for, in order: ``(how, folder)``.

    ``$SUMO_RIDEPOOL_DATA`` (only it when set), else the per-user data folder, then
    ``../shared/data`` next to a checkout (not for an installed package).
    """
    env = os.environ.get(DATA_ENV)
    if env:
        return [(f"${DATA_ENV}", Path(env).expanduser())]
    out = [("per-user data folder", user_data_root())]
    root = checkout_root()
    if root is not None:
        out.append(("../shared/data next to the checkout",
                    (root / ".." / "shared" / "data").resolve()))
    return out


def default_data_root(data_root: str | Path | None = None) -> Path:
    """Resolve the shared data folder.

    Parameters
    ----------
    data_root
        Explicit folder; ``None`` or ``""`` means ``$SUMO_RIDEPOOL_DATA`` if set, else the
        first of :func:`data_root_candidates` that holds a data set (the per-user
        data folder, then ``../shared/data`` next to a checkout), else the per-user folder
        (where ``python -m sumo_ridepool data fetch`` puts the data sets).

    Returns
    -------
    Path
        The folder (it may not exist; callers check and name the missing sub-folder).
    """
    if data_root:
        return Path(data_root).expanduser()
    candidates = data_root_candidates()
    for _how, folder in candidates:
        if _holds_data(folder):
            return folder
    return candidates[0][1]


def _holds_data(folder: Path) -> bool:
    """Whether ``folder`` has a data set: a sub-folder with a file (an empty folder left by a
    failed download does not hide ``../shared/data``)."""
    try:
        return folder.is_dir() and any(
            sub.is_dir() and any(f.is_file() for f in sub.iterdir()) for sub in folder.iterdir())
    except OSError:
        return False
