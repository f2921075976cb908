"""Fuzzed replay logs: ``read_commands`` either returns only allowed, well-typed calls on
vehicles the log added, or raises ValueError naming ``commands.jsonl:<line>``; nothing a log
names is ever executed."""

from __future__ import annotations

import json
import uuid
from pathlib import Path

import pytest
from fuzz_helpers import COUNT, EXAMPLES, TINY
from hypothesis import given, settings
from hypothesis import strategies as st

from sumo_ridepool import replay as rp
from sumo_ridepool.compose import run_scenario
from sumo_ridepool.config import load_scenario


@pytest.fixture(scope="module")
def real_log(tiny_dir, tmp_path_factory) -> list[str]:
    out = tmp_path_factory.mktemp("fzlog")
    run_scenario(load_scenario(tiny_dir / "default.sumocfg", [*TINY, "fleet.size=2"]), out,
                 progress=False)
    return (out / "commands.jsonl").read_text().splitlines()


json_values = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-(2**70), 2**70),
              st.floats(allow_nan=False, allow_infinity=False), st.text(max_size=6)),
    lambda inner: st.lists(inner, max_size=4), max_leaves=8)


def _mutate(line: str, how: int, data) -> str:
    try:
        item = json.loads(line)
    except ValueError:
        return line  # already mutated into something else
    if not (isinstance(item, list) and len(item) == 4 and isinstance(item[3], list)):
        return line
    if how == 0:  # another call
        item[1] = data.draw(st.sampled_from(["os", "simulation", "vehicle", "gui", "__class__"]))
        item[2] = data.draw(st.sampled_from(["system", "saveState", "remove", "setSpeed",
                                             "__init__", "setStop"]))
    elif how == 1 and item[3]:  # one argument replaced
        k = data.draw(st.integers(0, len(item[3]) - 1))
        item[3][k] = data.draw(json_values)
    elif how == 2:
        item[0] = data.draw(st.one_of(st.floats(), st.text(max_size=3), st.none()))
    elif how == 3:
        return data.draw(st.text(max_size=30))
    elif how == 4:
        return line[: data.draw(st.integers(0, len(line)))]
    elif how == 5 and item[3]:
        item[3][0] = data.draw(st.sampled_from(["ghost", "rp99", "", "rp0 "]))
    return json.dumps(item)


@settings(max_examples=EXAMPLES)
@given(data=st.data())
def test_fuzzed_logs_are_refused_with_the_line_or_are_safe(real_log, tmp_path_factory, data):
    COUNT["inputs"] += 1
    lines = list(real_log[: data.draw(st.integers(1, min(len(real_log), 60)))])
    n_mut = data.draw(st.integers(0, 3))
    for _ in range(n_mut):
        k = data.draw(st.integers(0, len(lines) - 1))
        lines[k] = _mutate(lines[k], data.draw(st.integers(0, 5)), data)
    marker = tmp_path_factory.mktemp("m") / f"pwned-{uuid.uuid4().hex[:6]}"
    if data.draw(st.booleans()):
        lines.insert(data.draw(st.integers(0, len(lines))),
                     json.dumps([0.0, "os", "system", [f"touch {marker}"]]))
    path = tmp_path_factory.mktemp("fzl") / "commands.jsonl"
    raw = ("\n".join(lines) + "\n").encode("utf-8", "surrogatepass")
    if data.draw(st.booleans()):
        raw = raw.replace(b"rp", data.draw(st.sampled_from([b"\xff", b"rp", b"\xc3"])), 1)
    path.write_bytes(raw)
    try:
        cmds = rp.read_commands(path)
    except ValueError as exc:
        assert f"{path}:" in str(exc), str(exc)
        line = int(str(exc).split(f"{path}:", 1)[1].split(":", 1)[0])
        assert 1 <= line <= raw.count(b"\n") + 1
        return
    finally:
        assert not marker.exists()
    vehicles = set()
    for c in cmds:
        assert (c.domain, c.method) in rp.ALLOWED_CALLS
        sig = rp.ALLOWED_CALLS[(c.domain, c.method)]
        assert len(c.args) == len(sig)
        if (c.domain, c.method) == ("vehicle", "add"):
            vehicles.add(c.args[0])
        elif c.domain == "vehicle":
            assert c.args[0] in vehicles
    assert [c.time for c in cmds] == sorted(c.time for c in cmds)


def test_the_replay_never_resolves_names_on_the_sumo_module():
    # only the domains of the allow-list, as attributes of the SUMO module's domain objects
    assert {d for d, _ in rp.ALLOWED_CALLS} == {"vehicle", "vehicletype", "route", "poi", "edge",
                                               "simulation", "person"}
    src = Path(rp.__file__).read_text()
    assert "getattr(getattr(tc" not in src and "getattr(tc," not in src
