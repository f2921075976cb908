"""Export a project scenario as a plain SUMO DRT scenario (``tools/drt_scenario.py``).

Each accepted request becomes a person with a taxi ride, each vehicle of the fleet a taxi
(:func:`sumo_ridepool.drt.write_drt_routes`); see :func:`export_scenario` and docs/drt.md.
Kept apart from :mod:`sumo_ridepool.drt` (which the settings import) so that this module can
use the composition root.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pandas as pd

from .drt import DrtError, write_drt_routes

#: Sidecar sections an exported DRT scenario copies from its source scenario.
_COPIED = ("network", "constraints", "costs", "dispatcher", "anticipation", "rates", "sumo")
#: ``[build]`` keys kept per recipe (what builds the net / links the files; no demand).
_BUILD_KEYS = {"builtin": ("recipe", "grid", "grid_length_m"),
               "sumo_scenario": ("recipe", "data_root", "data_folder")}


def _toml_lines(section: str, values: dict[str, Any]) -> list[str]:
    import json

    lines = [f"[{section}]"]
    for key, value in values.items():
        if isinstance(value, dict):
            msg = f"[{section}] {key}: nested tables are not exported"
            raise DrtError(msg)
        lines.append(f"{key} = {json.dumps(value, ensure_ascii=False)}")
    return [*lines, ""]


def _net_file_as_written(scn: Any, root: ET.Element) -> Path:
    """The source sumocfg's own ``net-file`` (re-based on its folder), else the resolved net.

    A recipe such as ``sumo_scenario`` links the network into ``networks/generated/`` and
    resolves it to the data folder; the exported sumocfg must name the link as the source
    does, not the data folder, so it still works after ``scenarios copy`` and on a machine
    whose data live elsewhere.
    """
    for el in root.iter("net-file"):
        value = (el.get("value") or "").strip()
        if value and "," not in value:
            p = Path(value)
            return p if p.is_absolute() else scn.sumocfg.parent / p
    return Path(scn.net_file)


def export_scenario(scn: Any, out: Path, *, progress: bool = False) -> dict[str, Any]:
    """Write the project scenario ``scn`` as a plain DRT scenario ``out.{sumocfg,rou.xml,toml}``.

    Its accepted requests become persons with a taxi ride (one per passenger, a ``group`` for
    several), its fleet (``fleet.placement`` with ``scenario.seed``, as a run places it) taxis
    of ``personCapacity = fleet.capacity`` parked at the end of their start edges; the
    ``.sumocfg`` names the source's net, additional and route files (background traffic)
    plus the new route file; the sidecar holds only what the route files cannot say (build
    recipe of the net, network, constraints, costs, dispatcher, anticipation settings of the
    source) with ``requests.from_routes``, ``fleet.placement = "routes"`` and the taxi-device
    mover. A ``builtin`` source's net is renamed ``<out>.net.xml`` (what that recipe derives).

    Returns
    -------
    dict
        ``requests``, ``persons``, ``taxis`` and the files written.
    """
    import os

    import numpy as np

    from .compose import place_vehicles, prepare
    from .network import load_network
    from .requests import load_requests

    prepare(scn, progress)
    st = scn.st
    net = load_network(scn.net_file, vclass=st.network.vclass, turn_aware=st.network.turn_aware)
    table = load_requests(scn.path(st.requests.file), net, horizon_s=st.scenario.horizon_s,
                          snap_max_m=st.requests.snap_max_m, max_passengers=st.fleet.capacity)
    starts = place_vehicles(scn, net, np.random.default_rng(st.scenario.seed))
    acc = table.accepted
    reqs = pd.DataFrame({"id": acc["id"].astype(str), "time_s": acc["time_s"],
                         "origin_edge": [net.edge_ids[e] for e in acc["origin"]],
                         "destination_edge": [net.edge_ids[e] for e in acc["destination"]],
                         "passengers": acc["passengers"]})
    folder = out.parent
    folder.mkdir(parents=True, exist_ok=True)
    sumo_net = net.sumo_net()  # parsed once, validated (network.read_sumo_net)
    taxis = [(f"taxi{i}", net.edge_ids[int(e)]) for i, e in enumerate(starts)]
    rou = write_drt_routes(out.with_suffix(".rou.xml"), reqs, taxis,
                           capacity=st.fleet.capacity, net=sumo_net)
    recipe = str(scn.settings["build"].get("recipe", ""))
    tree = ET.parse(scn.sumocfg)
    root = tree.getroot()
    net_file = (scn.net_file.with_name(f"{out.name}.net.xml") if recipe == "builtin"
                else _net_file_as_written(scn, root))

    def rel(p: Path) -> str:
        return os.path.relpath(p, folder)

    for el in root.iter("net-file"):
        el.set("value", rel(net_file))
    for tag in ("additional-files", "route-files"):
        for el in root.iter(tag):
            paths = [Path(v.strip()) for v in el.get("value", "").split(",") if v.strip()]
            el.set("value", ",".join(rel(p if p.is_absolute() else scn.sumocfg.parent / p)
                                     for p in paths))
    inp = root.find("input")
    if inp is None:
        inp = ET.SubElement(root, "input")
    routes_el = root.find(".//route-files")
    if routes_el is None:
        routes_el = ET.SubElement(inp, "route-files", value="")
    values = [v for v in routes_el.get("value", "").split(",") if v]
    routes_el.set("value", ",".join([*values, rou.name]))
    cfg = out.with_suffix(".sumocfg")
    tree.write(cfg, encoding="UTF-8", xml_declaration=True)
    s = scn.settings
    lines = [f"# Plain SUMO DRT scenario exported from {scn.sumocfg.name} "
             "by tools/drt_scenario.py:",
             f"# the requests are the persons of {rou.name}, the fleet its taxis; only what",
             "# the route files cannot say is here (docs/drt.md).", ""]
    sc = {k: s["scenario"][k] for k in ("seed", "horizon_s", "drain_s")}
    lines += _toml_lines("scenario", {"name": out.name, **sc, "mover": "taxi"})
    build = {k: s["build"][k] for k in _BUILD_KEYS.get(recipe, ()) if k in s["build"]}
    if build:
        lines += _toml_lines("build", build)
    lines += _toml_lines("requests", {"from_routes": True})
    lines += _toml_lines("fleet", {"placement": "routes"})
    for section in _COPIED:
        if s.get(section):
            lines += _toml_lines(section, dict(s[section]))
    sidecar = out.with_suffix(".toml")
    sidecar.write_text("\n".join(lines), encoding="utf-8")
    n_persons = int(reqs["passengers"].sum())
    return {"requests": len(reqs), "persons": n_persons, "taxis": len(taxis),
            "files": [str(cfg), str(rou), str(sidecar)]}
