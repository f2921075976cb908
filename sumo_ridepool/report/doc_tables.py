"""The docs' tables regenerated from stored sweeps (``python -m sumo_ridepool doc-tables``).

A table in a markdown file is *generated* when it sits between two markers::

    <!-- table: sweep=sweeps/NAME args="--by variant --baseline variant=baseline --kpis vht_h" -->
    ... (written by this module) ...
    <!-- /table -->

``sweep`` names one or more stored sweep directories (comma-separated, relative to the
markdown file's folder, never outside it), each holding a sweep's ``sweep.csv`` (possibly
reduced to the columns the docs need) and ``sweep.json`` (see :func:`store_sweep`); ``args``
are the options of ``benchmarks/paired_table.py`` (:mod:`sumo_ridepool.batch.paired_table`,
whose statistics are :mod:`sumo_ridepool.batch.paired`'s). Everything between the markers is
replaced by that script's output for those sweeps, followed by one line naming the sweep
directory, the command that made the sweep (``command.sh`` in it), the code commit of its
runs and the equivalent ``paired_table`` command. Nothing in a marker is executed: ``args``
is parsed by the table's own argument parser, and a bad marker is an error naming the file
and line. Markers inside fenced code blocks (examples) are text, not markers.

``python -m sumo_ridepool doc-tables docs`` rewrites every marked table of ``docs/*.md``;
``--check`` rewrites nothing and exits 1 when a doc differs from what its stored sweeps give
(the test suite runs it on the real docs, so a figure cannot drift from its sweep);
``--store RUN_SWEEP docs/sweeps/NAME`` copies a finished sweep's small outputs into the docs
(:func:`store_sweep`); ``--list`` prints every table of the files with its status
(``generated``, ``historical`` when the note ``(historical: made by commit ...)`` of the tables
not yet regenerated from a stored sweep follows it within three lines, ``descriptive`` when
the comment ``<!-- descriptive table: ... -->`` precedes it (no measured figure: settings,
column meanings, a summary quoting other tables), or ``other``).
"""

from __future__ import annotations

import argparse
import json
import re
import shlex
import shutil
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ..batch import paired_table

OPEN = re.compile(r"^<!-- table:(?P<attrs>.*)-->\s*$")
CLOSE = re.compile(r"^<!-- /table -->\s*$")
#: The visible note of a table not (yet) regenerated from a stored sweep.
HISTORICAL = "(historical: made by commit"
#: The comment above a table that holds no measured figure (settings, column meanings).
DESCRIPTIVE = "<!-- descriptive table"
#: Columns of a sweep table not stored in the docs (machine paths, tracebacks, timings).
DROP_COLUMNS = ("run_dir", "worker_pid", "error", "scenario", "sumocfg", "replay_sumocfg",
                "build.data_root", "requests.file", "ran")
#: Largest stored ``sweep.csv`` (bytes); keep docs/sweeps small.
MAX_STORED_BYTES = 200_000


@dataclass(frozen=True)
class Block:
    """One marked table of a markdown file.

    Attributes
    ----------
    start, end
        Line indices (0-based) of the opening and the closing marker.
    sweeps
        The sweep directories as written in the marker (relative to the file's folder).
    args
        The ``paired_table`` options.
    """

    start: int
    end: int
    sweeps: tuple[str, ...]
    args: tuple[str, ...]


class _Parser(argparse.ArgumentParser):
    """An argument parser that raises instead of exiting (markers are data, not a CLI)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise ValueError(message)


def _table_parser() -> _Parser:
    p = _Parser(prog="paired_table", add_help=False)
    paired_table.add_table_arguments(p)
    return p


def _attrs(text: str, where: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    try:
        items = shlex.split(text)
    except ValueError as exc:
        msg = f"{where}: cannot read the table marker ({exc})"
        raise ValueError(msg) from exc
    found: dict[str, str] = {}
    for it in items:
        key, sep, value = it.partition("=")
        if not sep or key not in ("sweep", "args") or key in found:
            msg = f"{where}: table marker item {it!r}: expected sweep=DIR[,DIR] args=\"...\""
            raise ValueError(msg)
        found[key] = value
    if not found.get("sweep") or "args" not in found:
        msg = f"{where}: a table marker needs sweep=DIR and args=\"...\""
        raise ValueError(msg)
    sweeps = tuple(s for s in found["sweep"].split(",") if s)
    args = tuple(shlex.split(found["args"]))
    try:
        _table_parser().parse_args(args)
    except ValueError as exc:
        msg = f"{where}: table marker args: {exc}"
        raise ValueError(msg) from exc
    return sweeps, args


def parse(text: str, name: str = "<doc>") -> list[Block]:
    """The marked tables of a markdown text.

    Raises
    ------
    ValueError
        On a marker that cannot be read, an unclosed or nested marker, or a closing marker
        without an opening one (the message names ``name`` and the line).
    """
    blocks: list[Block] = []
    open_at: int | None = None
    attrs: tuple[tuple[str, ...], tuple[str, ...]] = ((), ())
    fenced = False
    for i, line in enumerate(text.splitlines()):
        if line.lstrip().startswith("```"):
            fenced = not fenced
        m = None if fenced else OPEN.match(line)
        if m:
            if open_at is not None:
                msg = f"{name}:{i + 1}: table marker inside the table opened at line {open_at + 1}"
                raise ValueError(msg)
            attrs = _attrs(m["attrs"], f"{name}:{i + 1}")
            open_at = i
        elif not fenced and CLOSE.match(line):
            if open_at is None:
                msg = f"{name}:{i + 1}: '<!-- /table -->' without an opening table marker"
                raise ValueError(msg)
            blocks.append(Block(open_at, i, *attrs))
            open_at = None
    if open_at is not None:
        msg = f"{name}:{open_at + 1}: table marker never closed by '<!-- /table -->'"
        raise ValueError(msg)
    return blocks


def _sweep_dir(doc: Path, rel: str) -> Path:
    """``rel`` resolved against the doc's folder; refused when it leaves that folder."""
    root = doc.resolve().parent
    path = (root / rel).resolve()
    if Path(rel).is_absolute() or not path.is_relative_to(root):
        msg = f"{doc}: sweep directory {rel!r} must be a relative path inside {root}"
        raise ValueError(msg)
    return path


def _commits(df: pd.DataFrame) -> str:
    if "code_commit" not in df.columns:
        return "unknown"
    done = df[df["status"] == "done"] if "status" in df.columns else df
    commits = sorted({str(c)[:10] for c in done["code_commit"].dropna()})
    dirty = "code_dirty" in done.columns and done["code_dirty"].astype(str).str.lower().isin(
        ["true", "1"]).any()
    text = ", ".join(commits) or "unknown"
    return text + (" (uncommitted changes)" if dirty else "")


def render_block(doc: Path, block: Block) -> str:
    """The generated text of one marked table (without its markers).

    Raises
    ------
    ValueError, OSError
        On a sweep directory outside the doc's folder, missing, or without the columns the
        table needs.
    """
    dirs = [_sweep_dir(doc, s) for s in block.sweeps]
    try:
        df = paired_table.read_sweeps(dirs)
    except FileNotFoundError as exc:
        msg = f"{doc.name}:{block.start + 1}: {exc}"
        raise FileNotFoundError(msg) from exc
    args = _table_parser().parse_args(list(block.args))
    try:
        body = paired_table.render(df, args)
    except (ValueError, KeyError) as exc:
        msg = f"{doc.name}:{block.start + 1}: {exc}"
        raise ValueError(msg) from exc
    prefix = doc.parent.name
    names = ", ".join(f"[`{prefix}/{s}`]({s}/)" for s in block.sweeps)
    made = ", ".join(f"`{prefix}/{s}/command.sh`" for s in block.sweeps)
    cmd = shlex.join(["python", "benchmarks/paired_table.py",
                      *(f"{prefix}/{s}" for s in block.sweeps), *block.args])
    return (f"{body}\n\n<sub>Generated by `python -m sumo_ridepool doc-tables {prefix}` from "
            f"the stored sweep {names} (made by {made}; code {_commits(df)}); the table is "
            f"`{cmd}`.</sub>")


def regenerate(doc: Path, text: str | None = None) -> str:
    """The doc's text with every marked table rewritten from its stored sweep."""
    doc = Path(doc)
    text = doc.read_text(encoding="utf-8") if text is None else text
    lines = text.splitlines()
    out: list[str] = []
    pos = 0
    for b in parse(text, str(doc)):
        out += lines[pos:b.start + 1]
        out += ["", *render_block(doc, b).splitlines(), ""]
        pos = b.end
    out += lines[pos:]
    return "\n".join(out) + ("\n" if text.endswith("\n") else "")


def markdown_files(paths: Sequence[Path]) -> list[Path]:
    """The ``.md`` files named, and those directly inside the folders named."""
    files: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            files += sorted(p.glob("*.md"))
        elif p.is_file():
            files.append(p)
        else:
            msg = f"{p}: no such file or folder"
            raise FileNotFoundError(msg)
    return files


def table_status(text: str) -> list[tuple[int, str]]:
    """``(line, status)`` of every markdown table of ``text`` (module docstring)."""
    lines = text.splitlines()
    inside = {i for b in parse(text) for i in range(b.start, b.end + 1)}
    found, i = [], 0
    while i < len(lines):
        if lines[i].startswith("|") and (i == 0 or not lines[i - 1].startswith("|")):
            j = i
            while j + 1 < len(lines) and lines[j + 1].startswith("|"):
                j += 1
            near = " ".join(lines[j + 1:j + 4])  # the note follows the table
            above = next((x for x in reversed(lines[:i]) if x.strip()), "")
            status = ("generated" if i in inside else
                      "historical" if HISTORICAL in near else
                      "descriptive" if above.startswith(DESCRIPTIVE) else "other")
            found.append((i + 1, status))
            i = j
        i += 1
    return found


def store_sweep(src: Path, dest: Path) -> Path:
    """Copy a finished sweep's small outputs into ``dest`` (e.g. ``docs/sweeps/NAME``).

    Writes ``sweep.csv`` (without :data:`DROP_COLUMNS`: machine paths and tracebacks),
    ``sweep.json`` (its ``scenario`` and ``paired`` reduced to file names) and ``paired.md``
    when the sweep has one; the run directories are never copied. ``command.sh`` (the command that
    made the sweep) is the caller's to write.

    Raises
    ------
    FileNotFoundError
        If ``src`` is not a sweep directory.
    ValueError
        If the reduced table is larger than :data:`MAX_STORED_BYTES`.
    """
    src, dest = Path(src), Path(dest)
    df = paired_table.read_sweeps([src])
    df = df.drop(columns=[c for c in DROP_COLUMNS if c in df.columns])
    text = df.to_csv(index=False)
    if len(text.encode()) > MAX_STORED_BYTES:
        msg = (f"{src}: the sweep table is {len(text.encode())} bytes reduced, more than "
               f"{MAX_STORED_BYTES}; store fewer runs")
        raise ValueError(msg)
    dest.mkdir(parents=True, exist_ok=True)
    (dest / "sweep.csv").write_text(text, encoding="utf-8")
    meta_file = src / "sweep.json"
    if meta_file.is_file():
        meta = json.loads(meta_file.read_text(encoding="utf-8"))
        for key in ("scenario", "paired"):  # file names, not this machine's paths
            if isinstance(meta, dict) and meta.get(key):
                meta[key] = Path(str(meta[key])).name
        (dest / "sweep.json").write_text(json.dumps(meta, indent=2, default=str) + "\n",
                                         encoding="utf-8")
    if (src / "paired.md").is_file():
        shutil.copyfile(src / "paired.md", dest / "paired.md")
    return dest


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``doc-tables``."""
    p.add_argument("paths", nargs="*", type=Path, default=[Path("docs")],
                   help="markdown files, or folders whose *.md are read (default: docs)")
    p.add_argument("--check", action="store_true",
                   help="write nothing; exit 1 if a doc differs from what its stored sweeps give")
    p.add_argument("--list", action="store_true",
                   help="print every table of the files: generated, historical or other")
    p.add_argument("--store", nargs=2, type=Path, metavar=("SWEEP_DIR", "DEST"),
                   help="copy a finished sweep's sweep.csv (reduced), sweep.json and paired.md "
                   "into DEST (e.g. docs/sweeps/NAME) and exit")


def run(args: argparse.Namespace) -> int:
    """Regenerate, check or list the docs' tables, or store a sweep (module docstring)."""
    if args.store:
        dest = store_sweep(*args.store)
        print(f"stored {args.store[0]} in {dest} (write {dest / 'command.sh'} with its command)")
        return 0
    stale = []
    for doc in markdown_files(args.paths):
        text = doc.read_text(encoding="utf-8")
        if args.list:
            for line, status in table_status(text):
                print(f"{doc}:{line}: {status}")
            continue
        new = regenerate(doc, text)
        if new == text:
            continue
        if args.check:
            stale.append(doc)
            print(f"{doc}: differs from its stored sweeps (python -m sumo_ridepool doc-tables "
                  f"{doc})", file=sys.stderr)
        else:
            doc.write_text(new, encoding="utf-8")
            print(f"rewrote {doc}")
    return 1 if stale else 0
