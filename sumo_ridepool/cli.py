"""Command line.

``python -m sumo_ridepool [SCENARIO.sumocfg] [--out DIR] [--set key=value ...]`` runs a
scenario (the built-in default scenario without argument). Subcommands::

    python -m sumo_ridepool zones NET.net.xml --t-max 150     # zones of the particle filter
    python -m sumo_ridepool build SCENARIO.sumocfg             # build derived files only
    python -m sumo_ridepool sweep SCENARIO.sumocfg --grid ...  # batch runs (Dask)
    python -m sumo_ridepool report DIR                         # the paper's figures
    python -m sumo_ridepool replay RUN_DIR                     # replay a run in sumo-gui
"""

from __future__ import annotations

import argparse
import importlib
import json
import logging
import sys
from pathlib import Path

from .config import ConfigError, load_scenario

# subcommand -> (module, add-arguments function, run function, help)
SUBCOMMANDS = {
    "zones": ("sumo_ridepool.rates.cli", "add_zones_arguments", "run_zones",
              "compute the particle-filter zones of a network"),
    "build": ("sumo_ridepool.cli", "add_build_arguments", "run_build",
              "build a scenario's derived files (network, requests)"),
    "sweep": ("sumo_ridepool.batch.sweep", "add_arguments", "run",
              "run a grid of scenario variants on Dask"),
    "report": ("sumo_ridepool.report.cli", "add_arguments", "run",
               "figures and summary page of a run or sweep"),
    "replay": ("sumo_ridepool.replay", "add_arguments", "run",
               "replay a saved run in sumo-gui (or headless)"),
}

USER_ERRORS = (ConfigError, OSError, ValueError, KeyError, RuntimeError)


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of the default run command."""
    p.add_argument("scenario", nargs="?", help="SUMO .sumocfg with a .toml sidecar "
                   "(default: the built-in scenario)")
    p.add_argument("--out", type=Path, help="run directory (default runs/<scenario>-<time>); "
                   "must be new or empty unless --overwrite")
    p.add_argument("--overwrite", action="store_true",
                   help="clear the outputs of an earlier run in --out first")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a setting, e.g. --set fleet.size=20 --set dispatcher.name=rtv")
    p.add_argument("--gui", action="store_true", help="run live in sumo-gui (traci)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def add_build_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``build``."""
    p.add_argument("scenario", help="SUMO .sumocfg with a .toml sidecar")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")


def run_build(args: argparse.Namespace) -> int:
    """Build a scenario's derived files."""
    from .simulation import prepare

    scn = load_scenario(args.scenario, args.overrides)
    prepare(scn, progress=True)
    print(f"{scn.name}: network {scn.net_file} and requests "
          f"{scn.path(scn.settings['requests']['file'])} are ready")
    return 0


def run_main(args: argparse.Namespace) -> int:
    """Run one scenario and print its summary."""
    from .builtin import builtin_scenario
    from .simulation import run_scenario

    overrides = list(args.overrides)
    if args.gui:
        overrides.append("sumo.gui=true")
    scn = load_scenario(args.scenario, overrides) if args.scenario else builtin_scenario(overrides)
    summary = run_scenario(scn, args.out, progress=not args.quiet, overwrite=args.overwrite)
    keys = ("requests", "served", "rejected", "open", "refused_rows", "rejection_rate",
            "mean_wait_s", "mean_detour_s", "mean_delay_s", "vht_h", "users_cost",
            "aposteriori_cost", "wall_s", "sumo_s", "dispatch_s")
    print(json.dumps({k: summary[k] for k in keys}, indent=2))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code (errors are reported without a traceback)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if argv and argv[0] in SUBCOMMANDS:
        name = argv.pop(0)
        mod_name, add_name, run_name, help_text = SUBCOMMANDS[name]
        try:
            mod = importlib.import_module(mod_name)
        except ImportError as exc:
            print(f"error: '{name}' is not available in this installation ({exc})", file=sys.stderr)
            return 2
        parser = argparse.ArgumentParser(prog=f"python -m sumo_ridepool {name}",
                                         description=help_text)
        getattr(mod, add_name)(parser)
        runner = getattr(mod, run_name)
    else:
        parser = argparse.ArgumentParser(
            prog="python -m sumo_ridepool",
            description="Ridepooling microsimulation on SUMO. Subcommands: "
            + ", ".join(f"{k} ({v[3]})" for k, v in SUBCOMMANDS.items()))
        add_run_arguments(parser)
        runner = run_main
    args = parser.parse_args(argv)
    try:
        return int(runner(args) or 0)
    except KeyboardInterrupt:
        print("interrupted: outputs written so far are kept", file=sys.stderr)
        return 130
    except USER_ERRORS as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
