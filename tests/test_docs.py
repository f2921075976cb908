"""docs/scenario.md is the generator's output, and it names every key the code accepts."""

from __future__ import annotations

from dataclasses import fields

from sumo_ridepool.anticipation.settings import AnticipationSettings
from sumo_ridepool.config import SCHEMA
from sumo_ridepool.dispatch.rtv.params import RTVParams
from sumo_ridepool.docs import DOC_FILE, main, scenario_markdown
from sumo_ridepool.rates.factory import DEFAULT_PARAMS, PARAM_DOCS
from sumo_ridepool.settings import SECTIONS


def test_committed_doc_is_generated():
    assert DOC_FILE.read_text(encoding="utf-8") == scenario_markdown(), (
        "docs/scenario.md is stale: run python -m sumo_ridepool.docs"
    )
    assert main(["--check"]) == 0


def test_every_key_is_documented():
    text = scenario_markdown()
    keys = [k for sec in SCHEMA.values() for k in sec]
    keys += [f.name for f in fields(RTVParams)] + [f.name for f in fields(AnticipationSettings)]
    keys += [k for p in DEFAULT_PARAMS.values() for k in p]
    for k in keys:
        assert f"| `{k}` |" in text, k
    # and has a meaning (no empty description cell)
    assert "|  |" not in text
    # every setting is a field with its help text beside it (settings.py): nothing undocumented
    for cls in [*SECTIONS.values(), RTVParams]:
        for f in fields(cls):
            if f.name in ("rtv", "params"):  # DispatcherSettings' typed RTV part and raw table
                continue
            assert f.metadata.get("help", "").strip(), (cls.__name__, f.name)
    assert set(PARAM_DOCS) >= {k for p in DEFAULT_PARAMS.values() for k in p}


def test_check_detects_a_stale_doc(tmp_path):
    stale = tmp_path / "scenario.md"
    stale.write_text(scenario_markdown().replace("max_trip_size", "max_trips"))
    assert main(["--check", "--out", str(stale)]) == 1
    assert main(["--out", str(stale)]) == 0
    assert main(["--check", "--out", str(stale)]) == 0
