"""The fault campaign of issue 23: no traceback, no silent result.

Each test is one fault found by the campaign: it must end in one clear ``error:`` line with
exit code 2 (or a ValueError naming the file / argument from the API), never a traceback.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from sumo_ridepool.config import ConfigError, load_scenario, parse_override
from sumo_ridepool.network import load_network

TINY = [
    "build.grid=5", "build.n_requests=60", "build.hotspot_share=0.5",
    "scenario.horizon_s=900", "scenario.drain_s=600", "fleet.size=4",
]
PY = ["scenario.mover=python"]
SHORT = ["fleet.size=2", "scenario.horizon_s=240", "scenario.drain_s=120"]


def _cli(args: list[str], capsys) -> tuple[int, str]:
    from sumo_ridepool.cli import main

    code = main(args)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


@pytest.fixture(scope="module")
def built(tiny_dir, tmp_path_factory) -> Path:
    from sumo_ridepool.compose import prepare

    prepare(load_scenario(tiny_dir / "default.sumocfg", TINY), progress=False)
    return tiny_dir


def _copy_with_net(built: Path, tmp_path: Path, net: bytes) -> Path:
    folder = tmp_path / "scn"
    shutil.copytree(built, folder)
    (folder / "default.net.xml").write_bytes(net)
    return folder


# ------------------------------------------------------------- net.xml: run and zones
@pytest.mark.parametrize("how", ["truncated", "empty", "no_version", "bad_number", "not_xml"])
def test_a_broken_network_is_one_error(built, tmp_path, capsys, how):
    good = (built / "default.net.xml").read_bytes()
    net = {
        "truncated": good[: len(good) // 3],
        "empty": b"",
        "no_version": b'<net><edge id="a" from="x" to="y"><lane id="a_0" index="0" '
                      b'length="9" speed="1" shape="0,0 1,1"/></edge></net>',
        "bad_number": good.replace(b'speed="', b'speed="zz', 1),
        "not_xml": b"\x89PNG\r\n\x1a\n binary",
    }[how]
    folder = _copy_with_net(built, tmp_path, net)
    with pytest.raises(ValueError, match=r"default\.net\.xml"):
        load_network(folder / "default.net.xml", use_cache=False)
    code, err = _cli(["zones", str(folder / "default.net.xml"), "--t-max", "60"], capsys)
    assert code == 2 and "default.net.xml" in err
    args = [str(folder / "default.sumocfg"), "--quiet", "--out", str(tmp_path / "run")]
    for s in TINY + PY:
        args += ["--set", s]
    code, err = _cli(args, capsys)
    if how in {"truncated", "empty", "not_xml"}:  # the built-in recipe's own net without its
        assert code == 0  # closing </net>, as a build cut short leaves it: built again
        assert load_network(folder / "default.net.xml", use_cache=False).n_nodes == \
            load_network(built / "default.net.xml", use_cache=False).n_nodes
    else:  # a net the recipe's stamp vouches for but broken otherwise: one error naming it
        assert code == 2 and "default.net.xml" in err.splitlines()[-1]


def test_a_truncated_gzip_network_is_one_error(built, tmp_path):
    import gzip

    data = gzip.compress((built / "default.net.xml").read_bytes())
    path = tmp_path / "x.net.xml.gz"
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="not a readable SUMO network"):
        load_network(path, use_cache=False)


# ------------------------------------------------------------- TOML
def test_deeply_nested_and_huge_sidecars_are_one_error(built, tmp_path):
    folder = tmp_path / "s"
    shutil.copytree(built, folder)
    side = folder / "default.toml"
    base = side.read_text()
    side.write_text(base + "\nx = " + "[" * 50_000 + "]" * 50_000 + "\n")
    with pytest.raises(ConfigError, match="nested too deeply"):
        load_scenario(folder / "default.sumocfg")
    side.write_text(base + '\n[build]\ndata_root = "' + "a" * 2_000_000 + '"\n')
    with pytest.raises(ConfigError, match="at most"):
        load_scenario(folder / "default.sumocfg")
    with pytest.raises(ConfigError, match="nested too deeply"):
        parse_override("a.b=" + "[" * 50_000 + "]" * 50_000)


def test_a_huge_value_is_cut_in_the_error_message(built, capsys):
    code, err = _cli([str(built / "default.sumocfg"), "--quiet", "--set",
                      'scenario.name="' + "a" * 100_000 + '"'], capsys)
    assert code == 2 and len(err) < 5000 and "characters cut" in err


@pytest.mark.parametrize("text", ["fleet.size=1\nfleet.capacity = 9", "dispatcher.name=rtv\nx",
                                  "dispatcher.name=a\x00b"])
def test_a_multi_line_set_value_is_refused(text):
    with pytest.raises(ConfigError, match="not one TOML value"):
        parse_override(text)


def test_a_multi_line_toml_string_is_one_value():
    assert parse_override('a.b="""x\ny"""') == ("a", "b", "x\ny")
    assert parse_override('sumo.extra_args=["--threads",\n "1"]')[2] == ["--threads", "1"]


# ------------------------------------------------------------- libsumo, memory, imports
def test_libsumo_not_importable_is_a_tool_error(monkeypatch, built, tmp_path, capsys):
    from sumo_ridepool.errors import ToolError
    from sumo_ridepool.movers.sumo_mover import sumo_module

    monkeypatch.setitem(sys.modules, "libsumo", None)  # "import libsumo" raises ImportError
    with pytest.raises(ToolError, match="libsumo is not importable"):
        sumo_module(gui=False)
    args = [str(built / "default.sumocfg"), "--quiet", "--out", str(tmp_path / "run")]
    for s in TINY:
        args += ["--set", s]
    code, err = _cli(args, capsys)
    assert code == 2 and "libsumo is not importable" in err and "scenario.mover=python" in err


@pytest.mark.parametrize(("exc", "words"), [
    (MemoryError(), "ran out of memory"),
    (ImportError("failed to map segment from shared object", name="numpy"),
     "could not import numpy"),
])
def test_memory_and_import_errors_say_what_ran_out(monkeypatch, capsys, exc, words):
    from sumo_ridepool import cli

    def boom(_args):
        raise exc

    monkeypatch.setattr(cli, "run_build", boom)
    code, err = _cli(["build", "x.sumocfg"], capsys)
    assert code == 2 and words in err and "'build'" in err


@pytest.mark.parametrize("mb", [150, 220])
def test_a_low_memory_limit_is_one_error_line(built, tmp_path, mb):
    """Under ``ulimit -v`` the program cannot import its libraries (150 MB: ImportError of a
    native library) or runs out while building (220 MB: MemoryError): one error line."""
    import os

    code = ("import resource, runpy, sys\n"
            f"resource.setrlimit(resource.RLIMIT_AS, ({mb} * 2**20, {mb} * 2**20))\n"
            "sys.argv = ['sumo_ridepool', 'build', sys.argv[1]]\n"
            "runpy.run_module('sumo_ridepool', run_name='__main__')\n")
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    try:
        out = subprocess.run([sys.executable, "-c", code, str(built / "default.sumocfg")],
                             capture_output=True, text=True, timeout=90, cwd=tmp_path,
                             check=False, env=env)
    except subprocess.TimeoutExpired:  # a native library's own retry loop (docs: known limit)
        pytest.skip(f"a native library spins under a {mb} MB limit on this machine")
    assert "Traceback" not in out.stderr
    if out.returncode != 0:  # the limit was hit (else the machine maps lazily enough)
        assert out.returncode == 2 and out.stderr.startswith("error: ")
        assert "memory" in out.stderr


# ------------------------------------------------------------- report on a wrong shape
@pytest.fixture(scope="module")
def py_run(built, tmp_path_factory) -> Path:
    from sumo_ridepool.compose import run_scenario

    out = tmp_path_factory.mktemp("pyrun") / "run"
    run_scenario(load_scenario(built / "default.sumocfg", TINY + PY + SHORT), out,
                 progress=False)
    return out


@pytest.mark.parametrize(("change", "words"), [
    ({"settings": [1, 2]}, "settings must be an object"),
    ({"settings": {"scenario": 5}}, "settings must be an object"),
    ({"served": "10"}, "served must be a non-negative integer"),
    ({"status": {"x": 1}}, "not finished"),
    ({"mean_wait_s": [1]}, "mean_wait_s must be a number"),
    ({"sumocfg": 12}, "sumocfg must be text"),
    ({"requests": 0}, "the files do not belong to one run"),
    ({"refused_rows": 7}, "refused_rows"),
])
def test_report_on_a_wrong_shaped_summary_is_one_error(py_run, tmp_path, capsys, change, words):
    from sumo_ridepool.api import Result

    run = tmp_path / "run"
    shutil.copytree(py_run, run)
    s = json.loads((run / "summary.json").read_text())
    s.update(change)
    (run / "summary.json").write_text(json.dumps(s))
    code, err = _cli(["report", str(run), "--quiet"], capsys)
    assert code == 2 and words in err
    with pytest.raises(ValueError, match=words):  # the same check as Result.load
        Result.load(run)


def test_report_and_result_load_refuse_a_removed_row(py_run, tmp_path, capsys):
    import pandas as pd

    from sumo_ridepool.api import Result

    run = tmp_path / "run"
    shutil.copytree(py_run, run)
    req = pd.read_parquet(run / "requests.parquet")
    req.iloc[1:].to_parquet(run / "requests.parquet")
    code, err = _cli(["report", str(run), "--quiet"], capsys)
    assert code == 2 and "do not belong to one run" in err
    with pytest.raises(ValueError, match="do not belong to one run"):
        Result.load(run)


def test_report_refuses_a_directory_that_is_a_run_and_a_sweep(py_run, tmp_path, capsys):
    import pandas as pd

    run = tmp_path / "run"
    shutil.copytree(py_run, run)
    pd.DataFrame({"status": ["done"], "run_dir": ["."]}).to_parquet(run / "sweep.parquet")
    code, err = _cli(["report", str(run), "--quiet"], capsys)
    assert code == 2 and "both sweep.parquet and summary.json" in err


# ------------------------------------------------------------- the Python API's types
@pytest.mark.parametrize(("args", "kwargs", "words"), [
    ((123,), {}, "scenario must be"),
    ((b"x.sumocfg",), {}, "scenario must be"),
    ((["a"],), {}, "scenario must be"),
    ((None, 5), {}, "out must be"),
    ((None, "o"), {"overwrite": "no"}, "overwrite must be True or False"),
    ((None, "o"), {"progress": 1}, "progress must be True or False"),
])
def test_api_arguments_of_the_wrong_type_are_value_errors(tmp_path, monkeypatch, args, kwargs,
                                                          words):
    import sumo_ridepool

    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match=words):
        sumo_ridepool.run(*args, **kwargs)
    assert list(tmp_path.iterdir()) == []  # refused before anything is created


def test_api_setting_of_the_wrong_type_names_it(built, tmp_path):
    import sumo_ridepool

    with pytest.raises(ValueError, match=r"fleet\.size must be int, got 'ten'"):
        sumo_ridepool.run(built / "default.sumocfg", tmp_path / "o", fleet__size="ten")
    with pytest.raises(ValueError, match="run_dir must be a folder path"):
        sumo_ridepool.Result.load(123)
    with pytest.raises(ValueError, match="workers must be a positive integer"):
        sumo_ridepool.sweep(built / "default.sumocfg", tmp_path / "sw", grid={}, workers="2")


# ------------------------------------------------------------- silent results in the inputs
def test_a_duplicated_csv_column_is_an_error(built, tmp_path):
    from sumo_ridepool.requests import load_requests

    net = load_network(built / "default.net.xml")
    a, b = net.edge_ids[net.largest_scc_edges()[0]], net.edge_ids[net.largest_scc_edges()[1]]
    path = tmp_path / "r.csv"
    path.write_text(f"id,time_s,origin_edge,destination_edge,time_s\n1,5,{a},{b},700\n")
    with pytest.raises(ValueError, match=r"r\.csv:1: duplicate column\(s\) time_s"):
        load_requests(path, net, horizon_s=900)


def test_edge_ids_and_passengers_are_taken_as_written(built, tmp_path):
    from sumo_ridepool.requests import load_requests

    net = load_network(built / "default.net.xml")
    e = net.largest_scc_edges()
    a, b = net.edge_ids[e[0]], net.edge_ids[e[1]]
    rows = [f"1,5,{a} ,{b},1", f"2,5,{a},{b},1e0", f"3,5,{a},{b},+2", f"4,5,{a},{b},2",
            f"5,5,{a},{b},2.0", f"6,5,{a},{b},0x2", f"7,950,{a},{b},1", f"8,x,{a},{b},1"]
    path = tmp_path / "r.csv"
    path.write_text("id,time_s,origin_edge,destination_edge,passengers\n" + "\n".join(rows))
    table = load_requests(path, net, horizon_s=900, max_passengers=3)
    ref = table.refused.set_index("id")
    assert ref.loc["1", "reason"] == "unknown_edge" and ref.loc["1", "detail"].endswith(f"{a} ")
    assert ref.loc["2", "reason"] == ref.loc["3", "reason"] == "unparseable"
    assert ref.loc["6", "reason"] == "unparseable"
    assert sorted(table.accepted["id"]) == ["4", "5"]
    assert table.accepted["passengers"].tolist() == [2, 2]
    assert ref.loc["7", "reason"] == "outside_horizon" and ref.loc["8", "reason"] == "unparseable"


def test_refused_rows_separate_outside_horizon_from_bad_input(built, tmp_path):
    from sumo_ridepool.compose import run_scenario

    net = load_network(built / "default.net.xml")
    e = net.largest_scc_edges()
    a, b = net.edge_ids[e[0]], net.edge_ids[e[1]]
    path = tmp_path / "r.csv"
    path.write_text("id,time_s,origin_edge,destination_edge\n"
                    f"1,5,{a},{b}\n2,5000,{a},{b}\n3,6000,{a},{b}\n4,7,nope,{b}\n")
    s = run_scenario(load_scenario(built / "default.sumocfg",
                                   [*TINY, *PY, f"requests.file={json.dumps(str(path))}"]),
                     tmp_path / "run", progress=False)
    assert s["refused_rows"] == 3
    assert s["refused_outside_horizon"] == 2 and s["refused_bad_input"] == 1


def test_sweep_out_into_a_run_directory_is_refused(py_run, built, tmp_path):
    import sumo_ridepool

    run = tmp_path / "run"
    shutil.copytree(py_run, run)
    before = sorted(p.name for p in run.iterdir())
    with pytest.raises(ValueError, match="is a run directory"):
        sumo_ridepool.sweep(built / "default.sumocfg", run, grid={"fleet.size": [1]},
                            workers=1, isolate="worker", **{"scenario__mover": "python"})
    assert sorted(p.name for p in run.iterdir()) == before


# ------------------------------------------------------------- a folder named key=value
def test_a_folder_named_key_value_is_a_folder_not_a_parquet_column(built, py_run, tmp_path,
                                                                    capsys):
    """A sweep names a run ``variant-<name>`` and a variant name may hold ``=``
    (``rewards_gen_b_LN_theta=2``): pyarrow read a Parquet file below such a folder as a
    hive partition and added a column, so joining the epoch parts failed ("Table schema does
    not match") and every such run ended ``failed`` (found by the tiny
    ``benchmarks/manhattan_anticipation.py``)."""
    import pandas as pd

    from sumo_ridepool.api import Result
    from sumo_ridepool.compose import run_scenario

    out = tmp_path / "variant-theta=2" / "run"
    s = run_scenario(load_scenario(built / "default.sumocfg", TINY + PY + SHORT), out,
                     progress=False)
    assert s["status"] == "complete"
    for name in ("epochs", "requests", "vehicles", "refused"):
        cols = pd.read_parquet(out / f"{name}.parquet", partitioning=None).columns
        assert "variant-theta" not in cols
    res = Result.load(out)
    assert "variant-theta" not in res.requests.columns and len(res.requests) == s["requests"]
    copy = tmp_path / "a=1" / "run"  # report reads its tables as files too
    shutil.copytree(py_run, copy)
    code, _ = _cli(["report", str(copy), "--quiet", "--vector", "none"], capsys)  # reads it all
    assert code == 0
    # a request table in a hive-style folder is that file's columns only
    from sumo_ridepool.requests import read_table

    table = tmp_path / "date=2013-01-01" / "trips.parquet"
    table.parent.mkdir()
    pd.DataFrame({"id": ["1"], "time_s": [5.0], "origin_edge": ["a"],
                  "destination_edge": ["b"]}).to_parquet(table)
    assert list(read_table(table).columns) == ["id", "time_s", "origin_edge",
                                               "destination_edge"]


# ------------------------------------------------------------- a build cut short
def test_a_netgenerate_killed_by_a_file_size_limit_leaves_no_network(tmp_path):
    """netgenerate writes aside and renames: killed by SIGXFSZ (``ulimit -f``) it leaves no
    partial ``.net.xml`` behind, and the error says what killed it."""
    net = tmp_path / "g.net.xml"
    code = ("import resource, sys\n"
            "resource.setrlimit(resource.RLIMIT_FSIZE, (60000, 60000))\n"
            "from sumo_ridepool.builtin import generate_grid\n"
            "from sumo_ridepool.errors import ToolError\n"
            "try:\n"
            f"    generate_grid(__import__('pathlib').Path({str(net)!r}), 20, 200.0)\n"
            "except ToolError as exc:\n"
            "    print(exc); sys.exit(3)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=False, timeout=120)
    assert proc.returncode == 3, proc.stderr
    assert "killed by SIGXFSZ (the file size limit" in proc.stdout
    assert list(tmp_path.iterdir()) == []  # neither the network nor its temporary file


@pytest.mark.parametrize("report", [True, False])
def test_a_truncated_cached_network_is_built_again(tiny_dir, tmp_path, caplog, report):
    """A network cut short by an earlier build (with or without its build report) is rebuilt
    with a warning, not reused and reported as a broken file on every run."""
    from sumo_ridepool.builtin import complete_net, ensure_builtin

    folder = tmp_path / "scn"
    shutil.copytree(tiny_dir, folder)
    scn = load_scenario(folder / "default.sumocfg", TINY)
    ensure_builtin(scn)
    good = scn.net_file.read_bytes()
    assert complete_net(scn.net_file)
    scn.net_file.write_bytes(good[: len(good) // 2])
    if not report:
        (folder / "default.net.xml.build.json").unlink()
    assert not complete_net(scn.net_file)
    with caplog.at_level("WARNING", logger="sumo_ridepool.builtin"):
        ensure_builtin(scn)
    assert "is truncated (no closing </net>): it is built again" in caplog.text
    rebuilt = scn.net_file.read_bytes()  # the same net (its header: build time and paths)
    assert complete_net(scn.net_file)
    assert rebuilt.split(b"-->", 1)[1] == good.split(b"-->", 1)[1]
    load_network(scn.net_file)
    caplog.clear()
    with caplog.at_level("WARNING", logger="sumo_ridepool.builtin"):
        ensure_builtin(scn)  # complete now: reused, no warning
    assert "truncated" not in caplog.text
