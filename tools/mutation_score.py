#!/usr/bin/env python3
"""Mutation score per module of a mutmut run (issue 23; docs/reliability.md, "Mutation testing").

Reads the verdicts mutmut 3 keeps in ``mutants/**/*.py.meta`` and prints a Markdown table per
module: the sample it used, mutants in the sample, killed (a failing test or a type-check
error), timeouts (shown apart: under load a forked test run can hang, so each one is checked
by hand), survived, no test in the selection, not checked yet, and the score killed /
(killed + survived) of the mutants the selection reaches.

The documented bounded run is a fixed, deterministic sample by mutant number (``SAMPLES``):
the mutants numbered 5, 25, 45, ... (one in twenty) for most of the core; 25, 125, 225, ...
(one in a hundred) for the modules whose survivors run the simulation or every dispatching
test (``simulation.py``, ``outputs.py``, ``costs.py``, the RTV's modules but ``_jit``,
``hooks`` and ``rebalance``, ``anticipation/plugin.py``, ``rates/factory.py`` and
``record.py``); 5, 15, 25, ... (one in ten) for the small modules measured whole at that
rate. A function with fewer mutants than the first number of its sample has none in it.
``--sample GLOB`` (repeatable) uses one sample for every module instead; ``--survivors``
lists the survivors' names (``mutmut show NAME`` prints one); ``--names`` prints the sample's
mutants not checked yet, one a line, for ``mutmut run $(...)``.

``--logs`` merges the verdicts the runs printed (``mutmut run NAME...`` ends with each named
mutant's verdict), for those ``mutants/`` forgot: mutmut resets every verdict of a function
that a test in an edited test file reached, even when tests were only added.

``--save FILE`` writes the merged verdicts of the sample as JSON (what docs/reliability.md's
table is computed from: ``docs/mutation/verdicts.json``), with ``--confirmed LOG`` (lines
``RC NAME TEST ...`` of ``MUTANT_UNDER_TEST=NAME python -m pytest TEST`` runs in ``mutants/``;
``RC = 1``: the test fails with the mutant active, i.e. kills it) and ``--equivalent FILE``
(lines ``NAME REASON``). ``--verdicts FILE`` prints the table of such a file without
``mutants/``: the score as run, the survivors killed by a new test, those shown equivalent,
those left, and the score with the new tests (killed / (reached - equivalent)); there a
timeout counts as killed (each one is checked by hand before it is saved: a mutant that
never ends, not a loaded machine).

Usage::

    python tools/mutation_score.py [--sample "*__mutmut_*5"] [--survivors] [--names]
                                   [--logs RUN.log ...]
    python tools/mutation_score.py --logs RUN.log ... --confirmed CONFIRM.log \\
        --equivalent EQUIV.txt --save docs/mutation/verdicts.json
    python tools/mutation_score.py --verdicts docs/mutation/verdicts.json [--survivors]
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import re
import sys
from collections import Counter
from pathlib import Path

#: about one mutant in ten (numbers 5, 15, 25, ...), fixed by its number
SAMPLE = ("*__mutmut_*5",)
#: one in twenty (5, 25, 45, ...), for modules whose survivors run the simulation tests
MID = ("*__mutmut_5", "*__mutmut_*[02468]5")
#: one in a hundred (25, 125, ...), for the modules whose survivors run every dispatching
#: test (~35-55 s each)
SPARSE = ("*__mutmut_*25",)
#: (module prefix, sample) in order; the first that matches decides, else MID
SAMPLES = (
    ("sumo_ridepool.rates.cli", SAMPLE), ("sumo_ridepool.rates.historical", SAMPLE),
    ("sumo_ridepool.anticipation.nodes", SAMPLE), ("sumo_ridepool.dispatch.rtv._jit", SAMPLE),
    ("sumo_ridepool.dispatch.rtv.hooks", MID), ("sumo_ridepool.dispatch.rtv.rebalance", MID),
    ("sumo_ridepool.dispatch.rtv.", SPARSE), ("sumo_ridepool.simulation", SPARSE),
    ("sumo_ridepool.outputs", SPARSE), ("sumo_ridepool.costs", SPARSE),
    ("sumo_ridepool.anticipation.plugin", SPARSE), ("sumo_ridepool.rates.factory", SPARSE),
    ("sumo_ridepool.rates.record", SPARSE),
)
LABELS = {SAMPLE: "1 in 10", MID: "1 in 20", SPARSE: "1 in 100"}
KILLED = {1, 3, 37}
TIMEOUT = {36, -24, 24, 152, 255}
NO_TESTS = {5, 33}


def sample_of(module: str) -> tuple[str, ...]:
    """The documented sample (mutant-name globs) of ``module``."""
    for prefix, sample in SAMPLES:
        if module.startswith(prefix):
            return sample
    return MID


#: the verdict marks of the "Mutant results" that ``mutmut run NAME...`` prints
MARKS = {"🎉": 1, "🙁": 0, "🫥": 33, "🧙": 37, "⏰": 36}
RESULT = re.compile(r"^(\S+) (sumo_ridepool\.\S+)$")


def logged_verdicts(logs: list[Path]) -> dict[str, int]:
    """Verdicts printed by ``mutmut run NAME...`` runs, oldest log first.

    mutmut forgets every verdict of a function that a test in an edited test file reached;
    these logs keep them. A kill stands (the tests were only added to); a later verdict
    replaces an earlier one; "not checked" is not taken. A timeout is taken only where
    ``mutants/`` has no verdict (:func:`_merge`): each one is checked by hand.
    """
    out: dict[str, int] = {}
    for log in logs:
        for line in log.read_text(encoding="utf-8", errors="replace").splitlines():
            m = RESULT.match(line.strip())
            if m and m.group(1) in MARKS and out.get(m.group(2)) not in KILLED:
                out[m.group(2)] = MARKS[m.group(1)]
    return out


def _merge(stored: int | None, logged: int | None) -> int | None:
    """A kill stands (the tests were only added to); else the stored verdict, else the log's."""
    if stored in KILLED or logged in KILLED:
        return stored if stored in KILLED else logged
    return stored if stored is not None else logged


def verdicts(root: Path, sample: tuple[str, ...] | None, logged: dict[str, int] | None = None
             ) -> dict[str, tuple[tuple[str, ...], dict[str, int | None]]]:
    """``module -> (sample, {mutant name: exit code})`` of the mutants in the sample (the
    verdict in ``mutants/`` merged with the one in ``logged``, :func:`_merge`)."""
    out: dict[str, tuple[tuple[str, ...], dict[str, int | None]]] = {}
    logged = logged or {}
    for meta in sorted(root.glob("**/*.py.meta")):
        data = json.loads(meta.read_text())
        module = str(meta.relative_to(root))[: -len(".py.meta")].replace("/", ".")
        globs = sample or sample_of(module)
        codes = {k: _merge(v, logged.get(k))
                 for k, v in data.get("exit_code_by_key", {}).items()
                 if any(fnmatch.fnmatch(k, g) for g in globs)}
        if codes:
            out[module] = (globs, codes)
    return out


def _kind(code: int | None) -> str:
    if code in KILLED:
        return "killed"
    if code in TIMEOUT:
        return "timeout"
    if code == 0:
        return "survived"
    if code in NO_TESTS:
        return "no test"
    return "not checked" if code is None else "other"


def table(by_module: dict[str, tuple[tuple[str, ...], dict[str, int | None]]]) -> str:
    """The Markdown table (one row per module, then the total)."""
    lines = ["| module | sample | mutants | killed | timeout | survived | no test | not checked "
             "| score |",
             "|---|---|---|---|---|---|---|---|---|"]
    total: Counter[str] = Counter()
    for module, (globs, codes) in by_module.items():
        c: Counter[str] = Counter(_kind(code) for code in codes.values())
        c["mutants"] = len(codes)
        total.update(c)
        name = module.removeprefix("sumo_ridepool.")
        lines.append(_row(name, LABELS.get(globs, " ".join(globs)), c))
    lines.append(_row("**all**", "", total))
    return "\n".join(lines)


def _row(name: str, sample: str, c: Counter[str]) -> str:
    reached = c["killed"] + c["survived"]
    score = f"{100 * c['killed'] / reached:.0f} %" if reached else "–"
    return (f"| {name} | {sample} | {c['mutants']} | {c['killed']} | {c['timeout']} "
            f"| {c['survived']} | {c['no test']} | {c['not checked'] + c['other']} | {score} |")


#: a mutant's module: its name up to the mangled function (``.x_f`` or ``.xǁClassǁf``)
MODULE = re.compile(r"^(.+?)\.x(?:_|ǁ)")


def confirmed_kills(logs: list[Path]) -> dict[str, str]:
    """``mutant -> test`` of the lines ``1 NAME TEST ...`` (the test failed: killed)."""
    out: dict[str, str] = {}
    for log in logs:
        for line in log.read_text(encoding="utf-8").splitlines():
            parts = line.split()
            if len(parts) >= 3 and parts[0] == "1":
                out[parts[1]] = parts[2]
    return out


def equivalences(files: list[Path]) -> dict[str, str]:
    """``mutant -> reason`` of the lines ``NAME REASON`` (``#`` starts a comment line)."""
    out: dict[str, str] = {}
    for f in files:
        for line in f.read_text(encoding="utf-8").splitlines():
            if line.strip() and not line.lstrip().startswith("#"):
                name, _, reason = line.strip().partition(" ")
                out[name] = reason.strip()
    return out


def record(by_module: dict[str, tuple[tuple[str, ...], dict[str, int | None]]],
           kills: dict[str, str], equiv: dict[str, str]) -> dict[str, dict]:
    """The JSON record of the sample: ``{mutant: {"code", "killed_by"?, "equivalent"?}}``."""
    out: dict[str, dict] = {}
    for _, codes in by_module.values():
        for name, code in codes.items():
            entry: dict = {"code": code}
            if code == 0 and name in kills:
                entry["killed_by"] = kills[name]
            elif code == 0 and name in equiv:
                entry["equivalent"] = equiv[name]
            out[name] = entry
    return out


def read_record(path: Path) -> dict[str, dict]:
    """The ``mutants`` of a file written by ``--save`` (checked: a name and an int or null)."""
    data = json.loads(path.read_text(encoding="utf-8"))
    mutants = data.get("mutants") if isinstance(data, dict) else None
    if not isinstance(mutants, dict):
        msg = f"{path}: no 'mutants' object"
        raise ValueError(msg)
    for name, entry in mutants.items():
        code = entry.get("code") if isinstance(entry, dict) else "?"
        if not MODULE.match(name) or not (code is None or isinstance(code, int)):
            msg = f"{path}: bad entry {name!r}: {entry!r}"
            raise ValueError(msg)
    return mutants


def record_table(mutants: dict[str, dict]) -> str:
    """The Markdown table of a record: as run, then with the new tests and equivalences."""
    rows: dict[str, Counter[str]] = {}
    for name, entry in mutants.items():
        m = MODULE.match(name)
        assert m is not None
        c = rows.setdefault(m.group(1), Counter())
        c["mutants"] += 1
        c[_kind(entry["code"])] += 1
        if "killed_by" in entry:
            c["new"] += 1
        elif "equivalent" in entry:
            c["equivalent"] += 1
        elif entry["code"] == 0:
            c["left"] += 1
    lines = ["| module | sample | mutants | killed | survived | no test | not checked "
             "| score as run | killed by a new test | equivalent | left | with the new tests |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    total: Counter[str] = Counter()
    for module in sorted(rows):
        total.update(rows[module])
        label = LABELS.get(sample_of(module), "")
        lines.append(_record_row(module.removeprefix("sumo_ridepool."), label, rows[module]))
    lines.append(_record_row("**all**", "", total))
    return "\n".join(lines)


def _pct(num: int, den: int) -> str:
    return f"{100 * num / den:.0f} %" if den else "–"


def _record_row(name: str, sample: str, c: Counter[str]) -> str:
    killed = c["killed"] + c["timeout"]  # a timeout of a record was checked by hand: a hang
    reached = killed + c["survived"]
    after = _pct(killed + c["new"], reached - c["equivalent"])
    return (f"| {name} | {sample} | {c['mutants']} | {killed} | {c['survived']} "
            f"| {c['no test']} | {c['not checked'] + c['other']} "
            f"| {_pct(killed, reached)} | {c['new']} | {c['equivalent']} | {c['left']} "
            f"| {after} |")


def _print_record(path: Path, survivors: bool) -> int:
    try:
        mutants = read_record(path)
    except (OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(record_table(mutants))
    if survivors:
        for name, entry in mutants.items():
            if entry["code"] == 0:
                why = (f"killed by {entry['killed_by']}" if "killed_by" in entry else
                       f"equivalent: {entry['equivalent']}" if "equivalent" in entry else
                       "left")
                print(name, "--", why)
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mutants", type=Path, default=Path("mutants"),
                    help="mutmut's folder (default: ./mutants)")
    ap.add_argument("--sample", action="append", default=None,
                    help="mutant names (fnmatch), as given to mutmut run; repeatable "
                         "(default: the documented sample of each module)")
    ap.add_argument("--survivors", action="store_true", help="also list the survivors")
    ap.add_argument("--names", action="store_true",
                    help="print only the sample's mutants not checked yet")
    ap.add_argument("--logs", type=Path, nargs="*", default=[],
                    help="outputs of mutmut run NAME... (oldest first) whose verdicts fill in "
                         "what mutants/ forgot")
    ap.add_argument("--confirmed", type=Path, nargs="*", default=[],
                    help="logs of MUTANT_UNDER_TEST=NAME pytest TEST runs ('RC NAME TEST ...')")
    ap.add_argument("--equivalent", type=Path, nargs="*", default=[],
                    help="files of 'NAME REASON' lines: survivors no test can tell apart")
    ap.add_argument("--save", type=Path, default=None,
                    help="write the merged verdicts of the sample as JSON")
    ap.add_argument("--verdicts", type=Path, default=None,
                    help="print the table of a file written by --save (no mutants/ needed)")
    args = ap.parse_args(argv)
    if args.verdicts is not None:
        return _print_record(args.verdicts, args.survivors)
    if not args.mutants.is_dir():
        print(f"error: {args.mutants} does not exist (run mutmut first)", file=sys.stderr)
        return 2
    by_module = verdicts(args.mutants, tuple(args.sample) if args.sample else None,
                         logged_verdicts(args.logs))
    if args.save is not None:
        rec = record(by_module, confirmed_kills(args.confirmed), equivalences(args.equivalent))
        args.save.parent.mkdir(parents=True, exist_ok=True)
        args.save.write_text(json.dumps(
            {"about": "verdicts of the sampled mutmut run (docs/reliability.md, Mutation "
                      "testing); exit codes of mutmut 3: 1/3/37 killed, 0 survived, 33/5 no "
                      "test, null not checked", "mutants": rec},
            indent=1, ensure_ascii=False, sort_keys=True) + "\n", encoding="utf-8")
    if args.names:
        todo = [k for _, codes in by_module.values() for k, v in codes.items() if v is None]
        print("\n".join(todo))
        return 0
    print(table(by_module))
    if args.survivors:
        for _, codes in by_module.values():
            for name, code in codes.items():
                if code == 0 or code in TIMEOUT:
                    print(name, "(timeout)" if code else "")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
