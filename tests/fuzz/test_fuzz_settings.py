"""Fuzzed sidecar settings and ``--set`` values: a ConfigError naming the key and where it was
given, or a scenario whose (tiny) run completes with the invariants."""

from __future__ import annotations

import uuid

import pytest
from fuzz_helpers import COUNT, EXAMPLES, TINY, check_run
from hypothesis import given, settings
from hypothesis import strategies as st

from sumo_ridepool.cli import USER_ERRORS
from sumo_ridepool.compose import run_scenario
from sumo_ridepool.config import SCHEMA, ConfigError, load_scenario

KEYS = [f"{s}.{k}" for s, keys in SCHEMA.items() for k in keys
        if s not in ("build", "sumo") and f"{s}.{k}" not in ("requests.file", "scenario.mover")]
#: keys whose valid values are cheap enough to run (others are only validated)
RUNNABLE = {"constraints.delta_s", "constraints.omega_w_s", "constraints.omega_d_s",
            "constraints.pickup_slack_s", "constraints.dwell_s", "costs.p_w", "costs.p_v",
            "costs.p_o", "costs.p_ko", "fleet.capacity", "scenario.seed", "network.time_factor",
            "network.edge_penalty_s", "scenario.name", "requests.snap_max_m"}

values = st.one_of(
    st.integers(min_value=-(2**63), max_value=2**63 - 1).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(lambda x: repr(x).replace("inf", "inf")),
    st.sampled_from(["inf", "-inf", "nan", "1e400", "1e-9", "0", "-1", "70", "1", "3", "2.5",
                     "true", '"x"', "[1, 2]", "{a = 1}", "", "=", "'unterminated", "1e9",
                     "60", "300", "599", "0.0001"]),
    st.text(max_size=12),
)
keys = st.one_of(st.sampled_from(KEYS), st.sampled_from(["fleet.sise", "flet.size", "x", "a.b.c",
                                                         ".x", "scenario.", "=1"]))


@settings(max_examples=EXAMPLES)
@given(key=keys, value=values)
def test_fuzzed_set_values(tiny_dir, tmp_path_factory, key, value):
    COUNT["inputs"] += 1
    item = f"{key}={value}"
    try:
        scn = load_scenario(tiny_dir / "default.sumocfg", [*TINY, "scenario.mover=python", item])
    except ConfigError as exc:
        assert "--set" in str(exc) and "default.toml" not in str(exc), str(exc)
        return
    if key not in RUNNABLE:
        return
    out = tmp_path_factory.mktemp("fzset") / "run"
    try:
        run_scenario(scn, out, progress=False)
    except USER_ERRORS as exc:  # e.g. a time window no vehicle can meet is still a clear error
        assert str(exc)
        return
    check_run(out, 60, scn.settings["fleet"]["capacity"])


sidecar_text = st.one_of(
    st.text(max_size=200),
    st.binary(max_size=200).map(lambda b: b.decode("latin-1")),
    st.sampled_from(["[scenario]\nhorizon_s = inf\n", "[constraints]\ndelta_s = 1e400\n",
                     "[fleet]\nsize = 99999999999999999999\n", "[fleet\nsize=1",
                     "[scenario]\nseed = -1\n", "scenario = 3\n", "[rates]\nx = 1\n",
                     "[constraints]\ndelta_s = 70\n"]),
)


@settings(max_examples=EXAMPLES)
@given(text=sidecar_text, raw=st.booleans())
def test_fuzzed_sidecars(tiny_dir, tmp_path_factory, text, raw):
    COUNT["inputs"] += 1
    folder = tmp_path_factory.mktemp("fzside")
    name = f"s{uuid.uuid4().hex[:6]}"
    (folder / f"{name}.sumocfg").write_text((tiny_dir / "default.sumocfg").read_text().replace(
        "default.net.xml", str(tiny_dir / "default.net.xml")))
    data = (
        text.encode("latin-1", errors="replace") if raw else text.encode("utf-8", "surrogatepass")
    )
    (folder / f"{name}.toml").write_bytes(data)
    try:
        load_scenario(folder / f"{name}.sumocfg")
    except ConfigError as exc:
        assert f"{name}.toml" in str(exc), str(exc)
    except Exception as exc:  # noqa: BLE001
        pytest.fail(f"{type(exc).__name__} instead of a ConfigError: {exc}")
