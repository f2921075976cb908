"""doc-tables: the docs' marked tables regenerated from stored sweeps, and --check."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest

from sumo_ridepool.batch.paired import paired_stat
from sumo_ridepool.cli import main
from sumo_ridepool.report import doc_tables

ROOT = Path(__file__).resolve().parents[2]
ARGS = "--by fleet.size --baseline fleet.size=1 --kpis rejection_rate vht_h --relative vht_h"


def _doc(folder: Path, marker: str, body: str = "old table") -> Path:
    doc = folder / "page.md"
    doc.write_text(f"# Page\n\nText before.\n\n{marker}\n{body}\n<!-- /table -->\n\nAfter.\n",
                   encoding="utf-8")
    return doc


@pytest.fixture(scope="module")
def tiny_docs(tmp_path_factory, tiny_sweep):
    """A docs folder with a stored real tiny sweep (fleet 1 vs 2, seeds 1-2, matrix mover:
    ``tiny_sweep`` of tests/conftest.py, shared with test_report.py)."""
    tmp = tmp_path_factory.mktemp("doc_tables")
    docs = tmp / "docs"
    assert main(["doc-tables", "--store", str(tiny_sweep), str(docs / "sweeps" / "tiny")]) == 0
    return docs


def test_store_keeps_the_table_without_machine_paths(tiny_docs):
    stored = tiny_docs / "sweeps" / "tiny"
    assert sorted(p.name for p in stored.iterdir()) == ["sweep.csv", "sweep.json"]
    df = pd.read_csv(stored / "sweep.csv")
    assert len(df) == 4 and (df["status"] == "done").all()
    assert "run_dir" not in df.columns and "error" not in df.columns
    assert "/" not in (stored / "sweep.json").read_text().split('"scenario": ')[1].split(",")[0]


def test_store_reduces_an_absolute_paired_path_to_its_name(tiny_docs, tmp_path):
    """A sweep made before sweep.json named paired.md by name held this machine's path."""
    src = tmp_path / "old"
    shutil.copytree(tiny_docs / "sweeps" / "tiny", src)
    meta = json.loads((src / "sweep.json").read_text())
    (src / "sweep.json").write_text(json.dumps({**meta, "paired": "/home/me/sw/paired.md"}))
    (src / "paired.md").write_text("| a |\n")
    dest = tmp_path / "stored"
    assert main(["doc-tables", "--store", str(src), str(dest)]) == 0
    assert json.loads((dest / "sweep.json").read_text())["paired"] == "paired.md"
    assert (dest / "paired.md").read_text() == "| a |\n"


def test_regenerate_writes_the_paired_table_and_check_detects_a_changed_number(tiny_docs):
    doc = _doc(tiny_docs, f'<!-- table: sweep=sweeps/tiny args="{ARGS}" -->')
    assert main(["doc-tables", str(doc), "--check"]) == 1  # the placeholder is stale
    assert "old table" in doc.read_text()
    assert main(["doc-tables", str(tiny_docs)]) == 0
    text = doc.read_text()
    assert "old table" not in text and text.startswith("# Page\n\nText before.")
    assert text.endswith("<!-- /table -->\n\nAfter.\n")
    df = pd.read_csv(tiny_docs / "sweeps" / "tiny" / "sweep.csv").sort_values("scenario.seed")
    one, two = (df[df["fleet.size"] == n] for n in (1, 2))
    rows: dict[str, str] = {}  # the first table's rows (the relative table follows)
    for line in text.splitlines():
        if line.startswith(("| 1 |", "| 2 |")):
            rows.setdefault(line.split("|")[1].strip(), line)
    # the means and the paired difference of the real runs, with paired.py's t interval
    assert f"| {one['rejection_rate'].mean() * 100:.2f} |" in rows["1"]
    st = paired_stat(one["vht_h"].to_numpy(), two["vht_h"].to_numpy())
    assert f"{st.mean:+.2f} [{st.low:+.2f}, {st.high:+.2f}]" in rows["2"]
    assert "relative change of VHT h" in text
    assert "`docs/sweeps/tiny/command.sh`" in text and "paired_table.py docs/sweeps/tiny" in text
    assert main(["doc-tables", str(tiny_docs), "--check"]) == 0

    changed = text.replace(f"{one['rejection_rate'].mean() * 100:.2f}",
                           f"{one['rejection_rate'].mean() * 100 + 0.01:.2f}", 1)
    assert changed != text
    doc.write_text(changed)
    assert main(["doc-tables", str(doc), "--check"]) == 1
    assert doc.read_text() == changed  # --check writes nothing
    assert main(["doc-tables", str(doc)]) == 0
    assert doc.read_text() == text


@pytest.mark.parametrize(("marker", "error"), [
    ('<!-- table: sweep=../outside args="--by variant --baseline variant=b" -->',
     "must be a relative path inside"),
    ('<!-- table: sweep=sweeps/tiny args="--by variant" -->', "--baseline"),
    ('<!-- table: sweep=sweeps/tiny args="--by variant --baseline variant=b --kpis nope" -->',
     "invalid choice"),
    ('<!-- table: sweep=sweeps/tiny -->', "needs sweep=DIR and args"),
    ('<!-- table: sweep=sweeps/tiny args="--by x" run="rm -rf /" -->', "expected sweep=DIR"),
    ('<!-- table: sweep=sweeps/none args="--by variant --baseline variant=b" -->',
     "not a sweep directory"),
    ('<!-- table: sweep=sweeps/tiny args="--by nosuch --baseline nosuch=1" -->',
     "'nosuch' not a column"),
])
def test_bad_markers_are_user_errors_naming_the_file(tiny_docs, tmp_path, capsys, marker,
                                                     error):
    folder = tmp_path / "docs"
    folder.mkdir()
    shutil.copytree(tiny_docs / "sweeps", folder / "sweeps")
    doc = _doc(folder, marker)
    before = doc.read_text()
    assert main(["doc-tables", str(doc)]) == 2
    err = capsys.readouterr().err
    assert error in err and "page.md" in err
    assert doc.read_text() == before


def test_a_sweep_reached_through_a_symlink_out_of_the_docs_is_refused(tiny_docs, tmp_path):
    folder = tmp_path / "docs"
    folder.mkdir()
    (folder / "sweeps").symlink_to(tiny_docs / "sweeps")
    doc = _doc(folder, f'<!-- table: sweep=sweeps/tiny args="{ARGS}" -->')
    with pytest.raises(ValueError, match="must be a relative path inside"):
        doc_tables.regenerate(doc)


def test_unclosed_and_nested_markers():
    m = '<!-- table: sweep=s args="--by v --baseline v=1" -->'
    with pytest.raises(ValueError, match="never closed"):
        doc_tables.parse(f"a\n{m}\nb\n", "x.md")
    with pytest.raises(ValueError, match=r"x\.md:3: table marker inside"):
        doc_tables.parse(f"a\n{m}\n{m}\n<!-- /table -->\n", "x.md")
    with pytest.raises(ValueError, match="without an opening"):
        doc_tables.parse("a\n<!-- /table -->\n", "x.md")
    assert doc_tables.parse(f"```markdown\n{m}\n```\n", "x.md") == []  # an example
    blocks = doc_tables.parse(f"a\n{m}\nold\n<!-- /table -->\n", "x.md")
    assert [(b.start, b.end, b.sweeps) for b in blocks] == [(1, 3, ("s",))]


def test_table_status():
    text = ("| a |\n|---|\n| 1 |\n\n*(historical: made by commit abc with the command above; "
            "not yet regenerated from a stored sweep)*\n\n| b |\n|---|\n\n"
            "<!-- descriptive table: settings -->\n\n| c |\n|---|\n")
    assert doc_tables.table_status(text) == [(1, "historical"), (7, "other"),
                                             (12, "descriptive")]


def test_the_real_docs_match_their_stored_sweeps():
    """docs/*.md: every marked table is what its stored sweep gives (no drift)."""
    docs = ROOT / "docs"
    blocks = [b for doc in docs.glob("*.md") for b in doc_tables.parse(doc.read_text())]
    assert blocks, "no generated table in docs/"
    for doc in docs.glob("*.md"):
        text = doc.read_text(encoding="utf-8")
        assert doc_tables.regenerate(doc, text) == text, (
            f"{doc.name} differs from its stored sweeps: python -m sumo_ridepool doc-tables docs")


def test_every_measured_table_is_generated_or_historical():
    """fidelity.md and results.md: a table is regenerated from a stored sweep or says it is not."""
    for name in ("fidelity.md", "results.md"):
        text = (ROOT / "docs" / name).read_text(encoding="utf-8")
        other = [line for line, status in doc_tables.table_status(text) if status == "other"]
        assert other == [], f"docs/{name}: tables at lines {other} neither generated nor historical"
