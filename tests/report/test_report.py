"""``report``: every figure from a tiny sweep, and the paper's axes where a sweep has them."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.image as mpimg
import pandas as pd
import pytest

from sumo_ridepool.batch.sweep import flatten_settings, kpis
from sumo_ridepool.report import FIGURES, ReportOptions, make_report
from sumo_ridepool.report import cli as report_cli
from sumo_ridepool.report.figures import file_name

OPTS = ReportOptions(t_max=30.0)  # several zones on the 5 x 5 grid (150 s would give one)
# the tests of what the figures show need no PDF/SVG copy (test_generic_sweep_writes_every_figure
# checks them for every figure): PNGs only, about a third of the time
QUICK = ReportOptions(t_max=30.0, vector=())
LABELS = [lab for lab, _ in FIGURES]


@pytest.fixture(scope="module")
def sweep_dir(tiny_sweep) -> Path:
    """A real tiny sweep: fleet.size 1, 2 x seeds 1, 2 (Python mover), shared with
    test_doc_tables.py (``tiny_sweep`` of tests/conftest.py: read-only, reports go to
    ``tmp_path``)."""
    return tiny_sweep


def _png_ok(path: Path) -> None:
    assert path.is_file() and path.stat().st_size > 2000, path
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100
    assert img.std() > 0.01  # not blank


def test_generic_sweep_writes_every_figure(sweep_dir, tmp_path):
    rep = make_report(sweep_dir, tmp_path / "rep", OPTS)
    assert [r.label for r in rep.figures] == LABELS
    for r in rep.figures:
        assert r.file is not None, f"{r.label}: {r.skipped}"
        assert r.file.name == file_name(r.label)
        _png_ok(r.file)
        for suffix in (".pdf", ".svg"):  # the paper-ready copies
            assert r.file.with_suffix(suffix).stat().st_size > 1000, (r.label, suffix)
        assert r.file.with_suffix(".caption.txt").read_text().startswith("Figure: ")
    by = {r.label: r for r in rep.figures}
    assert any("drawn against fleet.size" in n for n in by["Img:IdleVSFinal"].notes)
    assert any("seeds" in n for n in by["Img:RejVHT10Days"].notes)
    tab = pd.read_csv(tmp_path / "rep" / "tab_Mismatch.csv")
    assert tab["method"].tolist() == ["baseline", "fleet=2"]
    assert (tab["mean_Mz"] > 0).all() and (tab["zones"] > 1).all()
    index = (tmp_path / "rep" / "index.md").read_text()
    for lab in LABELS:
        assert f"`{lab}`" in index and file_name(lab) in index
    assert "tab:Mismatch" in index


def test_strict_skips_substituted_axes(sweep_dir, tmp_path):
    rep = make_report(
        sweep_dir,
        tmp_path / "rep",
        ReportOptions(t_max=30.0, strict=True, vector=()),
        only=["Img:IdleVSFinal", "Img:RejVHT10Days", "Img:Mismatch"],
    )
    by = {r.label: r for r in rep.figures}
    assert (
        by["Img:IdleVSFinal"].file is None and "anticipation.theta" in by["Img:IdleVSFinal"].skipped
    )
    assert by["Img:RejVHT10Days"].file is None and "day" in by["Img:RejVHT10Days"].skipped
    assert by["Img:Mismatch"].file is not None  # one panel of all runs


def test_single_run_report(sweep_dir, tmp_path, capsys):
    run_dir = sweep_dir / "runs" / "fleet-2_seed-1"
    args = report_cli.argparse.Namespace(
        dir=run_dir,
        out=tmp_path / "rep",
        only=None,
        strict=False,
        t_max=30.0,
        mismatch_window=None,
        dpi=80,
        vector=(),
        baseline=None,
        allow_mixed_code=False,
        quiet=True,
    )
    assert report_cli.run(args) == 0
    assert "2 figures written, 10 skipped" in capsys.readouterr().out
    _png_ok(tmp_path / "rep" / "Img_Mismatch.png")
    _png_ok(tmp_path / "rep" / "Img_PaperWalking.png")
    # no vector copy was asked for: PNGs and their captions only
    assert (tmp_path / "rep" / "Img_Mismatch.caption.txt").is_file()
    assert (tmp_path / "rep" / "dash_fleet.caption.txt").is_file()
    assert not [*(tmp_path / "rep").glob("*.pdf"), *(tmp_path / "rep").glob("*.svg")]
    index = (tmp_path / "rep" / "index.md").read_text()
    assert "single run" in index


# ---------------------------------------------------------------------- paper axes
def _constructed(folder: Path, runs: list[Path], rows: list[dict]) -> Path:
    """A sweep table over real tiny runs, with the given (anticipation) settings columns."""
    out = []
    for k, extra in enumerate(rows):
        d = runs[k % len(runs)]
        s = json.loads((d / "summary.json").read_text())
        row = {
            **flatten_settings(s["settings"]),
            **kpis(s),
            "run_id": f"r{k}",
            "status": "done",
            "run_dir": str(d),
            "fleet.size": 2,
            "scenario.seed": 1,
        }
        row.update(extra)
        out.append(row)
    folder.mkdir(parents=True)
    pd.DataFrame(out).to_parquet(folder / "sweep.parquet")
    return folder


@pytest.fixture(scope="module")
def runs(sweep_dir) -> list[Path]:
    return sorted((sweep_dir / "runs").iterdir())


def test_rewards_sweep_uses_theta_rate_node(runs, tmp_path):
    rows = [
        {
            "anticipation.technique": "rewards",
            "anticipation.theta": th,
            "anticipation.rate": rate,
            "anticipation.node": node,
        }
        for th in (0, 2, 4)
        for rate in ("gen_b", "rej_b", "rej_pf")
        for node in ("ln", "in")
    ]
    d = _constructed(tmp_path / "rewards", runs, rows)
    rep = make_report(d, None, QUICK)
    by = {r.label: r for r in rep.figures}
    idle = " ".join(by["Img:IdleVSFinal"].notes)
    assert "x = anticipation.theta" in idle and "series = anticipation.node" in idle
    assert "anticipation.rate restricted to gen_b" in idle
    meth = " ".join(by["Img:7methods"].notes)
    assert "series = anticipation.rate" in meth and "anticipation.node restricted to ln" in meth
    assert "restricted to gen_b, rej_pf" in " ".join(by["Img:TWDetour"].notes)
    for lab in ("Img:ResultsArtificial1", "Img:ResultsArtificial2"):
        assert by[lab].file is None and "anticipation.gamma" in by[lab].skipped
    for lab in ("Img:RejVHT10Days", "Img:TWDet10Days"):
        assert by[lab].file is None and "day" in by[lab].skipped
    rej = " ".join(by["fig:RejInTime"].notes)
    assert "baseline: Θ = 0" in rej and "Gen_B" in rej and "Rej_PF" in rej and "Rej_B" not in rej
    for lab in (
        "Img:IdleVSFinal",
        "Img:7methods",
        "Img:TWDetour",
        "fig:RejInTime",
        "Img:WhereVeh",
        "Img:WhereRej",
        "Img:Mismatch",
        "Img:PaperWalking",
    ):
        _png_ok(by[lab].file)
    tab = pd.read_csv(d / "report" / "tab_Mismatch.csv")
    assert tab["method"].iloc[0] == "baseline" and len(tab) == 3


def test_artificial_sweep_uses_gamma_and_baseline(runs, tmp_path):
    rows = [{"anticipation.technique": "none", "scenario.seed": s} for s in (1, 2)]
    rows += [
        {
            "anticipation.technique": "artificial",
            "anticipation.gamma": g,
            "anticipation.rate": r,
            "scenario.seed": s,
        }
        for g in (0.0125, 0.025)
        for r in ("gen_b", "gen_pf")
        for s in (1, 2)
    ]
    d = _constructed(tmp_path / "artificial", runs, rows)
    rep = make_report(d, tmp_path / "rep", QUICK)
    by = {r.label: r for r in rep.figures}
    for lab in ("Img:ResultsArtificial1", "Img:ResultsArtificial2"):
        notes = " ".join(by[lab].notes)
        assert "x = anticipation.gamma" in notes and "series = anticipation.rate" in notes
        assert "baseline: 2 runs with none" in notes
        _png_ok(by[lab].file)
    assert by["Img:IdleVSFinal"].file is None and "theta" in by["Img:IdleVSFinal"].skipped
    assert "baseline: technique = none" in " ".join(by["Img:WhereRej"].notes)


def test_days_and_variants(runs, tmp_path):
    variants = {
        "baseline": {"anticipation.technique": "none"},
        "rewards": {"anticipation.technique": "rewards", "anticipation.theta": 6.0},
        "artificial": {"anticipation.technique": "artificial", "anticipation.gamma": 0.0125},
    }
    rows = [
        {"variant": v, "day": day, **s}
        for v, s in variants.items()
        for day in ("2013-01-15", "2013-01-16", "2013-01-17")
    ]
    d = _constructed(tmp_path / "days", runs, rows)
    rep = make_report(d, tmp_path / "rep", QUICK)
    by = {r.label: r for r in rep.figures}
    for lab in ("Img:RejVHT10Days", "Img:TWDet10Days"):
        notes = " ".join(by[lab].notes)
        assert "x = day" in notes and "methods = variant" in notes
        _png_ok(by[lab].file)
    rej = " ".join(by["fig:RejInTime"].notes)
    assert "baseline: variant baseline" in rej and "rewards" in rej and "artificial" in rej
    _png_ok(by["Img:WhereVeh"].file)


def test_not_a_report_dir(tmp_path):
    with pytest.raises(FileNotFoundError, match="neither"):
        make_report(tmp_path)


def test_unknown_figure(sweep_dir, tmp_path):
    with pytest.raises(ValueError, match="unknown figure"):
        make_report(sweep_dir, tmp_path / "rep", only=["Img:Nope"])


# ---------------------------------------------------------------------- honest figures
def test_artificial_baseline_missing_or_from_theta_zero(runs, tmp_path, monkeypatch):
    from sumo_ridepool.report import figures

    drawn = {}
    real = figures._heading

    def record(fig, title, notes):
        drawn[title.split(":")[0] + ":" + title.split(":")[1]] = list(notes)
        real(fig, title, notes)

    monkeypatch.setattr(figures, "_heading", record)
    art = [
        {"anticipation.technique": "artificial", "anticipation.gamma": g,
         "anticipation.rate": "gen_b"}
        for g in (0.0125, 0.025)
    ]
    d = _constructed(tmp_path / "nobase", runs, art)
    rep = make_report(d, None, QUICK, only=["Img:ResultsArtificial1"])
    (res,) = rep.figures
    assert res.file is not None and any("NO BASELINE" in n for n in res.notes)
    assert any("NO BASELINE" in n for n in drawn["Img:ResultsArtificial1"])  # on the figure
    rewards0 = [{"anticipation.technique": "rewards", "anticipation.theta": 0.0}]
    d = _constructed(tmp_path / "base0", runs, art + rewards0)
    (res,) = make_report(d, None, QUICK, only=["Img:ResultsArtificial1"]).figures
    assert any("rewards runs at Θ = 0" in n for n in res.notes)
    assert not any("NO BASELINE" in n for n in drawn["Img:ResultsArtificial1"])


def test_substitute_axis_is_written_on_the_figure(sweep_dir, tmp_path, monkeypatch):
    from sumo_ridepool.report import figures

    drawn = []
    monkeypatch.setattr(figures, "_heading", lambda fig, title, notes: drawn.append((title, notes)))
    make_report(sweep_dir, tmp_path / "rep", QUICK, only=["Img:IdleVSFinal", "Img:RejVHT10Days"])
    (idle_title, idle), (_days_title, days) = drawn
    assert idle_title.startswith("Img:IdleVSFinal: ") and "Θ" in idle_title
    assert any("drawn against fleet.size" in n for n in idle)
    assert any("seeds" in n and "stand for the paper's days" in n for n in days)


def test_few_zones_are_warned(sweep_dir, tmp_path, caplog):
    # t_M = 150 s covers the whole 5 x 5 grid from one centre: one zone
    rep = make_report(sweep_dir, tmp_path / "rep", ReportOptions(t_max=150.0, vector=()),
                      only=["Img:WhereRej", "Img:Mismatch"])
    for r in rep.figures:
        assert r.file is not None
        assert any(n.startswith("WARNING: only 1 zone") for n in r.notes), r.notes
    assert "a zone map says little" in caplog.text
    assert "WARNING: only 1 zone" in (tmp_path / "rep" / "index.md").read_text()


def test_vector_option():
    p = report_cli.argparse.ArgumentParser()
    report_cli.add_arguments(p)
    assert p.parse_args(["DIR"]).vector == ("pdf", "svg")
    assert p.parse_args(["DIR", "--vector", "PDF"]).vector == ("pdf",)
    assert p.parse_args(["DIR", "--vector", "svg,pdf"]).vector == ("svg", "pdf")
    assert p.parse_args(["DIR", "--vector", "none"]).vector == ()
    for bad in ("png", ",", "pdf,eps"):
        with pytest.raises(SystemExit) as exc:
            p.parse_args(["DIR", "--vector", bad])
        assert exc.value.code == 2
    with pytest.raises(ValueError, match="unknown vector format"):
        ReportOptions(vector=("png",))
