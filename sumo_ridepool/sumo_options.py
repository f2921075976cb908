"""What a scenario, a sidecar or a run directory may tell SUMO: options that write no file.

SUMO writes wherever its options and input files say (``--summary-output /any/file``, an
``<output>`` element of a ``.sumocfg``, a detector's ``file=`` in an additional file, a
``<param key="device.ssm.file">``). The run and the replay write SUMO's outputs into their own
folder, so everything they hand SUMO from a file they read is confined here:

- :func:`check_args`: ``sumo.extra_args`` (sidecar, ``--set``, or a run's ``summary.json`` at
  replay) may only hold options of :data:`ALLOWED` (simulation behaviour: time, processing,
  routing, random numbers, the mesoscopic model, quiet reporting), never one that names a
  file;
- :func:`sanitize_config`: a ``.sumocfg`` keeps its input files (net, routes, additionals,
  weights: rewritten to the run's copies) and options of :data:`ALLOWED`; an output option
  (``<summary-output>``, ``<log>``, ``<save-state.files>``, ...) is refused;
- :func:`check_output_names`: an input file's ``file``/``output``/``dest`` attributes and
  ``*.file``/``*output*`` parameters must be bare file names (no folder, no ``..``) that are
  not one of the inputs, so SUMO writes them next to the run's copy of the inputs (inside the
  run directory, or the replay's ``--out``).
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from pathlib import Path

# SUMO 1.28 options (``sumo --save-template``) that neither read nor write a file, by kind.
_SPEC = {
    "TIME": "begin end step-length route-steps ignore-junction-blocker collision.stoptime "
            "intermodal-collision.stoptime keep-after-arrival time-to-teleport "
            "time-to-teleport.highways time-to-teleport.disconnected time-to-teleport.ride "
            "time-to-teleport.bidi time-to-teleport.railsignal-deadlock waiting-time-memory "
            "startup-wait-threshold max-depart-delay random-depart-offset lanechange.duration "
            "time-to-impatience persontrip.taxi.waiting-time device.rerouting.period "
            "device.rerouting.pre-period device.rerouting.adaptation-interval "
            "device.rerouting.cch-update-threshold.constant device.rerouting.threshold.constant "
            "meso-tauff meso-taufj meso-taujf meso-taujj meso-minor-penalty meso-recheck "
            "device.taxi.dispatch-period device.taxi.dispatch-keep-unreachable",
    "BOOL": "step-method.ballistic extrapolate-departpos no-internal-links ignore-route-errors "
            "ignore-accidents collision.check-junctions time-to-teleport.remove "
            "time-to-teleport.remove-constraint sloppy-insert eager-insert emergency-insert "
            "lanechange.overtake-right tls.all-off parking.maneuver use-stop-ended "
            "use-stop-started weights.random-factor.dynamic persontrip.ride-public-line "
            "replay-rerouting device.rerouting.deterministic device.rerouting.invalidation "
            "device.rerouting.with-taz device.rerouting.init-with-loaded-weights "
            "device.rerouting.synchronize device.rerouting.railsignal "
            "device.rerouting.bike-speeds random mesosim meso-ltm meso-multi-queue "
            "meso-lane-queue meso-junction-control meso-junction-control.limited "
            "meso-overtaking meso-interpolate-pos no-warnings no-step-log duration-log.disable "
            "duration-log.statistics log.timestamps log.processid device.taxi.deterministic",
    "INT": "threads max-num-vehicles max-num-persons max-num-teleports "
           "device.rerouting.adaptation-steps device.rerouting.cch-ensemble "
           "device.rerouting.threads seed thread-rngs aggregate-warnings step-log.period",
    "FLOAT": "lateral-resolution collision.check-junctions.mingap collision.mingap-factor scale "
             "time-to-teleport.highways.min-speed tls.yellow.min-decel default.action-step-length "
             "default.speeddev emergencydecel.warning-threshold weights.turnaround-penalty "
             "weights.reversal-penalty weights.random-factor weights.minor-penalty "
             "weights.tls-penalty weights.priority-factor weights.separate-turns "
             "device.rerouting.probability device.rerouting.adaptation-weight "
             "device.rerouting.cch-update-threshold.factor device.rerouting.threshold.factor "
             "meso-edgelength meso-jam-threshold meso-tls-penalty meso-tls-flow-penalty "
             "device.taxi.probability",
    "STR": "collision.action intermodal-collision.action insertion-checks default.departspeed "
           "default.departlane default.carfollowmodel default.emergencydecel routing-algorithm "
           "device.rerouting.mode meso-ignore-lanes-by-vclass xml-validation "
           "xml-validation.net xml-validation.routes "
           # the taxi device of a DRT scenario (its two *.output options write files: refused)
           "device.taxi.explicit device.taxi.dispatch-algorithm "
           "device.taxi.dispatch-algorithm.params device.taxi.idle-algorithm "
           "device.taxi.vclasses",
}
#: Option name (without ``--``) → kind (``TIME``, ``BOOL``, ``INT``, ``FLOAT``, ``STR``) of
#: every SUMO option a scenario, sidecar or run directory may give.
ALLOWED: dict[str, str] = {name: kind for kind, names in _SPEC.items() for name in names.split()}
#: Options of a ``.sumocfg`` that name input files: rewritten to the run's copies.
INPUT_FILE_OPTIONS = ("net-file", "route-files", "additional-files", "weight-files")
#: Input options whose files SUMO may be told to write into (route and additional files).
SCANNED_INPUTS = ("route-files", "additional-files")
#: Section elements of a ``.sumocfg`` (``sumo --save-template``): containers, not options.
SECTIONS = frozenset((
    "configuration", "input", "output", "time", "processing", "routing", "report", "emissions",
    "communication", "battery", "example_device", "ssm_device", "toc_device",
    "driver_state_device", "bluelight_device", "fcd_device", "elechybrid_device", "taxi_device",
    "glosa_device", "tripinfo_device", "vehroutes_device", "friction_device",
    "fcd_replay_device", "traci_server", "mesoscopic", "random_number", "gui_only"))
_TRUE_WORDS = {"true", "on", "yes", "1", "x"}
_BOOL_WORDS = _TRUE_WORDS | {"false", "off", "no", "0", "-"}
#: Attributes of SUMO input elements that name a file SUMO writes (detectors, edgeData, ...).
OUTPUT_ATTRIBUTES = ("file", "output", "dest")
_OUTPUT_PARAM = re.compile(r"(file|output)", re.IGNORECASE)


def _value_ok(kind: str, value: str) -> bool:
    if kind == "BOOL":
        return value.lower() in _BOOL_WORDS
    if kind == "INT":
        return re.fullmatch(r"[+-]?\d{1,12}", value.strip()) is not None
    if kind in ("FLOAT", "TIME"):
        try:
            return math.isfinite(float(value))
        except ValueError:
            clock = re.fullmatch(r"\d{1,6}(:\d\d){1,3}(\.\d+)?", value)
            return kind == "TIME" and clock is not None
    return "\n" not in value and "\x00" not in value and len(value) <= 200


def check_option(name: str, value: str, *, source: str) -> None:
    """Raise :class:`ValueError` unless ``name`` (no dashes) is allowed and ``value`` fits."""
    kind = ALLOWED.get(name)
    if kind is None:
        msg = (f"{source}: SUMO option {name!r} is not allowed: a scenario, sidecar or run "
               "directory may only give options that write no file (the run writes SUMO's "
               "outputs into its run directory; see sumo_ridepool.sumo_options.ALLOWED)")
        raise ValueError(msg)
    if not _value_ok(kind, value):
        msg = f"{source}: SUMO option {name!r} expects a {kind.lower()} value, got {value!r}"
        raise ValueError(msg)


def check_args(args: Sequence[object], *, source: str) -> list[str]:
    """Check ``sumo.extra_args``; return it as a list of strings.

    Every token is ``--option`` (or ``--option=value``) of :data:`ALLOWED` followed by its
    value; a boolean option may stand alone. Anything else (a short option such as ``-c``,
    an output option, a stray value) is refused.

    Raises
    ------
    ValueError
        Naming ``source`` and the offending token.
    """
    if isinstance(args, (str, bytes)) or not all(isinstance(a, str) for a in args):
        msg = f"{source}: sumo.extra_args must be a list of strings, got {args!r}"
        raise ValueError(msg)
    tokens = [str(a) for a in args]
    k = 0
    while k < len(tokens):
        tok = tokens[k]
        if not tok.startswith("--") or len(tok) < 3:
            msg = (f"{source}: sumo.extra_args: {tok!r} is not a --option (short options and "
                   "stray values are refused)")
            raise ValueError(msg)
        name, eq, value = tok[2:].partition("=")
        kind = ALLOWED.get(name)
        if eq:
            check_option(name, value, source=source)
            k += 1
            continue
        nxt = tokens[k + 1] if k + 1 < len(tokens) else None
        if kind == "BOOL" and (nxt is None or nxt.lower() not in _BOOL_WORDS):
            k += 1  # a boolean flag alone means true
            continue
        if nxt is None:
            check_option(name, "", source=source)
            msg = f"{source}: sumo.extra_args: {tok} needs a value"
            raise ValueError(msg)
        check_option(name, nxt, source=source)
        k += 2
    return tokens


def _option_groups(args: Sequence[str]) -> list[tuple[str, list[str]]]:
    """``args`` as (option name, its tokens): an ``--option`` with the values after it."""
    groups: list[tuple[str, list[str]]] = []
    for tok in args:
        if tok.startswith("--") or not groups:
            groups.append((tok[2:].partition("=")[0], [tok]))
        else:
            groups[-1][1].append(tok)
    return groups


def merged_meso_args(meso_options: Sequence[str], extra_args: Sequence[str]) -> list[str]:
    """The meso model's options (``sumo.meso_options``) that ``sumo.extra_args`` does not set
    itself (SUMO refuses an option given twice; ``extra_args`` wins)."""
    given = {name for name, _ in _option_groups(list(extra_args))}
    return [tok for name, toks in _option_groups(list(meso_options)) if name not in given
            for tok in toks]


def option_value(args: Sequence[str], name: str) -> str | None:
    """The value the SUMO options ``args`` give option ``name`` (without ``--``; the last
    one wins, as in SUMO): ``"--x v"`` or ``"--x=v"``; ``"true"`` for a flag given alone;
    ``None`` when ``args`` do not set it."""
    value = None
    for opt, toks in _option_groups(list(args)):
        if opt != name:
            continue
        head = toks[0]
        value = head.partition("=")[2] if "=" in head else (toks[1] if len(toks) > 1 else "true")
    return value


def option_true(args: Sequence[str], name: str) -> bool:
    """Whether the SUMO options ``args`` switch the boolean option ``name`` on."""
    value = option_value(args, name)
    return value is not None and value.lower() in _TRUE_WORDS


def _bare_name(value: str) -> bool:
    v = value.strip()
    return bool(v) and v not in (".", "..") and not re.search(r"[/\\:~$%\x00]", v)


def check_output_names(path: Path, inputs: Iterable[str]) -> None:
    """Refuse an input file that tells SUMO to write outside its folder or over an input.

    Every ``file``, ``output`` or ``dest`` attribute and every ``<param>`` whose key names a
    file or an output (``device.ssm.file``) must be a bare file name, not one of ``inputs``
    (the run's copied inputs, which may be hard links to the scenario's own files).

    Raises
    ------
    ValueError
        Naming the file, the element and the value.
    """
    names = {str(n) for n in inputs}
    try:
        for _, el in ET.iterparse(path, events=("end",)):
            values = [(a, el.get(a)) for a in OUTPUT_ATTRIBUTES if el.get(a) is not None]
            if el.tag == "param" and _OUTPUT_PARAM.search(el.get("key", "")):
                values.append((f"param {el.get('key')}", el.get("value", "")))
            for what, value in values:
                v = str(value)
                if not _bare_name(v) or v.strip() in names:
                    msg = (f"{path}: <{el.tag} {what}={v!r}> would make SUMO write "
                           f"{'over an input file' if v.strip() in names else 'outside'} "
                           "the run's folder; only a bare file name (no folder) that is not "
                           "an input is allowed")
                    raise ValueError(msg)
            el.clear()
    except ET.ParseError as exc:
        msg = f"{path}: not well-formed XML ({exc})"
        raise ValueError(msg) from exc


def sanitize_config(root: ET.Element, *, source: str) -> None:
    """Check every option of a parsed ``.sumocfg`` (in place: nothing is added).

    Leaves (elements without children) are options: an input-file option of
    :data:`INPUT_FILE_OPTIONS` is kept (the caller rewrites it); any other must be in
    :data:`ALLOWED` with a fitting ``value``.

    Raises
    ------
    ValueError
        Naming ``source`` and the option (e.g. ``<summary-output>``).
    """
    for el in root.iter():
        if len(el) or el is root or not isinstance(el.tag, str) or el.tag in SECTIONS:
            continue
        if el.tag in INPUT_FILE_OPTIONS:
            continue
        if el.tag not in ALLOWED:
            msg = (f"{source}: option <{el.tag}> is not allowed in a scenario's "
                   "configuration (only input files and options that write no file; the run "
                   "writes SUMO's outputs into its run directory)")
            raise ValueError(msg)
        check_option(el.tag, el.get("value", ""), source=source)
