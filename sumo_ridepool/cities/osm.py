"""OpenStreetMap -> SUMO net for ridepooling (passenger roads, geo-referenced, strongly connected).

netconvert options used (see :func:`osm_netconvert_args`) and why
------------------------------------------------------------------
``--osm-files`` and SUMO's default OSM type map; ``--proj.utm`` (geo-referenced: lon/lat
snapping works).
``--keep-edges.by-vclass passenger``
    Only roads cars may use (drops footways, cycleways, rail, ...).
``--remove-edges.isolated``
    Drops edges without connections to the rest.
``--geometry.remove``
    Merges chains of edges through geometry-only nodes (fewer nodes, same roads).
``--ramps.guess``
    Adds acceleration lanes at motorway ramps.
``--junctions.join``
    Joins the clusters of OSM nodes that form one real intersection (dual carriageways).
``--tls.guess-signals``, ``--tls.discard-simple``, ``--tls.join``
    Traffic lights from OSM ``highway=traffic_signals`` nodes around an intersection, dropping
    lights at simple (non-intersection) nodes, joined per intersection.
``--tls.default-type actuated``
    Gap-actuated signal plans (closer to real control than fixed time). ``tls=False`` uses
    ``--tls.discard-loaded`` instead: no traffic lights at all.
``--osm.turn-lanes``, ``--osm.lane-access``
    Use the OSM turn-lane and lane-access tags where present.
``--edges.join``
    Merges parallel edges that connect the same nodes with identical geometry.
``--output.street-names``
    Keeps the street names (``name`` attribute) for readability.
``--no-internal-links`` (``internal_links=False``, default)
    As for Manhattan: much faster simulation and re-planning; pass ``internal_links=True`` for
    junction realism.

After netconvert the edges outside the largest strongly connected component of SUMO's own
edge-to-edge connections are removed with a second netconvert pass on the net
(``--keep-edges.input-file``), iterated until stable: every kept edge can reach every other.

``.osm.pbf`` is not read by netconvert; it is first converted to OSM XML with the ``osmium``
command (package osmium-tool) or the ``osmium`` Python module if either is installed.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

from ..errors import ToolError
from .common import count_warnings, run_tool, say, sumo_binary
from .scc import prune_net_to_scc


def osm_netconvert_args(
    osm_file: Path, out_file: Path, *, internal_links: bool = False, tls: bool = True
) -> list[str]:
    """The netconvert command line for an OSM XML file (see the module docstring)."""
    args = [
        sumo_binary("netconvert"),
        "--osm-files",
        str(osm_file),
        "--output-file",
        str(out_file),
        "--proj.utm",
        "--keep-edges.by-vclass",
        "passenger",
        "--remove-edges.isolated",
        "--geometry.remove",
        "--ramps.guess",
        "--junctions.join",
        "--edges.join",
        "--osm.turn-lanes",
        "--osm.lane-access",
        "--output.street-names",
    ]
    if tls:
        args += [
            "--tls.guess-signals",
            "--tls.discard-simple",
            "--tls.join",
            "--tls.default-type",
            "actuated",
        ]
    else:
        args += ["--tls.discard-loaded"]  # (with --tls.discard-simple netconvert 1.28 keeps one)
    if not internal_links:
        args.append("--no-internal-links")
    return args


def pbf_to_osm(pbf_file: Path, osm_file: Path) -> None:
    """Convert ``.osm.pbf`` to OSM XML with osmium (command line tool or Python module).

    Raises
    ------
    RuntimeError
        If neither the ``osmium`` command nor the ``osmium`` Python module is available, or
        the conversion fails.
    """
    exe = shutil.which("osmium")
    if exe:
        proc = subprocess.run(
            [exe, "cat", str(pbf_file), "-o", str(osm_file), "--overwrite"],
            capture_output=True,
            text=True,
            check=False,
        )
        if proc.returncode != 0:
            msg = f"osmium cat {pbf_file} failed: {proc.stderr.strip()}"
            raise ToolError(msg)
        return
    try:
        import osmium  # type: ignore[import-not-found]
    except ImportError:
        msg = (
            f"{pbf_file}: netconvert cannot read .osm.pbf; install osmium-tool (apt-get install "
            "osmium-tool) or the osmium Python module (pip install osmium), or pass OSM XML"
        )
        raise ToolError(msg) from None
    writer = osmium.SimpleWriter(str(osm_file))
    try:
        for obj in osmium.FileProcessor(str(pbf_file)):
            writer.add(obj)
    finally:
        writer.close()


def build_osm_net(
    osm_file: str | Path,
    out_file: str | Path,
    *,
    internal_links: bool = False,
    tls: bool = True,
    keep_scc: bool = True,
    extra_args: list[str] | None = None,
    progress: bool = True,
) -> Path:
    """Build a SUMO net of the passenger roads of an OSM file.

    Parameters
    ----------
    osm_file
        ``.osm``, ``.osm.gz`` or ``.osm.pbf`` (pbf needs osmium, see :func:`pbf_to_osm`).
    out_file
        The ``.net.xml`` to write (its folder is created); the netconvert log goes next to it
        (``<stem>.netconvert.log``).
    internal_links
        Build internal junction lanes (default no).
    tls
        Guess traffic lights from OSM signals (default yes); ``False`` builds none.
    keep_scc
        Keep only the largest strongly connected component of edges (default yes).
    extra_args
        More netconvert options, appended last (they override).
    progress
        Print what is done.

    Returns
    -------
    Path
        ``out_file``.

    Raises
    ------
    FileNotFoundError
        If ``osm_file`` is missing.
    RuntimeError
        If netconvert fails or no edge is left.
    """
    osm_file = Path(osm_file)
    out_file = Path(out_file)
    if not osm_file.is_file():
        msg = f"OSM file not found: {osm_file}"
        raise FileNotFoundError(msg)
    out_file.parent.mkdir(parents=True, exist_ok=True)
    stem = out_file.name.removesuffix(".gz").removesuffix(".xml").removesuffix(".net")
    log_file = out_file.with_name(f"{stem}.netconvert.log")
    t0 = time.perf_counter()
    src = osm_file
    tmp_osm = None
    if osm_file.name.endswith(".pbf"):
        tmp_osm = out_file.with_name(f".{stem}.{os.getpid()}.osm")
        say(progress, f"[osm] converting {osm_file} to OSM XML")
        pbf_to_osm(osm_file, tmp_osm)
        src = tmp_osm
    tmp_net = out_file.with_name(f".{stem}.{os.getpid()}.net.xml")
    try:
        say(progress, f"[osm] netconvert {src}")
        args = osm_netconvert_args(src, tmp_net, internal_links=internal_links, tls=tls)
        run_tool(args + list(extra_args or []), log_file, what="netconvert")
        if keep_scc:
            prune_net_to_scc(
                tmp_net,
                log_file.with_suffix(".scc.log"),
                internal_links=internal_links,
                progress=progress,
                tag="osm",
            )
        os.replace(tmp_net, out_file)
    finally:
        tmp_net.unlink(missing_ok=True)
        if tmp_osm is not None:
            tmp_osm.unlink(missing_ok=True)
    say(
        progress,
        f"[osm] wrote {out_file} ({count_warnings(log_file)} netconvert warnings, "
        f"{time.perf_counter() - t0:.1f} s)",
    )
    return out_file
