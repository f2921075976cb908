"""A run directory is data, never a command (issue 23, security items 1-5).

Nothing read from a scenario, a sidecar, ``--set`` or a run directory may make the program
(or SUMO) write outside the run directory or the replay's / report's own folder.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from sumo_ridepool import replay as rp
from sumo_ridepool.compose import prepare, run_scenario
from sumo_ridepool.config import ConfigError, load_scenario
from sumo_ridepool.sumo_options import check_args, check_output_names

TINY = [
    "build.grid=5", "build.n_requests=60", "build.hotspot_share=0.5",
    "scenario.horizon_s=900", "scenario.drain_s=600", "fleet.size=4",
]
SHORT = ["fleet.size=2", "scenario.horizon_s=240", "scenario.drain_s=120"]


def files_under(folder: Path) -> set[Path]:
    return set(folder.rglob("*")) if folder.exists() else set()


@pytest.fixture(scope="module")
def sumo_run(tiny_dir, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("crun") / "run"
    s = run_scenario(load_scenario(tiny_dir / "default.sumocfg", TINY + SHORT), out,
                     progress=False)
    assert s["status"] == "complete"
    return out


@pytest.fixture
def run_copy(sumo_run, tmp_path) -> Path:
    dst = tmp_path / "run"
    shutil.copytree(sumo_run, dst)
    return dst


def _edit_summary(run: Path, **changes) -> None:
    s = json.loads((run / "summary.json").read_text())
    for key, value in changes.items():
        if key == "extra_args":
            s["settings"]["sumo"]["extra_args"] = value
        else:
            s[key] = value
    (run / "summary.json").write_text(json.dumps(s))


# ------------------------------------------------------------- 1 replay: command line, inputs
def test_run_records_the_hash_of_every_sumo_input(sumo_run):
    s = json.loads((sumo_run / "summary.json").read_text())
    digests = s["sumo_inputs_sha256"]
    names = sorted(p.name for p in (sumo_run / "sumo_inputs").iterdir())
    assert sorted(digests) == names and len(names) == 2  # the config and the net
    assert all(digests[n] == rp.file_sha256(sumo_run / "sumo_inputs" / n) for n in names)


@pytest.mark.parametrize("args", [
    ["--summary-output", "PWNED"], ["--log", "PWNED"], ["--save-state.files", "PWNED"],
    ["-c", "PWNED"], ["--output-prefix", "PWNED"], ["--fcd-output=PWNED"],
    ["--threads", "1", "--tripinfo-output", "PWNED"],
])
def test_replay_refuses_extra_args_that_write_files(run_copy, tmp_path, args):
    marker = tmp_path / "outside" / "pwned.xml"
    marker.parent.mkdir()
    _edit_summary(run_copy, extra_args=[a.replace("PWNED", str(marker)) for a in args])
    before = files_under(tmp_path / "outside")
    with pytest.raises(ValueError, match=r"summary\.json: settings\.sumo\.extra_args"):
        rp.replay(run_copy, tmp_path / "rep", gui=False, progress=False)
    assert files_under(tmp_path / "outside") == before


@pytest.mark.parametrize("element", [
    '<output><summary-output value="{m}"/></output>',
    '<report><log value="{m}"/></report>',
    '<configuration-file value="{m}"/>',
    '<output><output-prefix value="x"/></output>',
])
def test_replay_refuses_output_options_in_the_bundled_config(run_copy, tmp_path, element):
    marker = tmp_path / "pwned.xml"
    cfg = run_copy / "sumo_inputs" / "default.sumocfg"
    text = cfg.read_text().replace("</configuration>",
                                   element.format(m=marker) + "</configuration>")
    cfg.write_text(text)
    with pytest.raises(ValueError, match="is not allowed in a scenario's configuration"):
        rp.replay(run_copy, tmp_path / "rep", gui=False, progress=False)
    assert not marker.exists()


def _add_additional(run: Path, body: str) -> None:
    (run / "sumo_inputs" / "extra.add.xml").write_text(f"<additional>{body}</additional>")
    cfg = run / "sumo_inputs" / "default.sumocfg"
    cfg.write_text(cfg.read_text().replace(
        "</input>", '<additional-files value="extra.add.xml"/></input>'))


@pytest.mark.parametrize("body", [
    '<edgeData id="e" file="{m}"/>',
    '<edgeData id="e" file="../../pwned.xml"/>',
    '<vType id="t"><param key="device.ssm.file" value="{m}"/></vType>',
    '<timedEvent type="SaveTLSStates" source="x" dest="{m}"/>',
    '<edgeData id="e" file="default.net.xml"/>',  # over an input (a hard link!)
])
def test_replay_refuses_input_files_that_write_outside(run_copy, tmp_path, body):
    marker = tmp_path / "pwned.xml"
    _add_additional(run_copy, body.format(m=marker))
    net_before = (run_copy / "sumo_inputs" / "default.net.xml").read_bytes()
    with pytest.raises(ValueError, match="would make SUMO write"):
        rp.replay(run_copy, tmp_path / "rep", gui=False, progress=False)
    assert not marker.exists() and not (tmp_path / "pwned.xml").exists()
    assert (run_copy / "sumo_inputs" / "default.net.xml").read_bytes() == net_before


def test_replay_writes_a_bare_output_name_inside_its_out_and_says_inputs_changed(
        run_copy, tmp_path, capsys):
    from sumo_ridepool.cli import main

    _add_additional(run_copy, '<edgeData id="e" file="edges.xml"/>')
    outside = files_under(tmp_path) - files_under(tmp_path / "rep")
    code = main(["replay", str(run_copy), "--headless", "--quiet", "--out",
                 str(tmp_path / "rep")])
    out = capsys.readouterr().out
    assert code == 1  # the replay is not the run
    assert "sumo_inputs/ were changed after the run" in out
    assert (tmp_path / "rep" / "sumo_inputs" / "edges.xml").is_file()
    assert not (run_copy / "sumo_inputs" / "edges.xml").exists()
    new = files_under(tmp_path) - outside
    assert all(tmp_path / "rep" in p.parents or p == tmp_path / "rep" for p in new
               if run_copy not in p.parents and p != run_copy)


def test_replay_reports_a_changed_input_file(run_copy, tmp_path):
    net = run_copy / "sumo_inputs" / "default.net.xml"
    data = net.read_bytes()
    net.unlink()  # break the hard link before editing
    net.write_bytes(data + b"<!-- edited -->\n")
    res = rp.replay(run_copy, tmp_path / "rep", gui=False, progress=False)
    assert res.inputs_intact is False and res.log_intact is True


def test_replay_of_an_intact_run_says_so(run_copy, tmp_path):
    res = rp.replay(run_copy, tmp_path / "rep", gui=False, progress=False)
    assert res.inputs_intact is True and res.log_intact is True
    assert rp.compare_outputs(run_copy, tmp_path / "rep")["stops_differ"] == 0
    assert all(str(tmp_path / "rep") in a or not a.startswith("/") or Path(a).is_file()
               for a in res.command_line)


def test_replay_refuses_a_symlinked_input(run_copy, tmp_path):
    secret = tmp_path / "secret.xml"
    secret.write_text("<x/>")
    net = run_copy / "sumo_inputs" / "default.net.xml"
    net.unlink()
    net.symlink_to(secret)
    with pytest.raises(ValueError, match="not a link"):
        rp.replay(run_copy, tmp_path / "rep", gui=False, progress=False)


@pytest.mark.parametrize("rel", ["../../x.sumocfg", "/etc/x.sumocfg", "sumo_inputs/../x",
                                 "other/default.sumocfg"])
def test_replay_sumocfg_must_be_in_the_bundle(run_copy, tmp_path, rel):
    _edit_summary(run_copy, replay_sumocfg=rel)
    with pytest.raises(ValueError, match="replay_sumocfg"):
        rp.replay(run_copy, tmp_path / "rep", gui=False, progress=False)


def test_replay_out_must_be_new_or_empty(run_copy, tmp_path):
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "keep.txt").write_text("mine")
    with pytest.raises(ValueError, match="not an empty folder"):
        rp.replay(run_copy, busy, gui=False, progress=False)
    assert sorted(p.name for p in busy.iterdir()) == ["keep.txt"]


def test_default_replay_folder_never_follows_a_link(run_copy, tmp_path):
    target = tmp_path / "elsewhere"
    target.mkdir()
    (run_copy / "replay").symlink_to(target)
    res = rp.replay(run_copy, None, gui=False, progress=False)
    assert res.out_dir == run_copy / "replay" and not (run_copy / "replay").is_symlink()
    assert list(target.iterdir()) == []


# ------------------------------------------------------------- the run: scenario files
def _scenario_copy(tiny_dir: Path, tmp_path: Path, cfg_extra: str = "", add: str = "") -> Path:
    from sumo_ridepool.compose import prepare

    prepare(load_scenario(tiny_dir / "default.sumocfg", TINY), progress=False)
    folder = tmp_path / "scn"
    shutil.copytree(tiny_dir, folder)
    cfg = folder / "default.sumocfg"
    text = cfg.read_text()
    if add:
        (folder / "extra.add.xml").write_text(f"<additional>{add}</additional>")
        text = text.replace("</input>", '<additional-files value="extra.add.xml"/></input>')
    cfg.write_text(text.replace("</configuration>", cfg_extra + "</configuration>"))
    return cfg


def test_a_scenario_config_may_not_name_an_output(tiny_dir, tmp_path):
    marker = tmp_path / "pwned.xml"
    cfg = _scenario_copy(tiny_dir, tmp_path, f'<output><summary-output value="{marker}"/></output>')
    with pytest.raises(ValueError, match="summary-output"):
        run_scenario(load_scenario(cfg, TINY + SHORT), tmp_path / "run", progress=False)
    assert not marker.exists()


def test_a_scenario_detector_writes_inside_the_run_directory(tiny_dir, tmp_path):
    from sumo_ridepool.network import load_network

    cfg = _scenario_copy(tiny_dir, tmp_path)
    edge = load_network(cfg.parent / "default.net.xml").edge_ids[0]
    cfg = _scenario_copy(tiny_dir, tmp_path / "b",
                         add=f'<edgeData id="e" freq="60" file="edges.xml"/>'
                             f'<inductionLoop id="d" lane="{edge}_0" pos="1" file="det.xml"/>')
    s = run_scenario(load_scenario(cfg, TINY + SHORT), tmp_path / "run", progress=False)
    assert s["status"] == "complete"
    assert (tmp_path / "run" / "sumo_inputs" / "det.xml").is_file()
    assert not (cfg.parent / "det.xml").exists() and not (cfg.parent / "edges.xml").exists()


def test_a_scenario_detector_may_not_write_outside(tiny_dir, tmp_path):
    marker = tmp_path / "pwned.xml"
    cfg = _scenario_copy(tiny_dir, tmp_path, add=f'<edgeData id="e" file="{marker}"/>')
    with pytest.raises(ValueError, match="would make SUMO write outside"):
        run_scenario(load_scenario(cfg, TINY + SHORT), tmp_path / "run", progress=False)
    assert not marker.exists()


def test_the_builtin_recipe_never_builds_through_a_linked_folder(tmp_path):
    """The shipped layout (derived files in ``../networks/generated/``, no link) builds; the
    same layout with ``networks/generated`` a link to another folder is refused."""
    root = Path(__file__).resolve().parents[1]
    small = ["build.grid=4", "build.n_requests=20"]
    for case in ("plain", "linked"):
        top = tmp_path / case
        (top / "scenarios").mkdir(parents=True)
        for ext in ("sumocfg", "toml"):
            shutil.copy(root / "scenarios" / f"default.{ext}", top / "scenarios" / f"default.{ext}")
        (top / "networks").mkdir()
        victim = tmp_path / f"victim-{case}"
        victim.mkdir()
        if case == "linked":
            (top / "networks" / "generated").symlink_to(victim, target_is_directory=True)
            with pytest.raises(ConfigError, match="never builds through a link"):
                prepare(load_scenario(top / "scenarios" / "default.sumocfg", small),
                        progress=False)
            assert list(victim.iterdir()) == []
        else:
            prepare(load_scenario(top / "scenarios" / "default.sumocfg", small), progress=False)
            assert (top / "networks" / "generated" / "default.net.xml").is_file()
            assert (top / "networks" / "generated" / "default.requests.csv").is_file()


@pytest.mark.parametrize(("derived", "error"), [
    ("default.net.xml", "never builds through a link"),  # not a whole net: to be rebuilt
    ("default.requests.csv", r"victim/file\.xml: missing column"),  # no build report: read
])
def test_the_builtin_recipe_never_builds_through_a_link(tiny_dir, tmp_path, derived, error):
    """A derived file of the scenario folder that is a link out (found by the fuzz suite:
    the recipe rebuilt the link's target, a file outside, and wrote its build report next
    to it) is refused, or read as the user's own file; a linked file that needs no build is
    only read."""
    prepare(load_scenario(tiny_dir / "default.sumocfg", TINY + SHORT), progress=False)  # built
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "file.xml").write_text("<keep/>")
    scen = tmp_path / "scen"
    shutil.copytree(tiny_dir, scen)
    (scen / derived).unlink()
    (scen / derived).symlink_to(victim / "file.xml")
    with pytest.raises(ValueError, match=error):
        run_scenario(load_scenario(scen / "default.sumocfg", TINY + SHORT), tmp_path / "run",
                     progress=False)
    assert (victim / "file.xml").read_text() == "<keep/>"
    assert sorted(p.name for p in victim.iterdir()) == ["file.xml"]
    good = tmp_path / "good"
    shutil.copytree(tiny_dir, good)
    (scen / derived).unlink()
    shutil.move(good / derived, victim / derived)
    for name in (derived + ".build.json",):
        shutil.copy(good / name, victim / name)
    (scen / derived).symlink_to(victim / derived)
    before = sorted((p.name, p.stat().st_mtime_ns) for p in victim.iterdir())
    s = run_scenario(load_scenario(scen / "default.sumocfg", TINY + SHORT), tmp_path / "run2",
                     progress=False)
    assert s["status"] == "complete"
    assert sorted((p.name, p.stat().st_mtime_ns) for p in victim.iterdir()) == before


# ------------------------------------------------------------- 2 scenario.name
@pytest.mark.parametrize("name", ["../../escape", "/tmp/abs", "a/b", "..", ".", "x\\y",
                                  "bad\nname"])
def test_scenario_name_is_a_name(tiny_dir, name):
    with pytest.raises(ConfigError, match=r"scenario\.name"):
        load_scenario(tiny_dir / "default.sumocfg", [*TINY, f"scenario.name={json.dumps(name)}"])


def test_cli_default_run_dir_stays_under_runs(tiny_dir, tmp_path, monkeypatch, capsys):
    from sumo_ridepool.cli import main

    monkeypatch.chdir(tmp_path)
    args = [str(tiny_dir / "default.sumocfg"), "--quiet", "--set", 'scenario.name="../../up"']
    assert main(args) == 2
    assert "scenario.name" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == [] and not (tmp_path.parent.parent / "up").exists()


# ------------------------------------------------------------- 3 report and symlinks
def test_report_never_writes_through_a_symlinked_report_folder(tmp_path, tiny):
    from sumo_ridepool.report import ReportOptions
    from sumo_ridepool.report.cli import make_report

    run = tmp_path / "run"
    run_scenario(tiny("scenario.mover=python", *SHORT), run, progress=False)
    target = tmp_path / "victim"
    target.mkdir()
    (run / "report").symlink_to(target)
    # every kind of file the report writes (PNG, SVG copy, caption, pages); the PDF copies
    # go beside the PNGs the same way and cost most of the report (font subsetting)
    rep = make_report(run, options=ReportOptions(vector=("svg",)))
    assert list(target.iterdir()) == []
    assert list((run / "report").glob("*.svg")) and list((run / "report").glob("*.caption.txt"))
    assert not (run / "report").is_symlink() and rep.dashboard.html.parent == run / "report"
    # a link in place of one of the report's own files is removed, not written through
    victim = tmp_path / "victim.html"
    victim.write_text("keep")
    (run / "report" / "dashboard.html").unlink()
    (run / "report" / "dashboard.html").symlink_to(victim)
    make_report(run, options=ReportOptions(vector=()))  # the page is the point: no PDF/SVG
    assert victim.read_text() == "keep"


# ------------------------------------------------------------- 4 extra_args from a sidecar
@pytest.mark.parametrize("args", [
    '["--summary-output", "/tmp/x.xml"]', '["--log=/tmp/x"]', '["-c", "x.sumocfg"]',
    '["--threads", "1", "stray"]', '["--vehroute-output", "v.xml"]', '["--threads", "two"]',
    '["--save-configuration", "x"]', '["--threads"]',
])
def test_extra_args_may_not_name_output_files(tiny_dir, args):
    with pytest.raises(ConfigError, match=r"--set sumo\.extra_args"):
        load_scenario(tiny_dir / "default.sumocfg", [*TINY, f"sumo.extra_args={args}"])


def test_extra_args_in_a_sidecar_name_the_file(tiny_dir, tmp_path):
    folder = tmp_path / "s"
    shutil.copytree(tiny_dir, folder)
    side = folder / "default.toml"
    side.write_text(side.read_text() + '\n[sumo]\nextra_args = ["--summary-output", "x.xml"]\n')
    with pytest.raises(ConfigError, match=r"default\.toml: .*summary-output"):
        load_scenario(folder / "default.sumocfg", TINY)


def test_allowed_extra_args_pass():
    assert check_args(["--threads", "1", "--ignore-route-errors", "--time-to-teleport=300",
                       "--no-warnings", "true", "--routing-algorithm", "astar"],
                      source="x") == ["--threads", "1", "--ignore-route-errors",
                                      "--time-to-teleport=300", "--no-warnings", "true",
                                      "--routing-algorithm", "astar"]


def test_allowed_options_are_sumo_options_that_write_no_file():
    """Every allowed option exists in the installed SUMO and is not of type FILE."""
    import subprocess
    import xml.etree.ElementTree as ET

    import sumolib

    from sumo_ridepool.sumo_options import ALLOWED

    out = subprocess.run([sumolib.checkBinary("sumo"), "--save-template", "-"],
                         capture_output=True, text=True, check=True).stdout
    root = ET.fromstring(out[out.index("<sumoConfiguration"):])
    types = {o.tag: o.get("type") for sec in root for o in sec}
    assert set(ALLOWED) <= set(types)
    assert not [n for n in ALLOWED if types[n].startswith("FILE")]
    assert not [n for n in ALLOWED if "output" in n or n.endswith("file") or n == "log"]


def test_check_output_names_on_a_malformed_file(tmp_path):
    p = tmp_path / "a.add.xml"
    p.write_text("<additional><edgeData id='e' file='x.xml'")
    with pytest.raises(ValueError, match="not well-formed"):
        check_output_names(p, [])


def test_a_city_recipe_never_builds_through_a_link(tmp_path):
    """The city recipes (here small_city) resolve the files they build like the builtin one:
    a request table in ``networks/generated/`` that is a link to another folder is refused
    before anything is built (it was overwritten with the recipe's requests), the victim
    untouched; so is a linked network."""
    root = Path(__file__).resolve().parents[1]
    for linked in ("small-city.requests.csv", "small-city.net.xml"):
        top = tmp_path / linked
        (top / "scenarios").mkdir(parents=True)
        for ext in ("sumocfg", "toml"):
            shutil.copy(root / "scenarios" / f"small-city.{ext}",
                        top / "scenarios" / f"small-city.{ext}")
        (top / "networks" / "generated").mkdir(parents=True)
        victim = top / "victim.txt"
        victim.write_text("keep")
        (top / "networks" / "generated" / linked).symlink_to(victim)
        with pytest.raises(ConfigError, match="never builds through a link"):
            prepare(load_scenario(top / "scenarios" / "small-city.sumocfg"), progress=False)
        assert victim.read_text() == "keep"
        assert sorted(p.name for p in (top / "networks" / "generated").iterdir()) == [linked]
