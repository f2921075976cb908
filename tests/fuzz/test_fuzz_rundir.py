"""Fuzzed run directories, SUMO input files and API arguments (issue 23).

Properties:

- a tampered run directory (``summary.json`` fields, ``sumo_inputs/`` options, output
  attributes and files, symbolic links to a folder outside) given to ``replay`` or
  ``report`` ends in a user error (ValueError / OSError / ToolError) or a result; it never
  writes outside the run directory or ``--out``: the filesystem around them is listed
  before and after;
- a truncated or mangled ``.net.xml`` or route file is a ValueError / ToolError naming it;
- the Python API called with arguments of any type raises ValueError, never TypeError or
  AttributeError, and creates nothing.

Each example runs SUMO or a report, so the default budget is a quarter of the fuzz budget
(``SUMO_RIDEPOOL_FUZZ_EXAMPLES``, see ``fuzz_helpers.py``).
"""

from __future__ import annotations

import json
import os
import shutil
import uuid
from pathlib import Path

import pytest
from fuzz_helpers import COUNT, EXAMPLES, TINY
from hypothesis import Phase, example, given, settings
from hypothesis import strategies as st

from sumo_ridepool.compose import run_scenario
from sumo_ridepool.config import load_scenario
from sumo_ridepool.errors import USER_ERRORS

FEW = max(EXAMPLES // 4, 4)
SHORT = ["fleet.size=2", "scenario.horizon_s=120", "scenario.drain_s=60"]
OPTIONS = ["summary-output", "log", "fcd-output", "save-state.files", "output-prefix",
           "tripinfo-output", "threads", "time-to-teleport", "configuration-file", "net-file",
           "additional-files", "route-files", "begin", "no-warnings", "error-log"]


@pytest.fixture(scope="module")
def sumo_run(tiny_dir, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fzrun") / "run"
    run_scenario(load_scenario(tiny_dir / "default.sumocfg", TINY + SHORT), out, progress=False)
    return out


def listing(root: Path) -> dict[str, tuple[int, int]]:
    """Every path under ``root`` (links not followed) with its size and mtime."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            st_ = p.lstat()
            out[str(p)] = (st_.st_size, st_.st_mtime_ns)
    return out


def changed_outside(before: dict, after: dict, *allowed: Path) -> list[str]:
    """Paths added, removed or changed that are not under ``allowed`` (a folder whose only
    change is an entry of ``allowed`` appearing in it, e.g. the run directory when
    ``report/`` is made, changes its mtime: that is not a write outside)."""
    keep = [str(a) for a in allowed]
    parents = {str(Path(a).parent) for a in keep}
    diff = {k for k in set(before) | set(after) if before.get(k) != after.get(k)}
    return sorted(k for k in diff
                  if not any(k == a or k.startswith(a + os.sep) for a in keep)
                  and not (k in parents and k in before and k in after
                           and Path(k).is_dir() and not Path(k).is_symlink()))


paths = st.sampled_from(["{victim}/x.xml", "../../x.xml", "/tmp/../{victim}/y", "x.xml",
                         "default.net.xml", "sub/x.xml", "", "..", "{victim}"])
option_values = st.one_of(paths, st.sampled_from(["1", "true", "-5", "1e9", "nan", "x\ny"]))


@st.composite
def tamperings(draw):
    """A list of (kind, details) edits of a run directory."""
    kinds = draw(st.lists(st.sampled_from(
        ["extra_args", "summary_field", "cfg_option", "additional", "link_file", "link_dir",
         "edit_input", "replay_sumocfg"]), min_size=1, max_size=3))
    edits = []
    for k in kinds:
        if k == "extra_args":
            toks = draw(st.lists(st.one_of(
                st.sampled_from(OPTIONS).map(lambda o: "--" + o), option_values,
                st.sampled_from(["-c", "-l", "--threads=1", "--log={victim}/l"])), max_size=4))
            edits.append((k, toks))
        elif k == "summary_field":
            key = draw(st.sampled_from(["settings", "sumo_seed", "status", "requests",
                                        "sumo_inputs_sha256", "commands_sha256", "sumocfg"]))
            val = draw(st.one_of(st.none(), st.integers(-5, 10**6), st.text(max_size=8),
                                 st.lists(st.integers(), max_size=3),
                                 st.dictionaries(st.text(max_size=3), st.integers(), max_size=2)))
            edits.append((k, (key, val)))
        elif k == "cfg_option":
            edits.append((k, (draw(st.sampled_from(OPTIONS)), draw(option_values))))
        elif k == "additional":
            tag = draw(st.sampled_from(["edgeData", "e1Detector", "vTypeProbe", "param"]))
            attr = draw(st.sampled_from(["file", "output", "dest", "value"]))
            edits.append((k, (tag, attr, draw(paths))))
        elif k in ("link_file", "link_dir"):
            edits.append((k, draw(st.sampled_from(
                ["sumo_inputs/default.net.xml", "sumo_inputs", "replay", "report",
                 "tripinfo.xml", "summary.json"]))))
        elif k == "edit_input":
            edits.append((k, draw(st.integers(0, 2000))))
        else:
            edits.append((k, draw(st.one_of(paths, st.just("sumo_inputs/default.sumocfg")))))
    return edits


def _apply_file(run: Path, kind: str, arg, victim: Path) -> None:
    """A symbolic link out (to the victim folder or its file), or an edited input file."""
    if kind == "edit_input":
        net = run / "sumo_inputs" / "default.net.xml"
        if net.is_file() and not net.is_symlink():
            data = net.read_bytes()
            net.unlink()  # break the hard link to the scenario's own net first
            net.write_bytes(data[:arg] + b"<!-- x -->" + data[arg:])
        return
    p = run / arg
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p)
    elif p.exists() or p.is_symlink():
        p.unlink()
    p.symlink_to(victim / "file.xml" if kind == "link_file" else victim)


def _apply(run: Path, edits, victim: Path) -> None:
    s = json.loads((run / "summary.json").read_text())
    cfg = run / "sumo_inputs" / "default.sumocfg"

    def fill(x):
        return x.replace("{victim}", str(victim)) if isinstance(x, str) else x

    for kind, arg in edits:
        if kind == "extra_args":
            if not isinstance(s.get("settings"), dict):
                s["settings"] = {}
            if not isinstance(s["settings"].get("sumo"), dict):
                s["settings"]["sumo"] = {}
            s["settings"]["sumo"]["extra_args"] = [fill(a) for a in arg]
        elif kind == "summary_field":
            s[arg[0]] = fill(arg[1])
        elif kind == "replay_sumocfg":
            s["replay_sumocfg"] = fill(arg)
        elif kind == "cfg_option" and cfg.is_file() and not cfg.is_symlink():
            cfg.write_text(cfg.read_text().replace(
                "</configuration>", f'<{arg[0]} value="{fill(arg[1])}"/></configuration>'))
        elif kind == "additional" and cfg.is_file() and not cfg.is_symlink():
            tag, attr, value = arg
            extra = ' key="device.ssm.file"' if tag == "param" else ' id="e"'
            (run / "sumo_inputs" / "z.add.xml").write_text(
                f'<additional><{tag}{extra} {attr}="{fill(value)}"/></additional>')
            cfg.write_text(cfg.read_text().replace(
                "</input>", '<additional-files value="z.add.xml"/></input>'))
        elif kind in ("link_file", "link_dir", "edit_input"):
            _apply_file(run, kind, arg, victim)
    if (run / "summary.json").is_file() and not (run / "summary.json").is_symlink():
        (run / "summary.json").write_text(json.dumps(s))


#: each example runs SUMO or a report: no shrinking (minutes), the failing input is printed
NO_SHRINK = (Phase.explicit, Phase.reuse, Phase.generate)


@settings(max_examples=FEW, phases=NO_SHRINK)
@given(edits=tamperings(), command=st.sampled_from(["replay", "report", "load"]))
def test_a_tampered_run_directory_writes_nowhere_else(sumo_run, tmp_path_factory, edits,
                                                       command):
    COUNT["inputs"] += 1
    from sumo_ridepool import replay as rp
    from sumo_ridepool.api import Result
    from sumo_ridepool.report.cli import make_report

    around = tmp_path_factory.mktemp("around")
    victim = around / "victim"
    victim.mkdir()
    (victim / "file.xml").write_text("<keep/>")
    run = around / "run"
    shutil.copytree(sumo_run, run, symlinks=True)
    _apply(run, edits, victim)
    out = around / f"out-{uuid.uuid4().hex[:6]}"
    before = listing(around)
    try:
        if command == "replay":
            rp.replay(run, out, gui=False, progress=False)
        elif command == "report":
            make_report(run, only=["Img:Mismatch"])
        else:
            Result.load(run)
    except USER_ERRORS:
        pass
    after = listing(around)
    # the run directory's own report/replay folders and --out may change, nothing else
    allowed = [out, run / "replay", run / "report"]
    assert changed_outside(before, after, *allowed) == [], (command, edits)
    assert (victim / "file.xml").read_text() == "<keep/>"
    assert sorted(p.name for p in victim.iterdir()) == ["file.xml"]


@settings(max_examples=FEW, phases=NO_SHRINK)
@given(cut=st.floats(0, 1), junk=st.binary(max_size=40), where=st.floats(0, 1),
       kind=st.sampled_from(["net", "route"]))
def test_a_mangled_sumo_input_is_one_error_naming_it(tiny_dir, tmp_path_factory, cut, junk,
                                                     where, kind):
    COUNT["inputs"] += 1
    from sumo_ridepool.network import load_network

    folder = tmp_path_factory.mktemp("mangle")
    good = (tiny_dir / "default.net.xml").read_bytes()
    if kind == "net":
        data = good[: int(len(good) * cut)]
        k = int(len(data) * where)
        data = data[:k] + junk + data[k:]
        path = folder / "m.net.xml"
        path.write_bytes(data)
        try:
            load_network(path, use_cache=False)
        except ValueError as exc:
            assert str(path) in str(exc)
        return
    routes = (b'<routes><vType id="bg"/><route id="r0" edges="x"/>'
              b'<vehicle id="b0" type="bg" route="r0" depart="0"/></routes>')
    data = routes[: int(len(routes) * cut)] + junk
    shutil.copytree(tiny_dir, folder / "s")
    (folder / "s" / "bg.rou.xml").write_bytes(data)
    cfg = folder / "s" / "default.sumocfg"
    cfg.write_text(cfg.read_text().replace("</input>",
                                           '<route-files value="bg.rou.xml"/></input>'))
    try:
        run_scenario(load_scenario(cfg, TINY + SHORT), folder / "run", progress=False)
    except USER_ERRORS as exc:
        assert "bg.rou.xml" in str(exc) or "SUMO" in str(exc) or "sumo.log" in str(exc)


api_values = st.one_of(st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=5),
                       st.binary(max_size=5), st.lists(st.integers(), max_size=2),
                       st.dictionaries(st.text(max_size=2), st.integers(), max_size=2))


@settings(max_examples=EXAMPLES)
@given(scenario=api_values, out=api_values, overwrite=api_values, progress=api_values)
def test_api_arguments_of_any_type_are_value_errors(tmp_path_factory, scenario, out, overwrite,
                                                     progress):
    import sumo_ridepool

    wrong = [not isinstance(scenario, (str, type(None))),
             not isinstance(out, (str, type(None))),
             not isinstance(overwrite, bool), not isinstance(progress, bool)]
    if not any(wrong):  # all well-typed: a real run, not this property
        overwrite = "no"
    COUNT["inputs"] += 1
    cwd = tmp_path_factory.mktemp("api")
    old = os.getcwd()
    os.chdir(cwd)
    try:
        with pytest.raises(ValueError):
            sumo_ridepool.run(scenario, out, overwrite=overwrite, progress=progress)
    finally:
        os.chdir(old)
    assert list(cwd.iterdir()) == []


@st.composite
def hostile_scenarios(draw):
    """Edits of a scenario folder: options in its .sumocfg, outputs named by an additional
    file, ``sumo.extra_args``, the network replaced by a link out."""
    edits = draw(st.lists(st.sampled_from(["cfg_option", "additional", "extra_args",
                                           "link_net"]), min_size=1, max_size=3))
    out = []
    for k in edits:
        if k == "cfg_option":
            out.append((k, (draw(st.sampled_from(OPTIONS)), draw(option_values))))
        elif k == "additional":
            out.append((k, (draw(st.sampled_from(["edgeData", "e1Detector", "vTypeProbe",
                                                  "param"])),
                            draw(st.sampled_from(["file", "output", "dest", "value"])),
                            draw(paths))))
        elif k == "extra_args":
            out.append((k, draw(st.lists(st.one_of(
                st.sampled_from(OPTIONS).map(lambda o: "--" + o), option_values), max_size=3))))
        else:
            out.append((k, None))
    return out


def _hostile_folder(tiny_dir, tmp_path_factory, edits):
    """A copy of the tiny scenario with ``edits`` made; returns the folder around it, the
    victim folder, the working directory to run in, the sumocfg and the overrides."""
    around = tmp_path_factory.mktemp("hostile")
    victim = around / "victim"
    victim.mkdir()
    (victim / "file.xml").write_text("<keep/>")
    scen = around / "scen"
    shutil.copytree(tiny_dir, scen)
    cwd = around / "cwd"
    cwd.mkdir()
    cfg = scen / "default.sumocfg"

    def fill(x):
        return x.replace("{victim}", str(victim)) if isinstance(x, str) else x

    overrides = list(TINY + SHORT)
    for kind, arg in edits:
        if kind == "cfg_option":
            cfg.write_text(cfg.read_text().replace(
                "</configuration>", f'<{arg[0]} value="{fill(arg[1])}"/></configuration>'))
        elif kind == "additional":
            tag, attr, value = arg
            extra = ' key="device.ssm.file"' if tag == "param" else ' id="e"'
            (scen / "z.add.xml").write_text(
                f'<additional><{tag}{extra} {attr}="{fill(value)}"/></additional>')
            cfg.write_text(cfg.read_text().replace(
                "</input>", '<additional-files value="z.add.xml"/></input>'))
        elif kind == "extra_args":
            overrides.append("sumo.extra_args=" + json.dumps([fill(a) for a in arg]))
        else:
            net = scen / "default.net.xml"
            net.unlink()
            net.symlink_to(victim / "file.xml")
    return around, victim, cwd, cfg, overrides


def _in(cwd, call):
    old = os.getcwd()
    os.chdir(cwd)
    try:
        call()
    except USER_ERRORS:
        pass
    finally:
        os.chdir(old)


@settings(max_examples=FEW, phases=NO_SHRINK)
@given(edits=hostile_scenarios())
def test_a_hostile_scenario_writes_only_into_its_run_directory(sumo_run, tiny_dir,
                                                               tmp_path_factory, edits):
    """``run`` on a scenario whose files name outputs anywhere: an error or a run, and
    nothing changes outside ``--out`` (the scenario folder and the working directory
    included: a relative output name must not land in the current directory)."""
    COUNT["inputs"] += 1
    around, victim, cwd, cfg, overrides = _hostile_folder(tiny_dir, tmp_path_factory, edits)
    out = around / "out"
    before = listing(around)
    _in(cwd, lambda: run_scenario(load_scenario(cfg, overrides), out, progress=False))
    after = listing(around)
    assert changed_outside(before, after, out) == [], edits
    assert (victim / "file.xml").read_text() == "<keep/>"


@settings(max_examples=3, phases=NO_SHRINK)
@given(edits=hostile_scenarios())
@example(edits=[("extra_args", [])])  # a harmless edit: the sweep's run really runs
def test_a_hostile_scenario_swept_writes_only_into_the_sweeps_out(sumo_run, tiny_dir,
                                                                  tmp_path_factory, edits):
    """``sweep`` on the same hostile scenarios (its runs in their own subprocesses, in the
    caller's working directory): failed or finished runs, and nothing changes outside the
    sweep's ``--out``."""
    from sumo_ridepool.batch.grid import Grid
    from sumo_ridepool.batch.sweep import SweepConfig, run_sweep

    COUNT["inputs"] += 1
    around, victim, cwd, cfg, overrides = _hostile_folder(tiny_dir, tmp_path_factory, edits)
    out = around / "out"
    grid = Grid(base=overrides)
    grid.add_grid_text("fleet=2")
    before = listing(around)
    done = []
    _in(cwd, lambda: done.append(run_sweep(SweepConfig(cfg, out, grid, progress=False,
                                                       workers=1))))
    after = listing(around)
    if edits == [("extra_args", [])]:
        assert done and done[0].ran == ["fleet-2"] and not done[0].failed
    assert changed_outside(before, after, out) == [], edits
    assert (victim / "file.xml").read_text() == "<keep/>"
