"""docs/reliability.md's mutation table is what tools/mutation_score.py computes from the
committed verdicts (docs/mutation/verdicts.json), and every test it names exists."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT / "docs" / "mutation" / "verdicts.json"


def _tool():
    spec = importlib.util.spec_from_file_location("mutation_score",
                                                  ROOT / "tools" / "mutation_score.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_docs_table_is_the_tools_output_of_the_committed_verdicts(capsys):
    tool = _tool()
    table = tool.record_table(tool.read_record(RECORD))
    doc = (ROOT / "docs" / "reliability.md").read_text(encoding="utf-8")
    assert table in doc, f"docs/reliability.md: run tools/mutation_score.py --verdicts {RECORD}"
    assert tool.main(["--verdicts", str(RECORD)]) == 0
    assert capsys.readouterr().out.strip() == table


def test_every_killing_test_exists_and_every_equivalence_has_a_reason():
    mutants = _tool().read_record(RECORD)
    for name, entry in mutants.items():
        if "killed_by" in entry:
            path, _, test = entry["killed_by"].partition("::")
            assert re.search(rf"^def {re.escape(test.split('[')[0])}\(",
                             (ROOT / path).read_text(encoding="utf-8"), re.M), name
        if "equivalent" in entry:
            assert entry["code"] == 0 and len(entry["equivalent"]) > 10, name


def test_a_bad_record_is_refused_naming_the_file(tmp_path, capsys):
    tool = _tool()
    bad = tmp_path / "v.json"
    bad.write_text(json.dumps({"mutants": {"not a mutant": {"code": 1}}}))
    assert tool.main(["--verdicts", str(bad)]) == 2
    assert f"{bad}: bad entry 'not a mutant'" in capsys.readouterr().err
    bad.write_text("[]")
    with pytest.raises(ValueError, match="no 'mutants' object"):
        tool.read_record(bad)
