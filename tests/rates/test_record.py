"""Recording rates to parquet and drawing a rate map."""

from __future__ import annotations

import numpy as np
import pytest

from sumo_ridepool.rates import make_rate
from sumo_ridepool.rates.record import (
    RateRecorder,
    RecordingRate,
    plot_rate_map,
    rates_at,
    read_rates,
)


def test_recorder_roundtrip(tmp_path):
    rec = RateRecorder("gen_b", 5)
    rec.record(0, 60.0, np.array([0, 2.0, 0, 0, 1.5]))
    rec.record(1, 120.0, np.zeros(5))
    rec.record(2, 180.0, np.array([0.25, 0, 0, 0, 0]))
    path = rec.write(tmp_path / "rates.parquet")
    frame, meta = read_rates(path)
    assert meta == {"rate": "gen_b", "n_nodes": "5"}
    assert list(frame.columns) == ["epoch", "time", "node", "value"]
    assert len(frame) == 3 and frame["value"].dtype == np.float32
    np.testing.assert_array_equal(rates_at(frame, 0, 5), [0, 2.0, 0, 0, 1.5])
    np.testing.assert_array_equal(rates_at(frame, 1, 5), np.zeros(5))
    np.testing.assert_array_equal(rates_at(frame, 2, 5), [0.25, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="shape"):
        rec.record(3, 240.0, np.zeros(4))


def test_empty_recorder_writes(tmp_path):
    frame, _ = read_rates(RateRecorder("rej_b", 3).write(tmp_path / "e.parquet"))
    assert len(frame) == 0
    assert list(frame.columns) == ["epoch", "time", "node", "value"]  # issue 23 (mutmut)


def test_recording_wrapper(grid):
    m = RecordingRate(make_rate("gen_b", grid, seed=0), grid.n_nodes)
    m.update(60.0, np.array([1, 1, 2]), np.array([]))
    m.update(120.0, np.array([3]), np.array([]))
    frame = m.recorder.to_frame()
    assert frame["epoch"].tolist() == [0, 0, 1] and frame["value"].tolist() == [2, 1, 1]
    assert m.name == "gen_b" and m.kind == "gen"
    assert m.recorder.name == "gen_b"  # mutmut (issue 23): the recorder's name was unchecked


def test_plot_writes_png(grid, tmp_path):
    rates = make_rate("gen_s", grid, seed=0).update(0.0, np.array([5, 5, 10]), np.array([]))
    out = plot_rate_map(grid, rates, tmp_path / "map.png", title="Gen_S")
    data = out.read_bytes()
    assert len(data) > 1000 and data[:8] == b"\x89PNG\r\n\x1a\n"
    out0 = plot_rate_map(grid, np.zeros(16), tmp_path / "zero.png")
    assert out0.stat().st_size > 0
    with pytest.raises(ValueError, match="shape"):
        plot_rate_map(grid, np.zeros(3), tmp_path / "bad.png")
