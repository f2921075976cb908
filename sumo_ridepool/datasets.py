"""The public data sets of the real-city scenarios: where they are, and their download.

``python -m sumo_ridepool data list`` shows every data set and where it was found;
``python -m sumo_ridepool data fetch NAME`` downloads one from its upstream source (a pinned
commit of a public repository) with :mod:`pooch`, checks every file against its pinned
SHA-256 and prints the folder it filled. The data location is
:func:`~sumo_ridepool.cities.common.default_data_root`: ``$SUMO_RIDEPOOL_DATA``, else the
per-user data folder (``platformdirs``), else ``../shared/data`` next to a checkout; ``fetch``
writes into ``$SUMO_RIDEPOOL_DATA`` or the per-user folder (``--dest`` chooses another).

The pinned checksums are those of the byte-for-byte copies described in each folder's
``SOURCE.md``. ``--mirror URL`` reads every file from ``URL/<data set>/<file>`` instead (a
data root served over HTTP, e.g. a local copy).
"""

from __future__ import annotations

import argparse
import logging
from dataclasses import dataclass
from pathlib import Path

from .cities.common import data_root_candidates, default_data_root, user_data_root
from .errors import ToolError

log = logging.getLogger(__name__)

RAW = "https://raw.githubusercontent.com"
WALLAR = f"{RAW}/wallarelvo/nyc-taxi-analysis/6d166f2b6cc22a8ded20ab0930db4ee9c2f54db7"
DEBS = f"{RAW}/mangalaman93/debs2015/0cf99de2ef6a1fa58269a51daff81acf7c376ac8"
SAMZRAT = f"{RAW}/samzrat/debs2015/ea9c28c2eaf9a567d3d54b5d9e4dab0dbff274f3"
RHADOOP = f"{RAW}/andrie/RHadoop-tutorial/87eb3a7609f141d073358dc8b04cbf38fd5b0918"
TBD = f"{RAW}/ni1o1/transbigdata/6edcbea283402e5efcac39896828cbaa98ca198f"
DLR = f"{RAW}/DLR-TS/sumo-scenarios/629e34cb444db1c7c48c852760af7b4349248837"


@dataclass(frozen=True)
class DataFile:
    """One file of a data set.

    Attributes
    ----------
    name
        File name inside the data set's folder.
    url
        Upstream URL (a pinned commit).
    sha256
        SHA-256 of the file's bytes (hex).
    """

    name: str
    url: str
    sha256: str


@dataclass(frozen=True)
class DataSet:
    """A data set: a folder under the data root.

    Attributes
    ----------
    name
        Folder name (what ``data fetch`` takes).
    what
        One line: what it is and which scenarios use it.
    files
        Its files.
    """

    name: str
    what: str
    files: tuple[DataFile, ...]


def _f(name: str, url: str, sha256: str) -> DataFile:
    return DataFile(name, url, sha256)


DATASETS: tuple[DataSet, ...] = (
    DataSet("manhattan-network-wallar",
            "the paper's Manhattan graph, hourly travel times (manhattan*)", (
                _f("points.csv", f"{WALLAR}/data/nyc-graph/points.csv",
                   "a091701ae01191fc3ac57f7bcb8bf5407f78a100c587e35166c906745ef5e085"),
                _f("edges.csv", f"{WALLAR}/data/nyc-graph/edges.csv",
                   "6a14b7e501d76c6221c19921e56e270a2c002aef5467936d187c117173d55405"),
                _f("week.csv", f"{WALLAR}/data/nyc-graph/week.csv",
                   "2d4f96c4e5dabb1b70e264d91963061e7690f1b8fa0e73e556e816d38aa91392"),
                _f("sat.csv", f"{WALLAR}/data/nyc-graph/sat.csv",
                   "e701d2b0704458b69941f906e0a46651ad609a53ed641b8af4a74c4d410b8252"),
                _f("sun.csv", f"{WALLAR}/data/nyc-graph/sun.csv",
                   "4365f62cf045eb11a7895ec9b5e1c02a78c28d690630c2744f6885d44fe9785d"),
                _f("nyc_poly.kml", f"{WALLAR}/data/nyc_poly.kml",
                   "4cdbb8a1df77f9c98a31dc776cc127dc6613d9f2b5d4c61910378cb94ebb8b81"),
                _f("stations.csv", f"{WALLAR}/data/stations.csv",
                   "3ce17df2632da8d40ed2a21561a76ef29d3db3e94a01a69570a68fe35e91000b"),
                _f("stations_mod.csv", f"{WALLAR}/data/stations_mod.csv",
                   "9ffbc0e780b2abe7ad9f9941ba16e16b5e50acefba39442748bf2ba52c25e198"),
            )),
    DataSet("nyc-taxi-2013-01-samples",
            "NYC yellow-taxi trips of January 2013 (manhattan*)", (
                _f("debs2015_sorted_data_2013-01-01_first10004.csv", f"{DEBS}/out/sorted_data.csv",
                   "a6ecab7b076d038fd5e6fe8f09761d67c487425b143b98e4e16dff7ab4ac51ea"),
                _f("trip_data_1_head999_samzrat_1.csv", f"{SAMZRAT}/src/main/resources/1.csv",
                   "572057a27bd718ba42f3976b845b6fd8e0d061bd147f60dc3aa93c0dedefa127"),
                _f("trip_data_1_sample_1in1000_rhadoop.csv",
                   f"{RHADOOP}/data/trip_data_1_sample.csv",
                   "da67761700953731c018dce56dcec66c3bf09d7ceb3baaf6815c88e94d7e5841"),
            )),
    DataSet("shenzhen-futian-osmnx", "west Futian, Shenzhen: an OSMnx GraphML (shenzhen)", (
        _f("G.graphml", f"{TBD}/src/transbigdata/tests/data/G.graphml",
           "8a71adc944ae12c0d664f1f5d5fd501cd700061065c80ca0dfa7c0ab3699b658"),
    )),
    DataSet("sumo-bologna-acosta",
            "SUMO's Bologna Andrea Costa scenario, count-calibrated traffic (bologna-acosta)",
            tuple(_f(name, f"{DLR}/bologna/acosta/{name}", sha) for name, sha in (
                ("acosta_buslanes.net.xml",
                 "1d6e736bf524dcfebdda7e4f460fc518ad3d0aa28203ef74d5797b70dff72091"),
                ("acosta.rou.xml",
                 "2f61eb2b27af2ef40038943b17a5fc7cad70bfbd042bcca2c12b3a723b0eaf8a"),
                ("acosta_busses.rou.xml",
                 "71cc87961b9c05a9b76613ef1bb1a253f8340939f77e39668dbc590c9f1c4c0b"),
                ("acosta_vtypes.add.xml",
                 "506566e9a28c51e9e3a20379894f5511f58089e614e5deb6e6503fd06a4093f9"),
                ("acosta_bus_stops.add.xml",
                 "157b84393e39a75f148428256f61d6c2e770d8e327c5ea97394b726e36ca381f"),
                ("acosta_tls.add.xml",
                 "3a1976d35a5b17db8afc1e44d6b9ba037c8339c5bfbffa65d7e6e6caece15d5c"),
                ("acosta_detectors.add.xml",
                 "652c9add3f906d3c6842c28f6487fe5e9a821c5004a7ffbd5a587830cf6d18a8"),
                ("run.sumocfg",
                 "585c860cb458fd62544a475a7acea81d7cf374fe0b422eb708a6a0cd3f6d7b4d"),
                ("settings.gui.xml",
                 "f19aaebeb9fccbd128461414b4cc2d6bdd62f936ec6f184b76f1b2a6b209069d"),
            ))),
)


def dataset(name: str) -> DataSet:
    """The data set of that name.

    Raises
    ------
    ValueError
        If there is none (the message lists the names).
    """
    for d in DATASETS:
        if d.name == name:
            return d
    msg = f"unknown data set {name!r}; known: {', '.join(d.name for d in DATASETS)}"
    raise ValueError(msg)


def fetch_destination() -> Path:
    """Where ``data fetch`` writes without ``--dest``: ``$SUMO_RIDEPOOL_DATA`` or the
    per-user data folder (never the checkout's ``../shared/data``)."""
    how, folder = data_root_candidates()[0]
    return folder if how.startswith("$") else user_data_root()


def _url(f: DataFile, ds: DataSet, mirror: str | None) -> str:
    return f"{mirror.rstrip('/')}/{ds.name}/{f.name}" if mirror else f.url


def fetch(name: str, dest: Path | None = None, *, mirror: str | None = None) -> Path:
    """Download a data set into ``dest/<name>/`` (files already there with the pinned
    checksum are kept); return that folder.

    Raises
    ------
    ToolError
        If a file cannot be downloaded (no network, HTTP error: the message names the URL)
        or its SHA-256 differs from the pinned one (the file is not kept).
    ValueError
        If the data set is unknown.
    """
    import pooch

    ds = dataset(name)
    folder = (dest if dest is not None else fetch_destination()) / ds.name
    for f in ds.files:
        url = _url(f, ds, mirror)
        try:
            pooch.retrieve(url, known_hash=f"sha256:{f.sha256}", fname=f.name, path=folder,
                           progressbar=False)
        except ValueError as exc:  # pooch: the hash does not match
            msg = f"data set {ds.name}: {url}: wrong checksum, not kept ({exc})"
            raise ToolError(msg) from exc
        except Exception as exc:  # requests' ConnectionError, HTTPError, OSError ...
            msg = (f"data set {ds.name}: cannot download {url} ({type(exc).__name__}: "
                   f"{_short(exc)}); without internet, copy the folder {ds.name} from a "
                   f"machine that has it into {folder.parent}, or use --mirror")
            raise ToolError(msg) from exc
        log.info("%s: %s ok", ds.name, f.name)
    return folder


def _short(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text if len(text) <= 200 else text[:197] + "..."


def status(ds: DataSet, root: Path) -> str:
    """``complete``, ``partial (k/n files)`` or ``missing`` for a data set under ``root``."""
    have = sum((root / ds.name / f.name).is_file() for f in ds.files)
    if have == len(ds.files):
        return "complete"
    return f"partial ({have}/{len(ds.files)} files)" if have else "missing"


# ---------------------------------------------------------------------- command line
def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``python -m sumo_ridepool data``."""
    sub = p.add_subparsers(dest="data_command", metavar="ACTION", required=True,
                           help="list or fetch")
    sub.add_parser("list", help="every data set, and whether the data root has it",
                   description="every data set, and whether the data root has it")
    f = sub.add_parser("fetch", help="download data sets (pinned SHA-256) and print where",
                       description="download data sets from their upstream sources, check "
                       "their pinned SHA-256 and print the folder they are in")
    f.add_argument("names", nargs="+", metavar="NAME", help="data set(s), see 'data list'")
    f.add_argument("--dest", type=Path, help="data root to fill (default $SUMO_RIDEPOOL_DATA, "
                   "else the per-user data folder)")
    f.add_argument("--mirror", help="read the files from MIRROR/<data set>/<file> instead")


def run(args: argparse.Namespace) -> int:
    """Run ``data list`` / ``data fetch``."""
    if args.data_command == "list":
        root = default_data_root()
        print(f"data root: {root}")
        for how, folder in data_root_candidates():
            print(f"  looked at: {folder} ({how})")
        for ds in DATASETS:
            print(f"{ds.name:28s} {status(ds, root):22s} {ds.what}")
        return 0
    for name in args.names:
        dataset(name)  # every name is checked before anything is downloaded
    for name in args.names:
        folder = fetch(name, args.dest, mirror=args.mirror)
        print(f"{name}: {folder}")
    return 0
