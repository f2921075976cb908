"""Which code made a run: package version, commit and dirty flag (``summary.json``).

``code_version()`` gives ``code_version`` (the package version), ``code_commit`` (``git
rev-parse HEAD`` where the package runs from a checkout, else ``None``) and ``code_dirty``
(tracked files differ from that commit; ``None`` outside a checkout). A sweep table holds them
as columns; :func:`mixed_code` says when its finished runs come from different code, which
``report`` refuses (``--allow-mixed-code`` marks it instead) and ``paired.md`` marks.
"""

from __future__ import annotations

import shutil
import subprocess
from typing import Any

import pandas as pd

#: The ``summary.json`` fields (and sweep-table columns) naming the code of a run.
CODE_FIELDS = ("code_version", "code_commit", "code_dirty")


def _git(root: Any, *args: str) -> str | None:
    git = shutil.which("git")
    if git is None:
        return None
    try:
        proc = subprocess.run([git, "-C", str(root), *args], capture_output=True, text=True,
                              timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return proc.stdout if proc.returncode == 0 else None


def code_version() -> dict[str, Any]:
    """``{code_version, code_commit, code_dirty}`` of the running package."""
    from . import __version__
    from .cities.common import checkout_root

    root = checkout_root()
    commit = _git(root, "rev-parse", "HEAD") if root is not None else None
    dirty = None
    if commit:
        status = _git(root, "status", "--porcelain", "--untracked-files=no")
        dirty = None if status is None else bool(status.strip())
    return {"code_version": __version__, "code_commit": commit.strip() if commit else None,
            "code_dirty": dirty}


def code_label(row: Any) -> str:
    """``0.1.0 @ 1a2b3c4d5e6f (dirty)`` of a table row or summary."""
    get = row.get
    commit = get("code_commit")
    text = str(get("code_version") or "unknown version")
    if isinstance(commit, str) and commit:
        text += f" @ {commit[:12]}"
    if get("code_dirty") is True or str(get("code_dirty")).lower() == "true":
        text += " (dirty)"
    return text


def mixed_code(table: pd.DataFrame) -> str | None:
    """A message naming the code versions when the finished runs of a sweep table come from
    different code (version, commit or dirty flag; a run without the fields counts as
    ``unknown version``), else ``None``."""
    if table.empty:
        return None
    done = table[table["status"] == "done"] if "status" in table.columns else table
    if done.empty:
        return None
    labels = pd.Series([code_label(r) for _, r in done.iterrows()], index=done.index)
    groups = labels.value_counts()
    if len(groups) < 2:
        return None
    ids = done["run_id"] if "run_id" in done.columns else pd.Series(done.index, index=done.index)
    parts = []
    for label, n in groups.items():
        first = ids[labels == label].astype(str).tolist()[:3]
        parts.append(f"{label}: {n} run(s) ({', '.join(first)}{', ...' if n > 3 else ''})")
    return "the runs come from different code: " + "; ".join(parts)
