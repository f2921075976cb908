#!/usr/bin/env python3
"""Mutation score per module of a mutmut run (issue 23; docs/reliability.md, "Mutation testing").

Reads the verdicts mutmut 3 keeps in ``mutants/**/*.py.meta`` and prints a Markdown table per
module: mutants in the sample, killed (a failing test, a timeout or a type-check error),
survived, no test in the selection, not checked yet, and the score killed / (killed +
survived) of the mutants the selection reaches. ``--sample GLOB`` (default: the documented
bounded run's, every mutant whose number ends in 5) restricts the table to the mutants
``mutmut run GLOB`` ran; ``--survivors`` lists the survivors' names (``mutmut show NAME``
prints one).

Usage::

    python tools/mutation_score.py [--sample "*__mutmut_*5"] [--survivors]
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import sys
from collections import Counter
from pathlib import Path

#: the documented bounded run: about one mutant in ten, fixed by its number
SAMPLE = "*__mutmut_*5"
KILLED = {1, 3, 36, 37, -24, 24, 152, 255}
NO_TESTS = {5, 33}


def verdicts(root: Path, sample: str) -> dict[str, dict[str, int | None]]:
    """``module -> {mutant name: exit code}`` of the mutants matching ``sample``."""
    out: dict[str, dict[str, int | None]] = {}
    for meta in sorted(root.glob("**/*.py.meta")):
        data = json.loads(meta.read_text())
        module = str(meta.relative_to(root))[: -len(".py.meta")].replace("/", ".")
        codes = {k: v for k, v in data.get("exit_code_by_key", {}).items()
                 if fnmatch.fnmatch(k, sample)}
        if codes:
            out[module] = codes
    return out


def table(by_module: dict[str, dict[str, int | None]]) -> str:
    """The Markdown table (one row per module, then the total)."""
    lines = ["| module | mutants | killed | survived | no test | not checked | score |",
             "|---|---|---|---|---|---|---|"]
    total: Counter[str] = Counter()
    for module, codes in by_module.items():
        c: Counter[str] = Counter()
        for code in codes.values():
            c["killed" if code in KILLED else "survived" if code == 0 else
              "no test" if code in NO_TESTS else "not checked" if code is None else "other"] += 1
        c["mutants"] = len(codes)
        total.update(c)
        lines.append(_row(module, c))
    lines.append(_row("**all**", total))
    return "\n".join(lines)


def _row(name: str, c: Counter[str]) -> str:
    reached = c["killed"] + c["survived"]
    score = f"{100 * c['killed'] / reached:.0f} %" if reached else "–"
    return (f"| {name} | {c['mutants']} | {c['killed']} | {c['survived']} | {c['no test']} "
            f"| {c['not checked'] + c['other']} | {score} |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mutants", type=Path, default=Path("mutants"),
                    help="mutmut's folder (default: ./mutants)")
    ap.add_argument("--sample", default=SAMPLE, help="mutant names (fnmatch), as given to "
                                                     "mutmut run")
    ap.add_argument("--survivors", action="store_true", help="also list the survivors")
    args = ap.parse_args(argv)
    if not args.mutants.is_dir():
        print(f"error: {args.mutants} does not exist (run mutmut first)", file=sys.stderr)
        return 2
    by_module = verdicts(args.mutants, args.sample)
    print(table(by_module))
    if args.survivors:
        for codes in by_module.values():
            for name, code in codes.items():
                if code == 0:
                    print(name)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
