"""Plain SUMO DRT scenarios: persons with taxi rides become requests, taxis become the fleet.

A SUMO demand-responsive-transport scenario is an ordinary ``.sumocfg`` whose route files
hold (SUMO's own conventions, read with :func:`sumolib.xml.parse`):

- persons whose plan has a ``<ride ... lines="taxi"/>`` (any line list naming ``taxi``) or a
  ``<personTrip ... modes="taxi"/>``: each becomes one request (``id`` = person id,
  ``time_s`` = the person's ``depart``, origin = the stage's ``from`` edge, else the end of the
  previous stage, else the person's ``from``/first edge; destination = the stage's ``to``
  edge or the edge of its ``busStop``). Persons whose taxi ride names the same ``group``
  and the same edges share one reservation in SUMO and become one request of
  ``passengers`` = group size (id = the first person's id, ``persons`` lists them all);
- vehicles whose own ``<param key="has.taxi.device" value="true"/>`` or whose vType's says so:
  the fleet (vehicle number = order in the files; start edge = first edge of its route or
  its ``from``; seats = ``personCapacity``, SUMO's default 4 when the type gives none);
- everything else (other vehicles, flows, persons without a taxi stage): background traffic,
  simulated by SUMO as it is.

What is refused (``refused.parquet``, reason and detail) or an error is listed in
``docs/drt.md``. :func:`write_sumocfg` writes the run's SUMO configuration: the original one
with ``--device.taxi.dispatch-algorithm traci`` for the taxi-device mover, or with the route
files replaced by a copy without the taxi persons and the taxis for the plain-vehicle mover
(whose fleet is then the project's own vehicles).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

#: ``personCapacity`` SUMO gives a passenger/taxi-class vehicle type that sets none.
SUMO_DEFAULT_PERSON_CAPACITY = 4

#: Metres a generated taxi departs before the end of its start edge (SUMO's idle taxi needs
#: room to brake for its idling stop; 14.7 m was too little in Bologna).
IDLE_ROOM_M = 25.0

#: Top-level elements of a route file a taxi or a taxi person can be.
_VEHICLE_TAGS = ("vehicle", "trip")
_PERSON_TAGS = ("person",)


class DrtError(ValueError):
    """A DRT scenario cannot be run (no taxi, no taxi person, a taxi without seats, ...)."""


@dataclass(frozen=True)
class Taxi:
    """One taxi of the route files.

    Attributes
    ----------
    id
        SUMO vehicle id.
    edge
        Start edge (first edge of its route, or its ``from``).
    capacity
        ``personCapacity`` (of the vehicle's type).
    depart
        Departure time (s).
    """

    id: str
    edge: str
    capacity: int
    depart: float


@dataclass
class DrtDemand:
    """What :func:`read_drt` found in the route files.

    Attributes
    ----------
    requests
        Request table rows (``id, time_s, origin_edge, destination_edge, passengers,
        persons``), one per taxi reservation, in file order.
    refused
        Rows that cannot be a request at all (``id, reason, detail``), e.g. a ``personFlow``.
    taxis
        The fleet, in file order.
    taxi_persons
        Every person id with a taxi stage (requests and refused).
    background_persons
        Number of persons without a taxi stage (left to SUMO).
    background_vehicles
        Number of vehicles, trips and flows that are not taxis.
    """

    requests: pd.DataFrame
    refused: pd.DataFrame
    taxis: list[Taxi]
    taxi_persons: set[str] = field(default_factory=set)
    background_persons: int = 0
    background_vehicles: int = 0

    @property
    def capacity(self) -> int:
        """The fleet's seats per vehicle (all taxis must have the same)."""
        return self.taxis[0].capacity


def _attr(el: Any, name: str, default: str = "") -> str:
    """Attribute ``name`` (sumolib stores Python keywords such as ``from`` as ``attr_from``)."""
    for key in (name, f"attr_{name}"):
        if el.hasAttribute(key):
            return str(el.getAttribute(key))
    return default


def _params(el: Any) -> dict[str, str]:
    return {p.key: p.value for p in (el.getChild("param") if el.hasChild("param") else [])}


def _true(text: str | None) -> bool:
    return str(text).strip().lower() in ("true", "1", "yes", "on", "x")


def _taxi_lines(text: str | None) -> bool:
    return "taxi" in str(text or "").split()


def _stops(files: list[Path]) -> dict[str, str]:
    """``stop id -> edge`` of every bus/train stop, parking area, ... in ``files``."""
    out: dict[str, str] = {}
    tags = ["busStop", "trainStop", "containerStop", "chargingStation", "parkingArea"]
    for path in files:
        for el in sumolib_parse(path, tags):
            lane = el.getAttributeSecure("lane", "")
            if el.hasAttribute("id") and lane:
                out[el.id] = lane.rsplit("_", 1)[0]
    return out


def sumolib_parse(path: Path, tags: list[str]) -> Any:
    """The top-level elements named ``tags`` of a SUMO XML file (``sumolib.xml.parse``, every
    element with its subtree), with an error naming the file for malformed XML."""
    import sumolib

    try:
        for el in sumolib.xml.parse(str(path)):  # the root's children, in file order
            if not tags or el.name in tags:
                yield el
    except ET.ParseError as exc:  # sumolib parses with ElementTree
        msg = f"{path}: not a readable SUMO XML file ({exc})"
        raise DrtError(msg) from exc
    except OSError as exc:
        msg = f"{path}: cannot be read ({exc})"
        raise DrtError(msg) from exc


def _stage_end(stage: Any, stops: dict[str, str]) -> str:
    """Edge where a person stage ends (``to``, else its stop's edge; ``""`` if unknown)."""
    if stage.hasAttribute("to"):
        return str(stage.to)
    for key in ("busStop", "trainStop", "parkingArea", "containerStop"):
        if stage.hasAttribute(key):
            return stops.get(str(getattr(stage, key)), "")
    if stage.name == "walk" and stage.hasAttribute("edges"):
        return str(stage.edges).split()[-1]
    return ""


def _person_request(person: Any, stops: dict[str, str]) -> dict[str, Any] | None:
    """The request of a person's first taxi stage, or ``None`` without one."""
    prev_end = _attr(person, "from")
    for stage in person.getChildList():
        taxi = (stage.name == "ride" and _taxi_lines(stage.getAttributeSecure("lines", ""))) or (
            stage.name == "personTrip" and _taxi_lines(stage.getAttributeSecure("modes", "")))
        if taxi:
            origin = _attr(stage, "from") or prev_end
            return {"id": str(person.id), "time_s": person.getAttributeSecure("depart", ""),
                    "origin_edge": origin, "destination_edge": _stage_end(stage, stops),
                    "passengers": 1, "persons": str(person.id),
                    "group": str(stage.getAttributeSecure("group", ""))}
        if stage.name in ("ride", "walk", "personTrip", "stop"):
            if stage.name == "walk" and stage.hasAttribute("edges") and not prev_end:
                prev_end = str(stage.edges).split()[0]
            end = _stage_end(stage, stops) if stage.name != "stop" else ""
            if stage.name == "stop":
                end = str(stage.getAttributeSecure("lane", "")).rsplit("_", 1)[0] or prev_end
            prev_end = end or prev_end
    return None


def _merge_groups(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Persons of one ``group`` on the same edges share one reservation: one request."""
    out: list[dict[str, Any]] = []
    by_group: dict[tuple[str, str, str], dict[str, Any]] = {}
    for r in rows:
        key = (r["group"], r["origin_edge"], r["destination_edge"])
        if r["group"] and key in by_group:
            g = by_group[key]
            g["passengers"] += 1
            g["persons"] += " " + r["persons"]
            continue
        if r["group"]:
            by_group[key] = r
        out.append(r)
    for r in out:
        r.pop("group")
    return out


def _vtypes_of(elements: Any, path: Path) -> dict[str, tuple[bool, int]]:
    """``vType id -> (has the taxi device, personCapacity)`` of vType elements."""
    out: dict[str, tuple[bool, int]] = {}
    for vt in elements:
        cap_text = vt.getAttributeSecure("personCapacity", "")
        try:
            cap = int(float(cap_text)) if cap_text != "" else SUMO_DEFAULT_PERSON_CAPACITY
        except ValueError:
            msg = f"{path}: vType {vt.id!r}: personCapacity {cap_text!r} is not a number"
            raise DrtError(msg) from None
        out[str(vt.id)] = (_true(_params(vt).get("has.taxi.device")), cap)
    return out


def _vtypes(files: list[Path]) -> dict[str, tuple[bool, int]]:
    """The vTypes of (additional) files."""
    out: dict[str, tuple[bool, int]] = {}
    for path in files:
        out.update(_vtypes_of(sumolib_parse(path, ["vType"]), path))
    return out


def _depart(path: Path, el: Any) -> float:
    text = str(el.getAttributeSecure("depart", "0"))
    try:
        t = float(text)
    except ValueError:
        msg = (f"{path}: taxi {el.id!r}: depart={text!r} must be a number of seconds (a taxi "
               "must be in the network from the start)")
        raise DrtError(msg) from None
    if not math.isfinite(t):
        msg = f"{path}: taxi {el.id!r}: depart={text!r} is not finite"
        raise DrtError(msg)
    return t


def _start_edge(path: Path, el: Any, routes: dict[str, str]) -> str:
    if el.hasChild("route"):
        return str(el.getChild("route")[0].edges).split()[0]
    if el.hasAttribute("route"):
        edge = routes.get(str(el.route), "")
        if edge:
            return edge
    if _attr(el, "from"):
        return _attr(el, "from")
    if el.hasChild("stop"):  # a taxi waiting on a stop (SUMO's DRT examples)
        stop = el.getChild("stop")[0]
        edge = _attr(stop, "edge") or _attr(stop, "lane").rsplit("_", 1)[0]
        if edge:
            return edge
    msg = f"{path}: taxi {el.id!r} has no route, route id or from edge to start on"
    raise DrtError(msg)


def _vehicle(path: Path, el: Any, vtypes: dict[str, tuple[bool, int]],
             routes: dict[str, str], drt: DrtDemand) -> None:
    """A vehicle, trip or flow: a taxi of the fleet, or background traffic."""
    vtype = str(el.getAttributeSecure("type", "DEFAULT_VEHTYPE"))
    has_type, cap = vtypes.get(vtype, (False, SUMO_DEFAULT_PERSON_CAPACITY))
    own = _params(el).get("has.taxi.device")
    if not (_true(own) if own is not None else has_type):
        drt.background_vehicles += 1
        return
    if el.name == "flow":
        msg = (f"{path}: flow {el.id!r} has the taxi device; give the taxis as single "
               "vehicles (the fleet must be known before the run)")
        raise DrtError(msg)
    if cap <= 0:
        msg = (f"{path}: taxi {el.id!r} (vType {vtype!r}) has personCapacity {cap}: "
               "a taxi needs at least one seat")
        raise DrtError(msg)
    drt.taxis.append(Taxi(str(el.id), _start_edge(path, el, routes), cap, _depart(path, el)))


def _check_sorted(path: Path, el: Any, last: list[float]) -> None:
    """SUMO ignores a vehicle or person that departs before the one above it in its file."""
    text = str(el.getAttributeSecure("begin" if el.name.endswith("Flow") or el.name == "flow"
                                     else "depart", ""))
    try:
        t = float(text)
    except ValueError:
        return  # "triggered", "now", ...: no order to check
    if t < last[0]:
        msg = (f"{path}: {el.name} {el.getAttributeSecure('id', '')!r} departs at {text}, before "
               f"the element above it ({last[0]:g}); SUMO ignores elements out of departure "
               "order, so the file must be sorted (SUMO's tools/route/sort_routes.py)")
        raise DrtError(msg)
    last[0] = t


def _read_routes(route_files: list[Path], vtypes: dict[str, tuple[bool, int]],
                 stops: dict[str, str], drt: DrtDemand) -> tuple[list[dict[str, Any]],
                                                                 list[dict[str, str]]]:
    """One pass over the route files: taxis, taxi persons, background counts."""
    routes: dict[str, str] = {}
    rows: list[dict[str, Any]] = []
    refused: list[dict[str, str]] = []
    for path in route_files:
        last = [-math.inf]
        for el in sumolib_parse(path, []):
            if el.name == "vType":
                vtypes.update(_vtypes_of([el], path))
            elif el.name == "route":
                if el.hasAttribute("id") and el.hasAttribute("edges"):
                    routes[str(el.id)] = str(el.edges).split()[0]
            elif el.name in ("vehicle", "trip", "flow"):
                _check_sorted(path, el, last)
                _vehicle(path, el, vtypes, routes, drt)
            elif el.name in ("person", "personFlow"):
                _check_sorted(path, el, last)
                row = _person_request(el, stops)
                if row is None:
                    drt.background_persons += 1
                    continue
                drt.taxi_persons.add(str(el.id))
                if el.name == "personFlow":
                    refused.append({"id": str(el.id), "reason": "person_flow",
                                    "detail": f"{path.name}: personFlow with a taxi stage "
                                              "(give single persons)"})
                    continue
                rows.append(row)
    return rows, refused


def read_drt(route_files: list[Path], additional_files: Sequence[Path] = ()) -> DrtDemand:
    """Read the taxi persons and the taxis of a scenario's route files.

    Parameters
    ----------
    route_files
        The ``.sumocfg``'s route files (persons, taxis, background traffic).
    additional_files
        Its additional files (vTypes, bus stops a ride may name).

    Raises
    ------
    DrtError
        If a file is unreadable, there is no taxi or no person with a taxi stage, a taxi has
        no seat, taxis have different capacities, or a taxi is a flow.
    """
    stops = _stops(list(additional_files) + list(route_files))
    vtypes = _vtypes(list(additional_files))
    drt = DrtDemand(requests=pd.DataFrame(), refused=pd.DataFrame(), taxis=[])
    rows, refused = _read_routes(list(route_files), vtypes, stops, drt)
    names = ", ".join(str(p) for p in route_files) or "(no route files)"
    if not drt.taxis:
        msg = (f"{names}: no vehicle with the taxi device (<param key=\"has.taxi.device\" "
               "value=\"true\"/> on the vehicle or its vType): a DRT scenario needs a taxi fleet")
        raise DrtError(msg)
    caps = sorted({t.capacity for t in drt.taxis})
    if len(caps) > 1:
        msg = (f"{names}: taxis have different personCapacity {caps}; the project's fleet has "
               "one capacity (give all taxis one vType)")
        raise DrtError(msg)
    if not rows and not refused:
        msg = (f"{names}: no person with a taxi stage (<ride lines=\"taxi\"/> or "
               "<personTrip modes=\"taxi\"/>): nothing to dispatch")
        raise DrtError(msg)
    cols = ["id", "time_s", "origin_edge", "destination_edge", "passengers", "persons"]
    drt.requests = pd.DataFrame(_merge_groups(rows), columns=cols)
    drt.refused = pd.DataFrame(refused, columns=["id", "reason", "detail"])
    return drt


def has_taxi_persons(route_files: list[Path]) -> bool:
    """Whether any route file holds a person with a taxi stage (for sidecar-less runs)."""
    for path in route_files:
        if not Path(path).is_file():
            continue
        for el in sumolib_parse(Path(path), ["person"]):
            if _person_request(el, {}) is not None:
                return True
    return False


def dispatch_algorithm(sumocfg: Path, extra_args: list[str]) -> str:
    """``device.taxi.dispatch-algorithm`` of the run ('' if neither config nor args set it)."""
    value = ""
    try:
        root = ET.parse(sumocfg).getroot()
    except (ET.ParseError, OSError) as exc:
        msg = f"{sumocfg}: not a readable SUMO configuration ({exc})"
        raise DrtError(msg) from exc
    for el in root.iter("device.taxi.dispatch-algorithm"):
        value = el.get("value", "")
    for k, arg in enumerate(extra_args):
        if arg == "--device.taxi.dispatch-algorithm" and k + 1 < len(extra_args):
            value = extra_args[k + 1]
        elif arg.startswith("--device.taxi.dispatch-algorithm="):
            value = arg.split("=", 1)[1]
    return value


def write_background_routes(route_files: list[Path], drt: DrtDemand, out: Path, *,
                            persons: set[str] | None = None, taxis: bool = True) -> Path:
    """Copy of the route files without some persons and the taxis, in one file.

    ``persons`` (default: every taxi person) and, with ``taxis``, the taxis are left out:
    the plain-vehicle mover's background, or (``persons`` = the refused ones, ``taxis =
    False``) the taxi-device mover's routes without the persons SUMO could not load (an
    unknown edge is fatal to SUMO). Every other top-level element is written back unchanged
    (``sumolib`` objects' ``toXML``), in file order.
    """
    drop_persons = drt.taxi_persons if persons is None else persons
    drop_taxis = {t.id for t in drt.taxis} if taxis else set()
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w", encoding="utf-8") as fh:
        fh.write('<?xml version="1.0" encoding="UTF-8"?>\n<routes>\n')
        for path in route_files:
            for el in sumolib_parse(path, []):
                eid = str(el.getAttributeSecure("id", ""))
                if el.name in (*_PERSON_TAGS, "personFlow") and eid in drop_persons:
                    continue
                if el.name in _VEHICLE_TAGS and eid in drop_taxis:
                    continue
                fh.write(el.toXML(initialIndent="    "))
        fh.write("</routes>\n")
    return out


def _is_output(tag: str) -> bool:
    """A ``.sumocfg`` option naming a file SUMO writes (``*-output*``, logs, state saves)."""
    return "output" in tag or tag in ("log", "message-log", "error-log", "save-state.files")


def write_sumocfg(sumocfg: Path, out: Path, *, route_files: list[Path] | None,
                  taxi_device: bool) -> Path:
    """The run's SUMO configuration: ``sumocfg`` with absolute file names, and

    ``route_files`` instead of its own (``None``: keep them), plus
    ``device.taxi.dispatch-algorithm = traci`` when ``taxi_device``.
    """
    tree = ET.parse(sumocfg)
    root = tree.getroot()
    for el in root.iter():
        value = el.get("value")
        if not value or el.tag in ("device.taxi.dispatch-algorithm",) or _is_output(el.tag):
            continue  # outputs stay relative: written into the run directory, never elsewhere
        parts = [v.strip() for v in value.split(",") if v.strip()]
        paths = [Path(v) if Path(v).is_absolute() else sumocfg.parent / v for v in parts]
        if parts and all(p.is_file() for p in paths):
            el.set("value", ",".join(str(p.resolve()) for p in paths))
    if route_files is not None:
        for el in list(root.iter("route-files")):
            el.set("value", ",".join(str(Path(p).resolve()) for p in route_files))
    if taxi_device:
        proc = root.find("processing")
        if proc is None:
            proc = ET.SubElement(root, "processing")
        for el in list(root.iter("device.taxi.dispatch-algorithm")):
            el.set("value", "traci")
        if not list(root.iter("device.taxi.dispatch-algorithm")):
            ET.SubElement(proc, "device.taxi.dispatch-algorithm", value="traci")
    out.parent.mkdir(parents=True, exist_ok=True)
    tree.write(out, encoding="UTF-8", xml_declaration=True)
    return out


def resolve(scn: Any) -> None:
    """Read a DRT scenario's route files now (they were built after loading) and fill its
    fleet size and capacity (``fleet.placement = "routes"``) into ``scn.settings``."""
    if scn.drt is not None or not scn.settings["requests"].get("from_routes"):
        return
    scn.drt = read_drt(scn.route_files, [p for p in scn.additional_files if p.is_file()])
    fleet = scn.settings["fleet"]
    if fleet["placement"] == "routes":
        fleet["size"], fleet["capacity"] = len(scn.drt.taxis), scn.drt.capacity
        scn.typed = None  # the typed settings are rebuilt from the tables


def apply_drt_defaults(data: dict[str, Any], drt: DrtDemand, *, source: str) -> None:
    """Fill the sidecar data of a DRT scenario with what the route files say.

    ``requests.from_routes = true``; ``fleet.placement = "routes"`` and ``scenario.mover =
    "taxi"`` unless given; with ``placement = "routes"`` the fleet's size and capacity are the
    taxis' (a different value given is an error); ``scenario.horizon_s`` (unless given) is the
    first whole minute after the last request time.
    """
    req = data.setdefault("requests", {})
    fleet = data.setdefault("fleet", {})
    scn = data.setdefault("scenario", {})
    if not all(isinstance(x, dict) for x in (req, fleet, scn)):
        return  # validate() names the section that is not a table
    req.setdefault("from_routes", True)
    fleet.setdefault("placement", "routes")
    scn.setdefault("mover", "taxi")
    if fleet["placement"] == "routes":
        for key, value in (("size", len(drt.taxis)), ("capacity", drt.capacity)):
            if key in fleet and fleet[key] != value:
                msg = (f"{source}: fleet.{key} = {fleet[key]!r} but fleet.placement = 'routes' "
                       f"takes the route files' taxis ({key} {value})")
                raise DrtError(msg)
            fleet[key] = value
    if "horizon_s" not in scn:
        times = pd.to_numeric(drt.requests["time_s"], errors="coerce")
        last = float(times.max()) if times.notna().any() else 0.0
        scn["horizon_s"] = int(60 * (math.floor(max(last, 0.0) / 60.0) + 1))


@dataclass(frozen=True)
class RunLimits:
    """What :func:`prepare_run` needs of the settings (so this module never imports them).

    Attributes
    ----------
    horizon_s, snap_max_m, capacity
        ``scenario.horizon_s``, ``requests.snap_max_m``, ``fleet.capacity``.
    vclass
        ``network.vclass`` (named in errors).
    extra_args
        ``sumo.extra_args`` (checked for ``device.taxi.dispatch-algorithm``).
    """

    horizon_s: float
    snap_max_m: float
    capacity: int
    vclass: str = "passenger"
    extra_args: tuple[str, ...] = ()


@dataclass(frozen=True)
class DrtRun:
    """A DRT scenario made ready for one run (:func:`prepare_run`).

    Attributes
    ----------
    table
        The requests (accepted and refused rows, the route-file refusals included).
    start_edges
        Start edge number of every taxi (vehicle ``i`` = ``taxis[i]``).
    taxis
        SUMO ids of the taxis.
    persons
        Per accepted request (``table.accepted`` order): the SUMO person ids it carries.
    refused_persons
        Persons with a taxi stage that are not a request (removed from SUMO when they appear).
    sumocfg
        The SUMO configuration the mover runs (in the run directory).
    """

    table: Any
    start_edges: Any
    taxis: list[str]
    persons: list[tuple[str, ...]]
    refused_persons: frozenset[str]
    sumocfg: Path


def prepare_run(scn: Any, net: Any, out: Path, *, taxi_device: bool,
                limits: RunLimits) -> DrtRun:
    """Requests, fleet and SUMO configuration of a DRT scenario for a run into ``out``.

    Writes ``out/drt/requests.csv`` (the request table read from the route files, loaded and
    validated like any table: unknown or unreachable edges, times outside the horizon, ... are
    refused with their reason), and ``out/drt/<stem>.sumocfg`` (plus, for the plain-vehicle
    mover, ``out/drt/background.rou.xml``, the route files without taxi persons and taxis).

    Raises
    ------
    DrtError
        If a taxi starts on an edge the fleet may not use.
    """
    import numpy as np

    from .requests import RequestTable, load_requests, write_request_table

    drt: DrtDemand = scn.drt if scn.drt is not None else read_drt(
        scn.route_files, [p for p in scn.additional_files if p.is_file()])
    folder = out / "drt"
    csv = write_request_table(drt.requests, folder / "requests.csv")
    loaded = load_requests(csv, net, horizon_s=limits.horizon_s, snap_max_m=limits.snap_max_m,
                           max_passengers=limits.capacity)
    extra = drt.refused.assign(row=np.arange(len(drt.requests), len(drt.requests)
                                             + len(drt.refused)))
    refused = pd.concat([loaded.refused, extra[["row", "id", "reason", "detail"]]],
                        ignore_index=True)
    table = RequestTable(loaded.accepted, refused, str(csv))
    persons_of = dict(zip(drt.requests["id"].astype(str), drt.requests["persons"].astype(str),
                          strict=True))
    persons = [tuple(persons_of[str(i)].split()) for i in table.accepted["id"]]
    served = {p for ps in persons for p in ps}
    start = []
    for t in drt.taxis:
        if not net.has_edge(t.edge):
            msg = (f"taxi {t.id!r} starts on edge {t.edge!r}, which is not a {limits.vclass} "
                   "edge of the network")
            raise DrtError(msg)
        start.append(net.edge_index(t.edge))
    if taxi_device:
        algo = dispatch_algorithm(scn.sumocfg, list(limits.extra_args))
        if algo not in ("", "traci"):
            msg = (f"{scn.sumocfg}: device.taxi.dispatch-algorithm = {algo!r}; the taxi-device "
                   "mover dispatches the taxis itself and needs 'traci' (or leave it unset)")
            raise DrtError(msg)
        refused_persons = drt.taxi_persons - served
        routes = None
        if refused_persons:
            routes = [write_background_routes(scn.route_files, drt, folder / "routes.rou.xml",
                                              persons=refused_persons, taxis=False)]
        cfg = write_sumocfg(scn.sumocfg, folder / scn.sumocfg.name, route_files=routes,
                            taxi_device=True)
    else:
        bg = write_background_routes(scn.route_files, drt, folder / "background.rou.xml")
        cfg = write_sumocfg(scn.sumocfg, folder / scn.sumocfg.name, route_files=[bg],
                            taxi_device=False)
    return DrtRun(table, np.array(start, dtype=np.int64), [t.id for t in drt.taxis], persons,
                  frozenset(drt.taxi_persons - served), cfg)


def write_drt_routes(path: Path, requests: pd.DataFrame, taxis: Sequence[tuple[str, str]], *,
                     capacity: int, net: Any, background: Sequence[str] = ()) -> Path:
    """Write a plain SUMO DRT route file: one person per request, one taxi per fleet vehicle.

    Parameters
    ----------
    path
        Route file to write.
    requests
        ``id, time_s, origin_edge, destination_edge`` (a request table; ``passengers`` > 1
        becomes that many persons of one ``group``).
    taxis
        ``(id, start edge)`` of every taxi (depart 0).
    capacity
        ``personCapacity`` of the taxi vType.
    net
        ``sumolib`` net (edge lengths: a person waits at the end of its origin edge, where the
        dispatcher plans the pickup).
    background
        Extra top-level XML elements (already sorted among themselves, depart 0).
    """
    from xml.sax.saxutils import quoteattr

    items: list[tuple[float, int, str]] = []
    for k, (tid, edge) in enumerate(taxis):
        # near the end (the plain mover parks there) with room for SUMO's idle stop: a taxi
        # departing closer to the end finds no place to stop and leaves the network
        e = net.getEdge(str(edge))
        pos = max(e.getLength() - IDLE_ROOM_M, 0.0)
        lane = next((ln for ln in e.getLanes() if ln.allows("taxi")), e.getLanes()[0])
        # SUMO's DRT form (drtOnline's too): a trip waiting on a person-triggered stop
        items.append((0.0, k, f'    <trip id={quoteattr(tid)} type="rp_drt_taxi" depart="0" '
                              f'departPos="{pos:.2f}"><stop lane={quoteattr(lane.getID())} '
                              'triggered="person"/></trip>'))
    items += [(0.0, len(items) + k, el) for k, el in enumerate(background)]
    has_pax = "passengers" in requests.columns
    for k, r in enumerate(requests.itertuples(index=False)):
        pos = net.getEdge(str(r.origin_edge)).getLength()
        n = int(r.passengers) if has_pax else 1
        for j in range(n):
            pid = str(r.id) if n == 1 else f"{r.id}.{j}"
            group = f' group={quoteattr(str(r.id))}' if n > 1 else ""
            items.append((float(r.time_s), len(taxis) + 1 + k,
                          f'    <person id={quoteattr(pid)} depart="{float(r.time_s):.2f}" '
                          f'departPos="{pos:.2f}"><ride from={quoteattr(str(r.origin_edge))} '
                          f'to={quoteattr(str(r.destination_edge))} lines="taxi"{group}/>'
                          "</person>"))
    items.sort(key=lambda x: (x[0], x[1]))
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", encoding="utf-8") as fh:
        fh.write('<?xml version="1.0" encoding="UTF-8"?>\n<routes>\n')
        fh.write(f'    <vType id="rp_drt_taxi" vClass="taxi" personCapacity="{int(capacity)}" '
                 'sigma="0" speedDev="0">\n'
                 '        <param key="has.taxi.device" value="true"/>\n    </vType>\n')
        for _, _, text in items:
            fh.write(text + "\n")
        fh.write("</routes>\n")
    return path
