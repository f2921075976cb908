"""Paper-ready copies of every report figure: vector PDF and SVG, and a caption file.

Next to each PNG ``X.png`` of the dashboard or the sweep report the report writes ``X.pdf`` and
``X.svg`` (the same figure without its heading: no internal label such as ``Img:…``, no
``NOTE:`` lines, no file paths; those go to the caption) and ``X.caption.txt``: what the figure
shows, its notes, the run or sweep it was drawn from and the command that drew it.
``report --vector pdf`` writes only the PDFs, ``--vector none`` no vector copy (quicker).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

#: The vector formats written beside every PNG (by default; ``report --vector`` chooses).
VECTOR_FORMATS = ("pdf", "svg")


def check_formats(formats: Sequence[str]) -> tuple[str, ...]:
    """``formats`` as a tuple, each of :data:`VECTOR_FORMATS`.

    Raises
    ------
    ValueError
        On another format.
    """
    bad = [f for f in formats if f not in VECTOR_FORMATS]
    if bad:
        msg = (f"unknown vector format(s) {', '.join(map(repr, bad))}; known: "
               f"{', '.join(VECTOR_FORMATS)} (or none)")
        raise ValueError(msg)
    return tuple(formats)


def parse_formats(text: str) -> tuple[str, ...]:
    """The formats of ``report --vector``: a comma list (``pdf,svg``), or ``none``."""
    if text.strip().lower() == "none":
        return ()
    formats = [f.strip().lower() for f in text.split(",") if f.strip()]
    if not formats:
        msg = f"no vector format in {text!r}; give {', '.join(VECTOR_FORMATS)} or none"
        raise ValueError(msg)
    return check_formats(formats)


def save_vector(fig: Any, png: Path, *, formats: Sequence[str] = VECTOR_FORMATS) -> list[Path]:
    """Save ``fig`` in each of ``formats`` (of :data:`VECTOR_FORMATS`) beside ``png``, without
    its heading (suptitle)."""
    formats = check_formats(formats)
    if not formats:
        return []
    sup = getattr(fig, "_suptitle", None)
    text = sup.get_text() if sup is not None else ""
    if sup is not None:
        sup.set_text("")
    import matplotlib as mpl

    out = []
    try:  # text stays text (editable, searchable); PDF fonts embedded as TrueType
        with mpl.rc_context({"svg.fonttype": "none", "pdf.fonttype": 42}):
            for fmt in formats:
                path = png.with_suffix(f".{fmt}")
                fig.savefig(path, format=fmt)
                out.append(path)
    finally:
        if sup is not None:
            sup.set_text(text)
    return out


def source_lines(data: Any) -> list[str]:
    """Where a report's figures come from: the run or sweep and its scenario."""
    root = Path(data.root)
    if data.kind == "run":
        run_dir = str(data.table["run_dir"].iloc[0])
        s = data.summary(run_dir)
        return [f"Run: {root.name} (scenario {s.get('scenario', '?')}, seed "
                f"{s.get('seed', '?')}, dispatcher {s.get('dispatcher', '?')}, code "
                f"{s.get('code_version', '?')} {str(s.get('code_commit') or '')[:12]})".rstrip()]
    n = len(data.table)
    return [f"Sweep: {root.name} ({n} runs; axes {', '.join(data.axes) or 'none'})"]


def write_caption(png: Path, *, title: str, notes: Sequence[str], source: Sequence[str],
                  command: str, label: str = "") -> Path:
    """Write ``png``'s caption file (``X.caption.txt``) and return it."""
    lines = [f"Figure: {title}"]
    if label:
        lines.append(f"Label: {label}")
    lines += list(source)
    lines.append(f"Command: {command}")
    lines += [f"Note: {n}" for n in notes if n]
    path = png.with_suffix(".caption.txt")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
