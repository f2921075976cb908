"""Fuzzed request tables: a clear error naming the file, or a run whose outputs hold."""

from __future__ import annotations

import csv
import uuid

import numpy as np
import pandas as pd
import pytest
from fuzz_helpers import COUNT, EXAMPLES, TINY, check_run
from hypothesis import given, settings
from hypothesis import strategies as st

from sumo_ridepool.compose import prepare, run_scenario
from sumo_ridepool.network import load_network
from sumo_ridepool.requests import MAX_PASSENGERS, REFUSAL_REASONS, load_requests

HORIZON = 900.0
CAP = 3

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.sampled_from([0, 1, 2, 3, 4, -1, 1e400, -1e400, 2.5, 1.0, 899.9, 900, 1e-300]),
)
texts = st.one_of(st.text(max_size=8), st.sampled_from(["", " ", "nan", "inf", "1e400", "NULL",
                                                        "99999999999999999999", "１", "٣"]))
cells = st.one_of(st.none(), numbers, texts, st.booleans())


@pytest.fixture(scope="module")
def net_and_scn(tiny_dir):
    from sumo_ridepool.config import load_scenario

    scn = load_scenario(tiny_dir / "default.sumocfg", [*TINY, "scenario.mover=python"])
    prepare(scn, progress=False)
    return load_network(scn.net_file), scn


@st.composite
def tables(draw, edges: list[str]):
    n = draw(st.integers(min_value=0, max_value=25))
    edge = st.one_of(st.sampled_from(edges), cells)
    ids = draw(st.lists(st.one_of(st.sampled_from(["a", "b", "c"]), cells), min_size=n, max_size=n))
    rows = {
        "id": ids,
        "time_s": draw(
            st.lists(st.one_of(st.floats(0, HORIZON - 1), cells), min_size=n, max_size=n)
        ),
        "origin_edge": draw(st.lists(edge, min_size=n, max_size=n)),
        "destination_edge": draw(st.lists(edge, min_size=n, max_size=n)),
    }
    if draw(st.booleans()):
        rows["passengers"] = draw(st.lists(st.one_of(st.integers(1, 3), cells), min_size=n,
                                           max_size=n))
    fmt = draw(st.sampled_from(["csv", "csv-latin1", "parquet"]))
    return pd.DataFrame(rows), fmt


def _write(df: pd.DataFrame, fmt: str, folder) -> tuple:
    path = folder / f"t-{uuid.uuid4().hex[:8]}.{'parquet' if fmt == 'parquet' else 'csv'}"
    if fmt == "parquet":
        try:
            df.to_parquet(path)
        except Exception:  # noqa: BLE001 - mixed object columns: as text, nulls kept
            df = df.map(lambda v: None if v is None else str(v))
            df.to_parquet(path)
    else:
        # every field quoted, so a cell holding a line break stays one row
        path.write_bytes(df.to_csv(index=False, quoting=csv.QUOTE_ALL).encode(
            "latin-1" if fmt == "csv-latin1" else "utf-8", errors="replace"))
    return path, len(df)


def _check_table(t, n_rows: int) -> None:
    acc, ref = t.accepted, t.refused
    assert sorted(acc["row"].tolist() + ref["row"].tolist()) == list(range(n_rows))
    assert set(ref["reason"]) <= set(REFUSAL_REASONS)
    assert acc["id"].is_unique and (acc["id"] != "").all()
    tm = acc["time_s"].to_numpy(float)
    assert np.all(np.isfinite(tm)) and np.all((tm >= 0) & (tm < HORIZON))
    pax = acc["passengers"].to_numpy()
    assert pax.dtype.kind == "i" and np.all((pax >= 1) & (pax <= min(CAP, MAX_PASSENGERS)))
    assert np.all(np.isfinite(acc["direct_s"].to_numpy(float)))


@given(data=st.data())
def test_fuzzed_tables_load_or_fail_clearly(net_and_scn, tmp_path_factory, data):
    COUNT["inputs"] += 1
    net, _ = net_and_scn
    df, fmt = data.draw(tables(net.edge_ids[:40]))
    path, n = _write(df, fmt, tmp_path_factory.mktemp("fz"))
    try:
        t = load_requests(path, net, horizon_s=HORIZON, max_passengers=CAP)
    except ValueError as exc:
        assert str(path) in str(exc)  # names the file (and the line for decoding errors)
        if "UTF-8" in str(exc):
            assert f"{path}:" in str(exc)
        return
    _check_table(t, n)


@settings(max_examples=max(EXAMPLES // 2, 1))  # a whole (tiny) run per input
@given(data=st.data())
def test_fuzzed_tables_run_with_invariants(net_and_scn, tmp_path_factory, data):
    COUNT["inputs"] += 1
    net, scn = net_and_scn
    df, fmt = data.draw(tables(net.edge_ids))
    folder = tmp_path_factory.mktemp("fzrun")
    path, n = _write(df, "csv" if fmt == "csv-latin1" else fmt, folder)
    from sumo_ridepool.config import load_scenario

    s2 = load_scenario(scn.sumocfg, [*TINY, "scenario.mover=python", f'requests.file="{path}"'])
    try:
        run_scenario(s2, folder / "run", progress=False)
    except ValueError as exc:
        assert str(path) in str(exc)
        return
    check_run(folder / "run", n, CAP)
