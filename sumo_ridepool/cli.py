"""Command line: ``python -m sumo_ridepool COMMAND [options]``.

Commands (``python -m sumo_ridepool COMMAND --help`` explains every option)::

    python -m sumo_ridepool [run] [SCENARIO.sumocfg] [--out DIR] [--preset NAME] [--set k=v ...]
    python -m sumo_ridepool zones NET.net.xml --t-max 150     # zones of the particle filter
    python -m sumo_ridepool build SCENARIO.sumocfg [--force]   # build derived files only
    python -m sumo_ridepool presets                            # named bundles (--preset NAME)
    python -m sumo_ridepool sweep SCENARIO.sumocfg --grid ...  # batch runs (Dask)
    python -m sumo_ridepool report DIR                         # figures / single-run dashboard
    python -m sumo_ridepool doc-tables docs [--check]          # the docs' tables from stored sweeps
    python -m sumo_ridepool replay RUN_DIR                     # replay a run in sumo-gui
    python -m sumo_ridepool scenarios [copy NAME DIR]          # the shipped scenarios
    python -m sumo_ridepool data [list | fetch NAME]           # the public data sets
    python -m sumo_ridepool cache [list | clean]               # the on-disk cache

``run`` is the default: ``python -m sumo_ridepool`` runs the built-in scenario and
``python -m sumo_ridepool scenarios/x.sumocfg`` runs that scenario. Progress and warnings go
through :mod:`logging` to stderr (``-v`` / ``--log-level``); a command's result goes to stdout.
"""

from __future__ import annotations

import argparse
import importlib
import json
import logging
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from .config import load_scenario
from .errors import USER_ERRORS
from .preset import available

log = logging.getLogger(__name__)

LOG_LEVELS = ("DEBUG", "INFO", "WARNING", "ERROR")


@dataclass(frozen=True)
class Command:
    """One subcommand: where its arguments and its runner live.

    Attributes
    ----------
    name
        Subcommand name.
    module
        Module holding the two functions (imported when the parser is built).
    add
        Name of the function adding the arguments to an ``ArgumentParser``.
    run
        Name of the function running the command on the parsed ``Namespace``.
    help
        One-line description (top-level help and the command's own help).
    """

    name: str
    module: str
    add: str
    run: str
    help: str


COMMANDS: tuple[Command, ...] = (
    Command("run", "sumo_ridepool.cli", "add_run_arguments", "run_main",
            "run one scenario (the default command) and print its summary"),
    Command("zones", "sumo_ridepool.rates.cli", "add_zones_arguments", "run_zones",
            "compute (once, cached) the particle-filter zones of a network"),
    Command("presets", "sumo_ridepool.cli", "add_presets_arguments", "run_presets",
            "list the shipped presets (--preset NAME) with their settings"),
    Command("build", "sumo_ridepool.cli", "add_build_arguments", "run_build",
            "build a scenario's derived files (network, requests) without running it"),
    Command("sweep", "sumo_ridepool.batch.sweep", "add_arguments", "run",
            "run a grid of scenario variants on Dask"),
    Command("report", "sumo_ridepool.report.cli", "add_arguments", "run",
            "single-run dashboard, or the paper's figures of a sweep"),
    Command("doc-tables", "sumo_ridepool.report.doc_tables", "add_arguments", "run",
            "rewrite (or --check) the docs' marked tables from their stored sweeps"),
    Command("replay", "sumo_ridepool.replay", "add_arguments", "run",
            "replay a saved run in sumo-gui (or headless)"),
    Command("scenarios", "sumo_ridepool.catalog", "add_arguments", "run",
            "list the shipped scenarios, or copy one to edit it"),
    Command("data", "sumo_ridepool.datasets", "add_arguments", "run",
            "list the public data sets, or download one (pinned checksums)"),
    Command("cache", "sumo_ridepool.cache", "add_arguments", "run",
            "list the cache (matrices, zones) or clean it"),
)
COMMAND_NAMES = tuple(c.name for c in COMMANDS)
DEFAULT_COMMAND = "run"


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of the ``run`` command."""
    p.add_argument("scenario", nargs="?", help="SUMO .sumocfg with a .toml sidecar next to it, "
                   "or the name of a shipped scenario (python -m sumo_ridepool scenarios) "
                   "(default: the built-in 12 x 12 grid scenario)")
    p.add_argument("--out", type=Path, help="run directory (default runs/<scenario>-<time>); "
                   "must be new or empty unless --overwrite")
    p.add_argument("--overwrite", action="store_true",
                   help="clear the outputs of an earlier run in --out first")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a setting (repeatable), e.g. --set fleet.size=20 "
                   "--set dispatcher.name=rtv; every key is in docs/scenario.md")
    p.add_argument("--preset", default="", metavar="NAME",
                   help="apply a shipped bundle of settings over the sidecar, under --set "
                   f"({', '.join(available())}; `python -m sumo_ridepool presets` lists them)")
    p.add_argument("--gui", action="store_true", help="run live in sumo-gui (through traci)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def add_build_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``build``."""
    p.add_argument("scenario", help="SUMO .sumocfg with a .toml sidecar next to it, or the "
                   "name of a shipped scenario")
    p.add_argument("--force", action="store_true",
                   help="rebuild the derived files even if they are up to date")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a sidecar setting (repeatable), e.g. --set build.hour=8")
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def run_build(args: argparse.Namespace) -> int:
    """Build a scenario's derived files (the recipe of ``[build]``), then check them."""
    import time

    from .catalog import resolve_scenario
    from .compose import prepare

    scn = load_scenario(resolve_scenario(args.scenario), args.overrides)
    t0 = time.perf_counter()
    if not scn.st.build.recipe:
        log.info("%s: no [build] recipe: nothing to build, checking the files", scn.name)
    prepare(scn, progress=not args.quiet, force=args.force)
    req = scn.st.requests
    what = "the taxi persons of its route files" if req.from_routes else scn.path(req.file)
    print(f"{scn.name}: network {scn.net_file} and requests {what} are ready "
          f"({time.perf_counter() - t0:.1f} s)")
    return 0


def run_main(args: argparse.Namespace) -> int:
    """Run one scenario; print its run directory (stderr) and summary (JSON on stdout)."""
    from .api import CLI_KPIS
    from .builtin import builtin_scenario
    from .catalog import resolve_scenario
    from .compose import run_scenario
    from .simulation import default_out_dir

    overrides = list(args.overrides)
    if args.gui:
        from .display import require_display

        require_display("--gui", "run without --gui (headless, in-process libsumo)")
        overrides.append("sumo.gui=true")
    preset = getattr(args, "preset", "")
    scn = (load_scenario(resolve_scenario(args.scenario), overrides, preset=preset)
           if args.scenario else builtin_scenario(overrides, preset=preset))
    out = Path(args.out) if args.out is not None else default_out_dir(scn)
    print(f"run directory: {out}", file=sys.stderr, flush=True)
    summary = run_scenario(scn, out, progress=not args.quiet, overwrite=args.overwrite)
    print(json.dumps({"run_dir": str(out), **{k: summary[k] for k in CLI_KPIS}}, indent=2))
    print(f"run directory: {out} (dashboard: python -m sumo_ridepool report {out})",
          file=sys.stderr)
    return 0


def add_presets_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``presets`` (none)."""
    p.epilog = ("A preset applies over the scenario's sidecar and under --set "
                "(sidecar < preset < --set); the files are in sumo_ridepool/presets/.")


def run_presets(_args: argparse.Namespace) -> int:
    """Print every shipped preset with its settings."""
    from .preset import describe

    print(describe())
    return 0


def add_logging_arguments(p: argparse.ArgumentParser) -> None:
    """``-v`` / ``--log-level`` (every command has them)."""
    g = p.add_argument_group("logging")
    g.add_argument("-v", "--verbose", action="count", default=0,
                   help="more log output on stderr (-v: DEBUG)")
    g.add_argument("--log-level", choices=LOG_LEVELS, type=str.upper, default="INFO",
                   help="level of sumo_ridepool's log messages on stderr (default INFO: "
                   "progress and warnings; WARNING: warnings only)")


def _unavailable(name: str, exc: ImportError) -> Callable[[argparse.Namespace], int]:
    def run(_args: argparse.Namespace) -> int:
        print(f"error: '{name}' is not available in this installation ({exc})", file=sys.stderr)
        return 2

    return run


def build_parser() -> argparse.ArgumentParser:
    """The full parser: one subparser per command of :data:`COMMANDS`.

    Commands whose module cannot be imported (a missing optional dependency) still parse
    their name and report the missing module when run.
    """
    parser = argparse.ArgumentParser(
        prog="python -m sumo_ridepool",
        description="Ridepooling microsimulation on SUMO. Without a command (or with a "
        "scenario path first) the 'run' command is used.",
        epilog="python -m sumo_ridepool COMMAND --help explains every option of a command.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    for cmd in COMMANDS:
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.help,
                           prog=f"python -m sumo_ridepool {cmd.name}")
        try:
            mod = importlib.import_module(cmd.module)
        except ImportError as exc:
            p.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
            p.set_defaults(runner=_unavailable(cmd.name, exc))
            continue
        getattr(mod, cmd.add)(p)
        add_logging_arguments(p)
        p.set_defaults(runner=getattr(mod, cmd.run))
    return parser


def normalize_argv(argv: list[str]) -> list[str]:
    """Insert the default ``run`` command unless ``argv`` starts with a command or ``-h``."""
    if argv and (argv[0] in COMMAND_NAMES or argv[0] in ("-h", "--help")):
        return list(argv)
    return [DEFAULT_COMMAND, *argv]


def parse_args(argv: list[str]) -> argparse.Namespace:
    """Parse a command line (without the program name) as :func:`main` does.

    Raises
    ------
    SystemExit
        On a usage error or ``--help`` (argparse's behaviour).
    """
    return build_parser().parse_args(normalize_argv(argv))


def configure_logging(level: str, verbose: int = 0) -> None:
    """Log ``sumo_ridepool.*`` at ``level`` (``DEBUG`` with ``-v``), other libraries at WARNING."""
    name = "DEBUG" if verbose else level
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger("sumo_ridepool").setLevel(getattr(logging, name))


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code.

    A user error (:data:`~sumo_ridepool.errors.USER_ERRORS`: a bad setting, file or value, a
    missing or failing external program) is one ``error: ...`` line on stderr and exit code 2;
    anything else is a bug and propagates with its traceback (exit code 1 from ``__main__``).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    command = normalize_argv(argv)[0]
    try:
        args = parse_args(argv)
        configure_logging(getattr(args, "log_level", "INFO"), getattr(args, "verbose", 0))
        return int(args.runner(args) or 0)
    except KeyboardInterrupt:
        print("interrupted: outputs written so far are kept", file=sys.stderr)
        return 130
    except USER_ERRORS as exc:
        print(f"error: {one_message(str(exc))}", file=sys.stderr)
        return 2
    except (MemoryError, ImportError) as exc:
        print(f"error: {resource_message(command, exc)}", file=sys.stderr)
        return 2


def resource_message(command: str, exc: BaseException) -> str:
    """What ran out: memory (``MemoryError``) or a module that could not be loaded.

    Under a memory limit (``ulimit -v``) an import of a native library fails with an
    ``ImportError`` (it cannot be mapped): the message says both possible causes.
    """
    text = one_message(str(exc))
    if isinstance(exc, MemoryError):
        return (f"'{command}' ran out of memory (MemoryError{': ' if text else ''}{text}); "
                "give it more memory or a smaller input")
    name = getattr(exc, "name", None) or "a module"
    return (f"'{command}' could not import {name} ({text}); under a memory limit this means "
            "memory ran out, else the installation is incomplete")


#: Longest error message printed whole (a huge value in a file is cut in the middle).
MAX_MESSAGE = 2000


def one_message(text: str) -> str:
    """``text`` cut in the middle if longer than :data:`MAX_MESSAGE` characters."""
    if len(text) <= MAX_MESSAGE:
        return text
    head, tail = text[: MAX_MESSAGE * 2 // 3], text[-MAX_MESSAGE // 3:]
    return f"{head} ... [{len(text) - len(head) - len(tail)} characters cut] ... {tail}"
