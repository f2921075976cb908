"""The scenarios shipped with the package: list them, copy one, run one by name.

An installed package carries a copy of the checkout's ``scenarios/`` folder as
``sumo_ridepool/scenarios/`` (``setup.py`` copies every file of it into the wheel); a
checkout (or an editable install) reads ``scenarios/`` itself.

``python -m sumo_ridepool scenarios`` lists them; ``python -m sumo_ridepool scenarios copy
NAME DIR`` writes ``DIR/NAME.sumocfg``, ``DIR/NAME.toml`` (and any other ``NAME.*`` file) as an
editable copy whose derived files (built network, request table) go to ``DIR/generated/``
instead of the checkout's ``../networks/generated/``. A scenario argument that is not a file
but the name of a shipped scenario (``python -m sumo_ridepool default``) runs a copy kept in
the per-user data folder (``platformdirs``; its ``generated/`` files are reused by later runs).
"""

from __future__ import annotations

import argparse
import logging
from importlib import resources
from pathlib import Path

from .cities.common import checkout_root

log = logging.getLogger(__name__)

#: How the checkout's scenarios name their derived files, and what a copy names them.
CHECKOUT_GENERATED = "../networks/generated/"
COPY_GENERATED = "generated/"
#: Files whose text is rewritten in a copy (the others are copied byte for byte).
TEXT_SUFFIXES = (".sumocfg", ".toml", ".xml", ".csv", ".json")


def shipped_dir() -> Path | None:
    """The folder of the shipped scenarios (the package's copy, else the checkout's)."""
    packaged = Path(str(resources.files("sumo_ridepool"))) / "scenarios"
    if packaged.is_dir():
        return packaged
    root = checkout_root()
    return root / "scenarios" if root is not None else None


def shipped_scenarios() -> dict[str, Path]:
    """``{name: .sumocfg}`` of every shipped scenario (a ``.sumocfg`` with its ``.toml``)."""
    folder = shipped_dir()
    if folder is None:
        return {}
    return {p.stem: p for p in sorted(folder.glob("*.sumocfg"))
            if p.with_suffix(".toml").is_file()}


def describe(sumocfg: Path) -> str:
    """First comment line of the scenario's sidecar (what it is), or ``""``."""
    for line in sumocfg.with_suffix(".toml").read_text(encoding="utf-8").splitlines():
        text = line.strip()
        if text.startswith("#"):
            return text.lstrip("# ").strip()
        if text:
            break
    return ""


def _files_of(name: str, folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir()
                  if p.is_file() and (p.stem == name or p.name.startswith(f"{name}.")))


def _copy_text(src: Path) -> bytes:
    data = src.read_bytes()
    if src.suffix in TEXT_SUFFIXES:
        data = data.replace(CHECKOUT_GENERATED.encode(), COPY_GENERATED.encode())
    return data


def copy_scenario(name: str, dest: str | Path, *, force: bool = False) -> Path:
    """Write an editable copy of shipped scenario ``name`` into ``dest``; return its sumocfg.

    Every ``NAME.*`` file of the shipped folder is copied; in the text files the derived
    files' folder ``../networks/generated/`` becomes ``generated/`` (inside ``dest``).

    Raises
    ------
    ValueError
        If there is no shipped scenario of that name.
    FileExistsError
        If ``dest`` holds a different file of that name (``force`` replaces it).
    """
    shipped = shipped_scenarios()
    if name not in shipped:
        known = ", ".join(shipped) or "none found"
        msg = f"no shipped scenario {name!r} (known: {known})"
        raise ValueError(msg)
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    sources = _files_of(name, shipped[name].parent)
    plan = [(src, dest / src.name, _copy_text(src)) for src in sources]
    for _src, target, data in plan:
        if target.exists() and not force and target.read_bytes() != data:
            msg = (f"{target} exists and differs from the shipped {name} scenario; "
                   "use --force to replace it")
            raise FileExistsError(msg)
    for _src, target, data in plan:
        if not target.is_file() or target.read_bytes() != data:
            tmp = target.with_name(f".{target.name}.tmp")
            tmp.write_bytes(data)
            tmp.replace(target)
    return dest / f"{name}.sumocfg"


def user_scenarios_dir() -> Path:
    """Where a scenario run by name is kept (per-user data folder, ``scenarios/``)."""
    import platformdirs

    return Path(platformdirs.user_data_dir("sumo_ridepool", appauthor=False)) / "scenarios"


def resolve_scenario(scenario: str | Path) -> Path:
    """A scenario argument as a ``.sumocfg`` path.

    An existing path, or anything with a suffix or a folder part, is returned as it is; a
    bare name of a shipped scenario is copied (refreshed from the package) into
    :func:`user_scenarios_dir` and that copy is returned.
    """
    path = Path(scenario)
    if path.exists() or path.suffix or len(path.parts) != 1:
        return path
    shipped = shipped_scenarios()
    if str(scenario) not in shipped:
        return path  # the loader names the missing file
    cfg = copy_scenario(str(scenario), user_scenarios_dir(), force=True)
    log.info("shipped scenario %s: running the copy %s", scenario, cfg)
    return cfg


# ---------------------------------------------------------------------- command line
def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``python -m sumo_ridepool scenarios``."""
    sub = p.add_subparsers(dest="scenarios_command", metavar="ACTION",
                           help="list (the default) or copy")
    sub.add_parser("list", help="list the shipped scenarios (the default)",
                   description="list the shipped scenarios (the default)")
    c = sub.add_parser("copy", help="write an editable copy of a shipped scenario into DIR",
                       description="write NAME.sumocfg and NAME.toml into DIR; its derived "
                       "files go to DIR/generated/")
    c.add_argument("name", metavar="NAME", help="a shipped scenario (see 'scenarios')")
    c.add_argument("dest", metavar="DIR", type=Path, help="folder to write the copy into")
    c.add_argument("--force", action="store_true", help="replace differing files in DIR")


def run(args: argparse.Namespace) -> int:
    """Run ``scenarios [list]`` / ``scenarios copy``."""
    if getattr(args, "scenarios_command", None) == "copy":
        cfg = copy_scenario(args.name, args.dest, force=args.force)
        print(f"{cfg} (run it: python -m sumo_ridepool {cfg})")
        return 0
    shipped = shipped_scenarios()
    if not shipped:
        print("no shipped scenarios found (neither in the package nor in a checkout)")
        return 2
    folder = next(iter(shipped.values())).parent
    print(f"shipped scenarios ({folder}):")
    for name, cfg in shipped.items():
        print(f"  {name:22s} {describe(cfg)}")
    print("run one: python -m sumo_ridepool NAME; edit one: "
          "python -m sumo_ridepool scenarios copy NAME DIR")
    return 0
