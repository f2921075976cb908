"""Replay a saved run from its log of state-changing SUMO calls (SPEC §8).

``python -m sumo_ridepool replay RUN_DIR`` starts SUMO with the run's own command line (the
run's copy of its SUMO inputs in ``RUN_DIR/sumo_inputs``, its SUMO seed and ``sumo.extra_args``
read from ``summary.json``, built by
:meth:`~sumo_ridepool.movers.sumo_mover.SumoMover.command`) and applies every call of
``commands.jsonl`` at the simulation time it was logged with: step until the simulation time
equals the call's time, apply it, and after the last call step to the run's end (the summary's
``simulated_until_s``). The dispatcher is not involved: the log alone reproduces the run, so a
headless replay writes the same ``tripinfo.xml`` and ``stops.xml`` (:func:`compare_outputs`
checks that). A run directory is portable: copied or moved, it replays.

The log is untrusted input: only the calls of :data:`ALLOWED_CALLS` (exactly those the SUMO
adapter logs), with argument types checked, on vehicles and routes the log itself added, are
applied; anything else is refused with ``commands.jsonl:<line>`` before SUMO starts. A log
whose call count or SHA-256 differs from what the run recorded is reported as changed.

Modes
-----
- default: sumo-gui through traci, vehicles coloured by state (the logged ``setColor`` calls:
  idle grey, to pickup yellow, occupied blue, repositioning magenta), waiting requests as POIs
  when the run had ``sumo.draw_requests = true``. A view settings file with a named scheme
  (``sumo_ridepool``: colour by the given vehicle colour, ``vehicle_exaggeration`` on a constant
  on-screen size so a fleet is visible at any zoom) is written next to the outputs and passed
  with ``-g``. The window stays open at the end (no ``--quit-on-end``; ``--delay`` 50 ms per
  step by default) and the command returns when it is closed.
- ``--headless``: libsumo (plain ``sumo``), outputs into ``--out``.
- ``--screenshot FILE --at T``: sumo-gui under Xvfb (started on a free display with
  ``-displayfd``), ``gui.screenshot`` at time ``T``, then exit. Needs the ``Xvfb`` binary
  (Debian: ``apt-get install -y xvfb``) unless ``--display`` names a running X display.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import shutil
import time
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import ToolError

log = logging.getLogger(__name__)

VIEW_ID = "View #0"
SCHEME = "sumo_ridepool"

# The only calls a replay applies: exactly the (domain, method) pairs the SUMO adapter logs
# (``SumoMover._call``), each with the type of every positional argument. ``str`` is an id
# or option text, ``num`` an int or float, ``int`` an int, ``edges`` a list of ids, ``color``
# a list of four ints 0..255. Anything else in ``commands.jsonl`` is refused with its line:
# the log is untrusted input and a replay never resolves a name on the SUMO module.
ALLOWED_CALLS: dict[tuple[str, str], tuple[str, ...]] = {
    ("vehicletype", "copy"): ("str", "str"),
    ("vehicletype", "setSpeedDeviation"): ("str", "num"),
    ("vehicletype", "setImperfection"): ("str", "num"),
    ("route", "add"): ("str", "edges"),
    ("vehicle", "add"): ("str", "str", "str", "str", "str", "str", "str"),
    ("vehicle", "setRoute"): ("str", "edges"),
    ("vehicle", "setStop"): ("str", "str", "num", "int", "num", "int"),
    ("vehicle", "replaceStop"): ("str", "int", "str"),
    ("vehicle", "resume"): ("str",),
    ("vehicle", "setColor"): ("str", "color"),
    ("poi", "add"): ("str", "num", "num", "color", "str", "int"),
    ("poi", "remove"): ("str",),
    ("edge", "adaptTraveltime"): ("str", "num"),  # traffic-aware times (router weights)
    ("simulation", "findRoute"): ("str", "str"),  # the adapter's router fallback (stateful)
    # the taxi-device mover (movers/taxi_mover.py): taxis and persons of the route files
    ("vehicle", "dispatchTaxi"): ("str", "edges"),  # taxi, reservation ids in stop order
    ("vehicle", "setParameter"): ("str", "str", "str"),
    ("vehicle", "changeTarget"): ("str", "str"),
    ("person", "removeStages"): ("str",),
}

#: Largest number of edges in one logged route (a bound on the size of a hostile line).
MAX_ROUTE_EDGES = 1_000_000


def _arg_ok(kind: str, value: Any) -> bool:
    if kind == "str":
        return isinstance(value, str)
    if kind == "int":
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "num":
        return (isinstance(value, (int, float)) and not isinstance(value, bool)
                and math.isfinite(value))
    if kind == "edges":
        return (isinstance(value, list) and len(value) <= MAX_ROUTE_EDGES
                and all(isinstance(e, str) for e in value))
    if kind == "color":
        return (isinstance(value, list) and len(value) == 4
                and all(isinstance(c, int) and not isinstance(c, bool) and 0 <= c <= 255
                        for c in value))
    return False  # pragma: no cover - the table above uses only these kinds


@dataclass(frozen=True)
class Command:
    """One logged state-changing SUMO call.

    Attributes
    ----------
    time
        Simulation time at which the call was made (after the step that reached it).
    domain
        TraCI domain (``vehicle``, ``route``, ``poi``, ...).
    method
        Method name (``setRoute``, ``setStop``, ...).
    args
        Positional arguments.
    line
        Line number in ``commands.jsonl`` (1-based).
    """

    time: float
    domain: str
    method: str
    args: tuple[Any, ...]
    line: int = 0


@dataclass
class ReplayResult:
    """What a replay did.

    Attributes
    ----------
    out_dir
        Folder of the replay's own SUMO outputs.
    commands
        Number of calls applied.
    refused
        Calls SUMO refused (``(line, message)``); the original run got the same refusals.
    end_time
        Simulation time reached.
    screenshot
        PNG written (``--screenshot``), else ``None``.
    wall_s
        Wall-clock seconds.
    command_line
        The SUMO command used.
    log_intact
        Whether ``commands.jsonl`` has the number of calls and the SHA-256 the run recorded in
        ``summary.json`` (``None`` for runs that recorded neither).
    inputs_intact
        Whether every file of ``sumo_inputs/`` has the SHA-256 the run recorded
        (``sumo_inputs_sha256``; ``None`` for runs that recorded none).
    """

    out_dir: Path
    commands: int = 0
    refused: list[tuple[int, str]] = field(default_factory=list)
    end_time: float = 0.0
    screenshot: Path | None = None
    wall_s: float = 0.0
    command_line: list[str] = field(default_factory=list)
    log_intact: bool | None = None
    inputs_intact: bool | None = None


def claim_replay_dir(out: Path, run_dir: Path, *, default: bool) -> None:
    """Make the replay's output folder: new or empty, never the run directory.

    The default ``RUN_DIR/replay`` is the replay's own folder: an earlier replay's folder is
    removed (a symbolic link there is unlinked, never followed). A folder the user named
    with ``--out`` must be new or empty, so a replay never mixes its outputs with others.

    Raises
    ------
    ValueError
        If ``out`` is the run directory or a non-empty folder given with ``--out``.
    """
    if out.resolve() == run_dir.resolve():
        msg = "--out must differ from the run directory (the replay would overwrite its outputs)"
        raise ValueError(msg)
    if default:
        if out.is_symlink() or (out.exists() and not out.is_dir()):
            out.unlink()
        elif out.is_dir():
            shutil.rmtree(out)
    elif out.exists() and (not out.is_dir() or any(out.iterdir())):
        msg = (f"replay --out {out} is not an empty folder; give a new or empty one (the "
               "replay's outputs are never mixed with other files)")
        raise ValueError(msg)
    out.mkdir(parents=True, exist_ok=True)


# ---------------------------------------------------------------------- reading a run
def read_summary(run_dir: str | Path) -> dict[str, Any]:
    """The run's ``summary.json``.

    Raises
    ------
    FileNotFoundError
        If the run directory has no ``summary.json``.
    """
    path = Path(run_dir) / "summary.json"
    if not path.is_file():
        msg = f"{run_dir}: not a run directory (no summary.json)"
        raise FileNotFoundError(msg)
    try:
        data = json.loads(path.read_bytes().decode("utf-8"))
    except ValueError as exc:  # JSONDecodeError and UnicodeDecodeError
        msg = f"{path}: not valid JSON ({exc})"
        raise ValueError(msg) from exc
    if not isinstance(data, dict):
        msg = f"{path}: not a JSON object"
        raise ValueError(msg)
    return data


def read_commands(path: str | Path, external: Sequence[str] = ()) -> list[Command]:
    """Parse ``commands.jsonl`` (one ``[time, domain, method, args]`` array per line).

    ``external``: vehicle ids the run's route files define (the taxis of a DRT run,
    ``summary.json`` ``external_vehicles``) that calls may name besides those the log adds.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        On a malformed line or times that go backwards.
    """
    path = Path(path)
    if not path.is_file():
        msg = f"{path} does not exist (was the run made with scenario.mover = 'sumo'?)"
        raise FileNotFoundError(msg)
    out: list[Command] = []
    last = -math.inf
    vehicles: set[str] = {v for v in external if isinstance(v, str)}
    routes: set[str] = set()
    with path.open("rb") as fh:
        for k, raw in enumerate(fh, start=1):
            try:
                text = raw.decode("utf-8")
            except UnicodeDecodeError as exc:
                msg = f"{path}:{k}: not UTF-8 text ({exc})"
                raise ValueError(msg) from exc
            if not text.strip():
                continue
            cmd = _parse_line(path, k, text)
            if cmd.time < last - 1e-9:
                msg = f"{path}:{k}: time {cmd.time} before the previous call's {last}"
                raise ValueError(msg)
            _check_ids(path, cmd, vehicles, routes)
            last = cmd.time
            out.append(cmd)
    return out


def _parse_line(path: Path, k: int, text: str) -> Command:
    """One ``[time, domain, method, args]`` line, checked against :data:`ALLOWED_CALLS`."""
    try:
        item = json.loads(text)
    except ValueError as exc:
        msg = f"{path}:{k}: not valid JSON ({exc})"
        raise ValueError(msg) from exc
    if not (isinstance(item, list) and len(item) == 4):
        msg = f"{path}:{k}: not a [time, domain, method, args] array"
        raise ValueError(msg)
    t, domain, method, args = item
    if not (isinstance(t, (int, float)) and not isinstance(t, bool) and math.isfinite(t)
            and t >= 0):
        msg = f"{path}:{k}: time {t!r} is not a finite number >= 0"
        raise ValueError(msg)
    if not isinstance(domain, str) or not isinstance(method, str) or not isinstance(args, list):
        msg = f"{path}:{k}: not a [time, domain, method, args] array"
        raise ValueError(msg)
    sig = ALLOWED_CALLS.get((domain, method))
    if sig is None:
        msg = (f"{path}:{k}: call {domain}.{method} is not one the SUMO adapter logs; "
               "refusing to replay it")
        raise ValueError(msg)
    if len(args) != len(sig) or not all(_arg_ok(kind, a)
                                        for kind, a in zip(sig, args, strict=True)):
        msg = f"{path}:{k}: arguments of {domain}.{method} must be ({', '.join(sig)}), got {args!r}"
        raise ValueError(msg)
    return Command(float(t), domain, method, tuple(args), k)


def _check_ids(path: Path, cmd: Command, vehicles: set[str], routes: set[str]) -> None:
    """Vehicle and route ids must have been added earlier in the log."""
    if cmd.domain == "route" and cmd.method == "add":
        routes.add(cmd.args[0])
    elif cmd.domain == "vehicle" and cmd.method == "add":
        if cmd.args[1] not in routes:
            msg = f"{path}:{cmd.line}: vehicle.add names route {cmd.args[1]!r} never added"
            raise ValueError(msg)
        vehicles.add(cmd.args[0])
    elif cmd.domain == "vehicle" and cmd.args[0] not in vehicles:
        msg = f"{path}:{cmd.line}: unknown vehicle id {cmd.args[0]!r} (not added by the log)"
        raise ValueError(msg)


def _number(summary: dict[str, Any], key: str) -> float | None:
    v = summary.get(key)
    if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
        return float(v)
    return None


def end_time(summary: dict[str, Any], commands: Sequence[Command]) -> float:
    """Where the original run stopped.

    ``simulated_until_s`` of the summary: the simulation time the run really reached (a run
    stops early once every request is finished after the horizon; an interrupted run stops
    where it was interrupted). Summaries older than the ``status`` field: ``horizon_s +
    drain_s`` if complete, else the last call's time.
    """
    last = commands[-1].time if commands else 0.0
    until = _number(summary, "simulated_until_s")
    if "status" in summary:
        return max(until if until is not None else last, last)
    if not summary.get("complete", False):
        return last
    if until is not None:
        return max(until, last)
    sc = summary.get("settings", {}).get("scenario", {})
    t_end = float(sc.get("horizon_s", 0.0)) + float(sc.get("drain_s", 0.0))
    return max(t_end, last)


#: Folder of a run directory holding its copy of the SUMO inputs (see :func:`bundle_inputs`).
BUNDLE = "sumo_inputs"


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def input_digests(bundle: str | Path) -> dict[str, str]:
    """``{name: sha256}`` of every file of a run's ``sumo_inputs/`` (``summary.json``)."""
    bundle = Path(bundle)
    return {p.name: file_sha256(p) for p in sorted(bundle.iterdir())
            if p.is_file() and not p.is_symlink()}


def _parse_config(sumocfg: Path) -> ET.ElementTree[ET.Element[str]]:
    from .sumo_options import sanitize_config

    try:
        tree = ET.parse(sumocfg)
    except (ET.ParseError, OSError) as exc:
        msg = f"{sumocfg}: not a readable SUMO configuration ({exc})"
        raise ValueError(msg) from exc
    sanitize_config(tree.getroot(), source=str(sumocfg))
    return tree


def _root(tree: ET.ElementTree[ET.Element[str]]) -> ET.Element[str]:
    return tree.getroot()


def _check_written_names(dest: Path, tree: ET.ElementTree[ET.Element[str]]) -> None:
    """Route and additional files may only name bare output files that are not inputs."""
    from .sumo_options import INPUT_FILE_OPTIONS, SCANNED_INPUTS, check_output_names

    inputs = {el.get("value", "") for el in _root(tree).iter() if el.tag in INPUT_FILE_OPTIONS}
    names = {v.strip() for value in inputs for v in value.split(",") if v.strip()}
    names |= {"tripinfo.xml", "stops.xml", "sumo.log", "view.xml", "commands.jsonl"}
    for el in _root(tree).iter():
        if el.tag in SCANNED_INPUTS:
            for v in el.get("value", "").split(","):
                if v.strip():
                    check_output_names(dest / v.strip(), names)


def bundle_inputs(sumocfg: str | Path, run_dir: str | Path) -> Path:
    """Copy a run's SUMO inputs into ``RUN_DIR/sumo_inputs`` so the run directory replays anywhere.

    The configuration is untrusted input (:mod:`sumo_ridepool.sumo_options`): it may name its
    input files (net, route, additional, weight files: hard-linked, copied across file
    systems, next to a rewritten copy of the configuration naming them by bare name) and
    options that write no file; an output option is refused, and a route or additional file
    may only name bare output file names (written next to the copies, inside the run
    directory). Returns the rewritten configuration's path: the run and its replays start
    SUMO with it.

    Raises
    ------
    ValueError
        If the configuration is unreadable, names an output option or a file that does not
        exist, or an input file names an output outside the folder.
    """
    from .sumo_options import INPUT_FILE_OPTIONS

    sumocfg = Path(sumocfg)
    dest = Path(run_dir) / BUNDLE
    tree = _parse_config(sumocfg)
    dest.mkdir(parents=True, exist_ok=True)
    used: dict[Path, str] = {}
    for el in _root(tree).iter():
        if el.tag not in INPUT_FILE_OPTIONS:
            continue
        parts = [v.strip() for v in el.get("value", "").split(",") if v.strip()]
        names = []
        for v in parts:
            src = Path(v) if Path(v).is_absolute() else sumocfg.parent / v
            if not src.is_file():
                msg = f"{sumocfg}: <{el.tag}> names {v!r}, which does not exist"
                raise ValueError(msg)
            src = src.resolve()
            if src not in used:
                name = src.name
                if name in used.values() or name == sumocfg.name:
                    name = f"{len(used)}_{src.name}"
                used[src] = name
                _link_or_copy(src, dest / name)
            names.append(used[src])
        el.set("value", ",".join(names))
    out = dest / sumocfg.name
    tree.write(out, encoding="UTF-8", xml_declaration=True)
    _check_written_names(dest, tree)
    return out


#: The configuration beside a run's outputs that opens its network and inputs in sumo-gui.
GUI_SUMOCFG = "run.sumocfg"


def write_gui_sumocfg(bundled: Path, run_dir: Path) -> Path:
    """Write ``RUN_DIR/run.sumocfg``: the bundled configuration (:func:`bundle_inputs`) with
    its files named relative to the run directory, so ``sumo-gui -c RUN_DIR/run.sumocfg``
    opens the run's network and inputs (the fleet's moves are in ``commands.jsonl``:
    ``replay`` shows them)."""
    tree = ET.parse(bundled)
    folder = bundled.parent.relative_to(run_dir)
    for el in tree.getroot().iter():
        value = el.get("value")
        if value and all((bundled.parent / v.strip()).is_file() for v in value.split(",")):
            el.set("value", ",".join(f"{folder.as_posix()}/{v.strip()}" for v in value.split(",")))
    out = Path(run_dir) / GUI_SUMOCFG
    tree.write(out, encoding="UTF-8", xml_declaration=True)
    return out


def _link_or_copy(src: Path, dst: Path) -> None:
    dst.unlink(missing_ok=True)
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def _bundled_config(run_dir: Path, summary: dict[str, Any]) -> Path | None:
    """``RUN_DIR/sumo_inputs/<name>.sumocfg`` of ``summary["replay_sumocfg"]`` (or ``None``)."""
    rel = summary.get("replay_sumocfg")
    if rel is None or rel == "":
        return None
    p = Path(rel) if isinstance(rel, str) else None
    if p is None or p.is_absolute() or len(p.parts) != 2 or p.parts[0] != BUNDLE:
        msg = (f"{run_dir}/summary.json: replay_sumocfg {rel!r} must be "
               f"{BUNDLE}/<name>.sumocfg inside the run directory")
        raise ValueError(msg)
    bundle = run_dir / BUNDLE
    if bundle.is_symlink() or (run_dir / p).is_symlink():
        msg = f"{run_dir}: {rel} or {BUNDLE}/ is a symbolic link; a run's inputs are its own files"
        raise ValueError(msg)
    if not (run_dir / p).is_file():
        msg = f"{run_dir}: the run's copy of its SUMO inputs {rel} is missing"
        raise FileNotFoundError(msg)
    return run_dir / p


def stage_inputs(run_dir: Path, summary: dict[str, Any], out_dir: Path) -> tuple[Path, list[str]]:
    """Copy a run's SUMO inputs into ``out_dir/sumo_inputs`` for a replay; check them.

    The run's ``sumo_inputs/`` (or, for runs older than it, the scenario ``summary.json``
    names) is untrusted: its configuration is checked as :func:`bundle_inputs` does (input
    files and options that write no file only), every input must be a regular file of the
    folder (no link, no path), and the copies are what SUMO reads, so whatever a route or
    additional file makes SUMO write lands inside ``out_dir``.

    Returns
    -------
    (Path, list of str)
        The configuration to start SUMO with, and the inputs whose SHA-256 differs from the
        one recorded in ``summary.json`` (``sumo_inputs_sha256``; empty if all match or none
        was recorded).
    """
    from .sumo_options import INPUT_FILE_OPTIONS

    cfg = _bundled_config(run_dir, summary)
    if cfg is None:
        sumocfg = summary.get("sumocfg") or ""
        if not isinstance(sumocfg, str) or not sumocfg or not Path(sumocfg).is_file():
            msg = f"the run's SUMO configuration {sumocfg!r} does not exist any more"
            raise FileNotFoundError(msg)
        return bundle_inputs(Path(sumocfg), out_dir), []
    tree = _parse_config(cfg)
    dest = out_dir / BUNDLE
    dest.mkdir(parents=True, exist_ok=True)
    names = [cfg.name]
    for el in _root(tree).iter():
        if el.tag not in INPUT_FILE_OPTIONS:
            continue
        for v in (x.strip() for x in el.get("value", "").split(",")):
            src = cfg.parent / v
            if not v or "/" in v or "\\" in v or v in (".", "..") or not src.is_file() \
                    or src.is_symlink():
                msg = (f"{cfg}: <{el.tag}> {v!r} must be a file of {run_dir / BUNDLE} "
                       "(a bare name, not a link)")
                raise ValueError(msg)
            if v not in names:
                names.append(v)
                shutil.copyfile(src, dest / v)
    recorded = summary.get("sumo_inputs_sha256")
    changed: list[str] = []
    if isinstance(recorded, dict) and recorded:
        changed = [n for n in names if recorded.get(n) != file_sha256(cfg.parent / n)]
    out = dest / cfg.name
    tree.write(out, encoding="UTF-8", xml_declaration=True)
    _check_written_names(dest, tree)
    return out, changed


def sumo_command(
    summary: dict[str, Any], out_dir: Path, *, gui: bool, run_dir: Path | None = None,
    quit_on_end: bool = True, sumocfg: Path | None = None,
) -> list[str]:
    """The run's SUMO command line with its outputs redirected to ``out_dir``.

    Built by the same :meth:`SumoMover.command_line` as the original run, from the run's
    inputs staged into ``out_dir`` (:func:`stage_inputs`, unless ``sumocfg`` names the staged
    configuration already), its seed and ``sumo.extra_args`` (checked against
    :data:`sumo_ridepool.sumo_options.ALLOWED`: a run directory cannot add an option that
    writes a file). ``quit_on_end=False`` keeps an interactive sumo-gui open at the end.
    """
    from .movers.sumo_mover import SumoMover
    from .sumo_options import check_args, merged_meso_args

    run_dir = Path(run_dir) if run_dir is not None else Path(".")
    if sumocfg is None:
        sumocfg, _ = stage_inputs(run_dir, summary, Path(out_dir))
    settings = summary.get("settings", {})
    sumo = settings.get("sumo", {}) if isinstance(settings, dict) else {}
    sumo = sumo if isinstance(sumo, dict) else {}
    extra = check_args(sumo.get("extra_args", []),
                       source=f"{run_dir / 'summary.json'}: settings.sumo.extra_args")
    kwargs: dict[str, Any] = {}
    seed = summary.get("sumo_seed")
    if isinstance(seed, int) and not isinstance(seed, bool):
        kwargs["seed"] = seed
    cmd = SumoMover.command_line(sumocfg, out_dir, gui=gui, extra_args=extra, **kwargs)
    if sumo.get("mesosim") is True:  # the run used SUMO's meso model (and its options)
        meso = check_args(sumo.get("meso_options", []),
                          source=f"{run_dir / 'summary.json'}: settings.sumo.meso_options")
        cmd += ["--mesosim", "true", *merged_meso_args(meso, extra)]
    if not quit_on_end:
        cmd = [a for a in cmd if a != "--quit-on-end"]
    return cmd


def log_digest(path: str | Path) -> tuple[int, str]:
    """``(number of calls, sha256)`` of a ``commands.jsonl`` (recorded in ``summary.json``)."""
    import hashlib

    h = hashlib.sha256()
    n = 0
    with open(path, "rb") as fh:
        for line in fh:
            h.update(line)
            n += bool(line.strip())
    return n, h.hexdigest()


def default_exaggeration(fleet: int) -> float:
    """Vehicle size in the view: 1 up to 64 vehicles, smaller for a big fleet (0.4 from 400)."""
    return float(min(1.0, max(0.4, 8.0 / math.sqrt(max(fleet, 1)))))


def write_view_settings(path: Path, *, exaggeration: float = 1.0, delay_ms: float = 0.0) -> Path:
    """Write a sumo-gui view settings file with the named scheme :data:`SCHEME`.

    Vehicles are coloured by their given colour (the logged state colours) and drawn at a
    constant on-screen size times ``exaggeration`` (``vehicle_constantSize``), so a fleet is
    visible at any zoom, from the tiny grid to Manhattan; request POIs likewise.
    """
    ex = float(exaggeration)
    if not ex > 0:
        msg = f"exaggeration must be > 0, got {exaggeration!r}"
        raise ValueError(msg)
    text = f"""<viewsettings>
    <scheme name="{SCHEME}">
        <background backgroundColor="white" showGrid="0"/>
        <vehicles vehicleMode="0" vehicleQuality="2" vehicle_minSize="1.00"
                  vehicle_exaggeration="{ex:.2f}" vehicle_constantSize="1" showBlinker="0"/>
        <pois poi_exaggeration="{ex:.2f}" poi_constantSize="1"/>
    </scheme>
    <delay value="{delay_ms:.0f}"/>
</viewsettings>
"""
    path.write_text(text)
    return path


# ---------------------------------------------------------------------- X display
def _no_display() -> bool:
    """Whether sumo-gui has no display here; without Xvfb either, an error saying what to do."""
    from .display import display_problem, require_display

    if display_problem() is None:
        return False
    if not xvfb_available():
        require_display("replay in sumo-gui", "use --headless (libsumo, compares the outputs)",
                        xvfb_installed=False)
    return True


def xvfb_available() -> bool:
    """Whether the ``Xvfb`` binary is on the PATH."""
    return shutil.which("Xvfb") is not None


@contextmanager
def virtual_display(size: tuple[int, int] = (1280, 800)) -> Iterator[str]:
    """Run Xvfb on a free display (``pyvirtualdisplay``) for the block; yield ``":N"``.

    The process environment is left alone (``DISPLAY`` is passed to sumo-gui explicitly).

    Raises
    ------
    ToolError
        If Xvfb is not installed or does not come up.
    """
    from pyvirtualdisplay import Display

    if shutil.which("Xvfb") is None:
        msg = (
            "Xvfb is not installed (Debian: apt-get install -y xvfb); "
            "it is needed for headless screenshots"
        )
        raise ToolError(msg)
    display = Display(backend="xvfb", size=size, color_depth=24, visible=False,
                      manage_global_env=False, extra_args=["-nolisten", "tcp"])
    try:
        display.start()
    except Exception as exc:  # XStartError, XStartTimeoutError, OSError from pyvirtualdisplay
        msg = f"Xvfb did not start: {exc}"
        raise ToolError(msg) from exc
    try:
        yield f":{display.display}"
    finally:
        display.stop()


@contextmanager
def _env(key: str, value: str | None) -> Iterator[None]:
    old = os.environ.get(key)
    if value is not None:
        os.environ[key] = value
    try:
        yield
    finally:
        if value is not None:
            if old is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = old


# ---------------------------------------------------------------------- replay
def _args(cmd: Command) -> list[Any]:
    sig = ALLOWED_CALLS[(cmd.domain, cmd.method)]
    return [tuple(a) if kind == "color" else a for kind, a in zip(sig, cmd.args, strict=False)]


def _function(tc: Any, cmd: Command) -> Any:
    """The SUMO function of an allowed call (looked up on its domain object only)."""
    if (cmd.domain, cmd.method) not in ALLOWED_CALLS:  # read_commands refused it already
        msg = f"commands.jsonl:{cmd.line}: call {cmd.domain}.{cmd.method} is not allowed"
        raise ValueError(msg)
    domain = {"vehicle": tc.vehicle, "vehicletype": tc.vehicletype, "route": tc.route,
              "poi": tc.poi, "edge": tc.edge, "simulation": tc.simulation,
              "person": tc.person}[cmd.domain]
    return getattr(domain, cmd.method)


def _drive(
    tc: Any,
    commands: Sequence[Command],
    t_stop: float,
    result: ReplayResult,
    progress: bool,
    start_index: int = 0,
) -> int:
    """Apply ``commands[start_index:]`` with time <= ``t_stop`` and step to ``t_stop``.

    Returns the index of the first command not applied.
    """
    from tqdm import tqdm

    k = start_index
    bar = tqdm(total=max(int(t_stop), 1), unit="s", disable=not progress, desc="replay")
    now = float(tc.simulation.getTime())
    bar.update(int(now))
    while True:
        if k < len(commands) and commands[k].time <= t_stop + 1e-9:
            target = commands[k].time
        else:
            target = t_stop
        while now < target - 1e-9:
            tc.simulationStep()
            t = float(tc.simulation.getTime())
            bar.update(int(t) - int(now))
            now = t
        if k >= len(commands) or commands[k].time > t_stop + 1e-9:
            break
        cmd = commands[k]
        try:
            _function(tc, cmd)(*_args(cmd))
        except tc.TraCIException as exc:  # the original run got the same refusal
            result.refused.append((cmd.line, str(exc)))
        result.commands += 1
        k += 1
    bar.close()
    result.end_time = now
    return k


@dataclass(frozen=True)
class ReplayView:
    """How sumo-gui shows a replay (ignored by a headless replay).

    Attributes
    ----------
    display
        An existing X display to use (for a screenshot: instead of Xvfb).
    window_size
        sumo-gui window size ``(width, height)`` in pixels for screenshots.
    exaggeration
        Vehicle (and POI) exaggeration of the view scheme, on top of a constant on-screen size
        (``None``: :func:`default_exaggeration` of the fleet size).
    delay_ms
        sumo-gui delay per step (interactive replay).
    keep_open
        Interactive sumo-gui only: leave the window open at the end (no ``--quit-on-end``);
        :func:`replay` returns when the user closes it.

    Raises
    ------
    ValueError
        If ``window_size`` is not two positive integers, ``exaggeration`` is not a positive
        number or ``delay_ms`` is negative.
    """

    display: str | None = None
    window_size: tuple[int, int] = (1280, 800)
    exaggeration: float | None = None
    delay_ms: float = 0.0
    keep_open: bool = False

    def __post_init__(self) -> None:
        size = tuple(self.window_size)
        if len(size) != 2 or not all(isinstance(v, int) and v >= 1 for v in size):
            msg = f"window_size must be two positive integers (W, H), got {self.window_size!r}"
            raise ValueError(msg)
        object.__setattr__(self, "window_size", size)
        if self.exaggeration is not None and not (
            math.isfinite(self.exaggeration) and self.exaggeration > 0
        ):
            msg = f"exaggeration must be a positive number, got {self.exaggeration!r}"
            raise ValueError(msg)
        if not (math.isfinite(self.delay_ms) and self.delay_ms >= 0):
            msg = f"delay_ms must be >= 0, got {self.delay_ms!r}"
            raise ValueError(msg)


def replay(
    run_dir: str | Path,
    out_dir: str | Path | None = None,
    *,
    gui: bool = True,
    screenshot: str | Path | None = None,
    at: float | None = None,
    view: ReplayView | None = None,
    progress: bool = True,
) -> ReplayResult:
    """Replay a run directory.

    Parameters
    ----------
    run_dir
        A run directory made with the SUMO mover (``summary.json`` + ``commands.jsonl``).
    out_dir
        Where the replay's SUMO outputs go (default ``RUN_DIR/replay``).
    gui
        sumo-gui through traci (``True``) or libsumo headless (``False``).
    screenshot, at
        Write a PNG of the view at simulation time ``at`` (default: the end) and stop there.
        Implies ``gui``; runs under Xvfb unless ``view.display`` is given.
    view
        Display, window size, exaggeration, delay and keep-open of sumo-gui
        (:class:`ReplayView`; default ``ReplayView()``).
    progress
        Show a progress bar over simulated time.

    Returns
    -------
    ReplayResult

    Raises
    ------
    FileNotFoundError
        If the run directory, its command log or its sumocfg is missing.
    ValueError
        On a malformed log or an ``at`` outside the run.
    RuntimeError
        If SUMO does not start or Xvfb is needed and missing.
    """
    t0 = time.perf_counter()
    view = view if view is not None else ReplayView()
    display, window_size = view.display, view.window_size
    run_dir = Path(run_dir)
    summary = read_summary(run_dir)
    external = summary.get("external_vehicles") or []
    commands = read_commands(run_dir / "commands.jsonl",
                             external if isinstance(external, list) else [])
    out = Path(out_dir) if out_dir is not None else run_dir / "replay"
    claim_replay_dir(out, run_dir, default=out_dir is None)
    sumocfg, changed = stage_inputs(run_dir, summary, out)
    recorded = summary.get("sumo_inputs_sha256")
    inputs_intact = (not changed) if isinstance(recorded, dict) and recorded else None
    if changed:
        log.warning("%s: %s differ from the files the run recorded (sumo_inputs_sha256); the "
                    "replay is not the run", run_dir, ", ".join(changed))
    t_end = end_time(summary, commands)
    intact = None
    if "commands_sha256" in summary:
        n_calls, sha = log_digest(run_dir / "commands.jsonl")
        intact = n_calls == summary.get("commands_logged") and sha == summary["commands_sha256"]
        if not intact:
            log.warning("%s: commands.jsonl differs from the log the run recorded (%s calls, "
                        "run: %s); the replay is not the run", run_dir, n_calls,
                        summary.get("commands_logged"))
    if screenshot is not None:
        gui = True
        at = t_end if at is None else float(at)
        if not 0 <= at <= t_end:
            msg = f"--at {at} is outside the run (0 .. {t_end})"
            raise ValueError(msg)
    interactive = gui and screenshot is None and view.keep_open
    cmd = sumo_command(summary, out, gui=gui, run_dir=run_dir, quit_on_end=not interactive,
                       sumocfg=sumocfg)
    if gui:
        exaggeration = view.exaggeration
        if exaggeration is None:
            exaggeration = default_exaggeration(int(summary.get("fleet", 0) or 0))
        settings = write_view_settings(out / "view.xml", exaggeration=exaggeration,
                                       delay_ms=view.delay_ms)
        cmd += ["-g", str(settings)]
        if screenshot is not None:
            cmd += ["--window-size", f"{window_size[0]},{window_size[1]}"]
    result = ReplayResult(out_dir=out, command_line=cmd, log_intact=intact,
                          inputs_intact=inputs_intact)
    if gui and screenshot is None and display is None and _no_display():
        log.warning("no X display: replaying in sumo-gui under a virtual display (Xvfb), "
                    "nothing is shown; --headless compares the outputs, --screenshot saves "
                    "a picture")
    if gui and display is None and (screenshot is not None or _no_display()):
        with virtual_display(window_size) as disp:
            _run(
                cmd,
                commands,
                t_end,
                result,
                gui=True,
                screenshot=screenshot,
                at=at,
                display=disp,
                window_size=window_size,
                progress=progress,
            )
    else:
        _run(
            cmd,
            commands,
            t_end,
            result,
            gui=gui,
            screenshot=screenshot,
            at=at,
            display=display,
            window_size=window_size,
            progress=progress,
        )
    result.wall_s = time.perf_counter() - t0
    return result


def _fit_view(tc: Any) -> None:
    """Show the whole network (sumo-gui's initial zoom can cut a tall network)."""
    try:
        (x0, y0), (x1, y1) = tc.simulation.getNetBoundary()
        pad = 0.02 * max(x1 - x0, y1 - y0)
        tc.gui.setBoundary(VIEW_ID, x0 - pad, y0 - pad, x1 + pad, y1 + pad)
    except tc.TraCIException as exc:
        log.warning("could not fit the view to the network (%s)", exc)


def _run(
    cmd: list[str],
    commands: Sequence[Command],
    t_end: float,
    result: ReplayResult,
    *,
    gui: bool,
    screenshot: str | Path | None,
    at: float | None,
    display: str | None,
    window_size: tuple[int, int],
    progress: bool,
) -> None:
    from .movers.sumo_mover import sumo_module

    tc = sumo_module(gui=gui)
    with _env("DISPLAY", display):
        try:
            tc.start(cmd)
        except Exception as exc:  # libsumo/traci raise their own types
            msg = f"SUMO failed to start ({exc}); command: {' '.join(cmd)}"
            raise ToolError(msg) from exc
    try:
        if gui:
            _fit_view(tc)
        if screenshot is not None:
            shot = Path(screenshot).resolve()
            shot.parent.mkdir(parents=True, exist_ok=True)
            shot.unlink(missing_ok=True)
            _drive(tc, commands, float(at or 0.0), result, progress)
            try:
                tc.gui.setSchema(VIEW_ID, SCHEME)
            except tc.TraCIException as exc:
                log.warning("view scheme %s not available (%s)", SCHEME, exc)
            tc.gui.screenshot(VIEW_ID, str(shot), window_size[0], window_size[1])
            tc.simulationStep()  # the screenshot is taken when the next step is drawn
            result.screenshot = shot
        else:
            _drive(tc, commands, t_end, result, progress)
    finally:
        try:
            tc.close()
        except Exception as exc:  # noqa: BLE001 - already closed (e.g. the GUI window was closed)
            log.warning("closing SUMO: %s", exc)
    if result.screenshot is not None:
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and not (
            result.screenshot.is_file() and result.screenshot.stat().st_size > 0
        ):
            time.sleep(0.1)
        if not result.screenshot.is_file():
            msg = f"sumo-gui did not write the screenshot {result.screenshot}"
            raise ToolError(msg)


# ---------------------------------------------------------------------- comparison
def _records(path: Path, tag: str, *, stages: bool = False) -> list[dict[str, Any]]:
    """Attributes of every ``tag`` element (sumolib's streaming parser); with ``stages``
    also its children's (a ``personinfo``'s ride, walk and stop stages) under ``"stages"``."""
    import sumolib.xml

    if not path.is_file():
        msg = f"{path} does not exist"
        raise FileNotFoundError(msg)
    try:
        if stages:
            return [{**dict(el.getAttributes()),
                     "stages": [(c.name, dict(c.getAttributes())) for c in el.getChildList()]}
                    for el in sumolib.xml.parse(str(path), tag)]
        return [dict(el.getAttributes()) for el in sumolib.xml.parse(str(path), tag)]
    except ET.ParseError as exc:  # e.g. the output of a killed run
        msg = f"{path}: not well-formed XML ({exc}); was the run interrupted?"
        raise ValueError(msg) from exc


def compare_outputs(a: str | Path, b: str | Path) -> dict[str, int]:
    """Compare the SUMO outputs of two folders record by record.

    Parameters
    ----------
    a, b
        Folders holding ``tripinfo.xml`` and ``stops.xml`` (headers/comments are ignored).

    Returns
    -------
    dict
        ``{"tripinfo": n, "tripinfo_differ": k, "stops": n, "stops_differ": k,
        "personinfo": n, "personinfo_differ": k}``: record counts of ``a`` and the number of
        records that differ (a record missing on one side counts). ``personinfo`` are SUMO's
        person records in ``tripinfo.xml`` (DRT scenarios), compared with their stages (the
        ride's vehicle, waiting time, depart and arrival).
    """
    out: dict[str, int] = {}
    for key, name, tag in (("tripinfo", "tripinfo", "tripinfo"), ("stops", "stops", "stopinfo"),
                           ("personinfo", "tripinfo", "personinfo")):
        ra = _records(Path(a) / f"{name}.xml", tag, stages=key == "personinfo")
        rb = _records(Path(b) / f"{name}.xml", tag, stages=key == "personinfo")
        differ = sum(x != y for x, y in zip(ra, rb, strict=False)) + abs(len(ra) - len(rb))
        out[key] = len(ra)
        out[f"{key}_differ"] = differ
    return out


# ---------------------------------------------------------------------- CLI
def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``python -m sumo_ridepool replay``."""
    p.add_argument("run_dir", type=Path, help="run directory (summary.json + commands.jsonl)")
    p.add_argument(
        "--headless",
        action="store_true",
        help="replay with libsumo (no GUI); writes tripinfo/stops into --out and "
        "compares them with the run's",
    )
    p.add_argument(
        "--screenshot",
        type=Path,
        metavar="FILE",
        help="write a PNG of sumo-gui (under Xvfb) and exit",
    )
    p.add_argument(
        "--at",
        type=float,
        metavar="T",
        help="simulation time of the screenshot (default: the end of the run)",
    )
    p.add_argument(
        "--out", type=Path, help="folder of the replay's outputs (default RUN_DIR/replay)"
    )
    p.add_argument("--display", help="use this X display for --screenshot instead of Xvfb")
    p.add_argument("--window-size", default="1280,800", help="screenshot size W,H (pixels)")
    p.add_argument(
        "--exaggeration",
        type=float,
        help="vehicle/POI size in the view (constant on-screen size times this; default from "
        "the fleet size)",
    )
    p.add_argument("--delay", type=float, default=50.0,
                   help="sumo-gui delay per step (ms); the window stays open at the end")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """Run ``replay``; return the exit code (1 if a headless replay differs from the run)."""
    if args.headless and args.screenshot is not None:
        msg = "--screenshot needs sumo-gui; drop --headless"
        raise ValueError(msg)
    if args.at is not None and args.screenshot is None:
        msg = "--at only applies with --screenshot"
        raise ValueError(msg)
    try:
        w, h = (int(v) for v in str(args.window_size).split(","))
    except ValueError as exc:
        msg = f"--window-size {args.window_size!r}: expected W,H"
        raise ValueError(msg) from exc
    view = ReplayView(
        display=args.display,
        window_size=(w, h),
        exaggeration=args.exaggeration,
        delay_ms=args.delay,
        keep_open=not args.headless and args.screenshot is None,
    )
    res = replay(
        args.run_dir,
        args.out,
        gui=not args.headless,
        screenshot=args.screenshot,
        at=args.at,
        view=view,
        progress=not args.quiet,
    )
    if res.inputs_intact is False:
        print("WARNING: the run's sumo_inputs/ were changed after the run; this is not the run")
    if res.log_intact:
        how = "the log is the run's own, so the run got the same refusals"
    elif res.log_intact is None:
        how = "the run recorded no checksum of its log"
    else:
        how = "WARNING: commands.jsonl was changed after the run; this is not the run"
    print(
        f"replayed {res.commands} calls to t={res.end_time:g} in {res.wall_s:.1f} s "
        f"({len(res.refused)} refused; {how}); outputs in {res.out_dir}"
    )
    if res.screenshot is not None:
        print(f"screenshot: {res.screenshot}")
        return 0
    if args.headless:
        cmp = compare_outputs(args.run_dir, res.out_dir)
        print(
            f"tripinfo: {cmp['tripinfo_differ']} of {cmp['tripinfo']} records differ; "
            f"stops: {cmp['stops_differ']} of {cmp['stops']} differ"
            + (f"; persons: {cmp['personinfo_differ']} of {cmp['personinfo']} differ"
               if cmp["personinfo"] or cmp["personinfo_differ"] else "")
        )
        same = cmp["tripinfo_differ"] == 0 and cmp["stops_differ"] == 0 \
            and cmp["personinfo_differ"] == 0
        return 0 if same and res.log_intact is not False and res.inputs_intact is not False else 1
    return 0
