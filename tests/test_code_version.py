"""Code version in every run (issue 22, item 5): summary.json names the code; report refuses
(or marks) a sweep whose runs come from different code, paired.md marks it."""

from __future__ import annotations

import json
import re

import pandas as pd

import sumo_ridepool
from sumo_ridepool.batch.paired import write_paired
from sumo_ridepool.cli import main
from sumo_ridepool.version import code_version, mixed_code

TINY = {"build__grid": 5, "build__n_requests": 40, "scenario__horizon_s": 600,
        "scenario__drain_s": 300, "scenario__mover": "python"}


def test_summary_names_the_code(tmp_path, tiny_dir):
    r = sumo_ridepool.run(tiny_dir / "default.sumocfg", tmp_path / "run", **TINY)
    s = r.summary
    assert s["code_version"] == sumo_ridepool.__version__
    assert s == {**s, **code_version()}
    if s["code_commit"] is not None:  # a checkout with git
        assert re.fullmatch(r"[0-9a-f]{40}", s["code_commit"])
        assert isinstance(s["code_dirty"], bool)


def test_report_refuses_a_sweep_from_different_code(tmp_path, tiny_dir, capsys):
    out = tmp_path / "sw"
    kw = {"grid": {"fleet.size": [2, 3], "scenario.seed": [1, 2]}, "isolate": "worker", **TINY}
    sumo_ridepool.sweep(tiny_dir / "default.sumocfg", out, **kw)
    table = pd.read_parquet(out / "sweep.parquet")
    assert mixed_code(table) is None
    assert table["code_version"].eq(sumo_ridepool.__version__).all()
    # one run "from older code": the sweep run again skips it and keeps its summary
    old = out / "runs" / table["run_id"].iloc[0] / "summary.json"
    summary = json.loads(old.read_text())
    summary["code_commit"], summary["code_dirty"] = "0" * 40, False
    old.write_text(json.dumps(summary))
    table = sumo_ridepool.sweep(tiny_dir / "default.sumocfg", out, **kw)
    assert not table["ran"].any()
    msg = mixed_code(table)
    assert msg is not None and "000000000000" in msg and table["run_id"].iloc[0] in msg
    assert main(["report", str(out), "--only", "Img:Mismatch", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "different code" in err and "--allow-mixed-code" in err
    assert main(["report", str(out), "--only", "Img:Mismatch", "--quiet",
                 "--allow-mixed-code"]) == 0
    assert "WARNING: the runs come from different code" in (out / "report" / "index.md").read_text()
    # paired.md of the same runs, read as baseline (fleet 2) vs method (fleet 3)
    table["anticipation.technique"] = table["fleet.size"].map({2: "none", 3: "rewards"})
    table["anticipation.theta"] = table["fleet.size"].map({2: 0.0, 3: 2.0})
    paired = write_paired(table, ["anticipation.technique", "scenario.seed"], tmp_path / "p")
    assert paired is not None and "WARNING: the runs come from different code" in paired.read_text()
    fresh = table.assign(code_commit=table["code_commit"].iloc[1],
                         code_dirty=table["code_dirty"].iloc[1])  # as if rerun
    again = write_paired(fresh, ["anticipation.technique", "scenario.seed"], tmp_path / "q")
    assert again is not None and "different code" not in again.read_text()
