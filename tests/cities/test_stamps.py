"""The one stamp scheme of the recipes (cities.common.current_stamp) and the builtin on it."""

from __future__ import annotations

from sumo_ridepool.builtin import _reusable, _write_report
from sumo_ridepool.cities.common import current_stamp, hash_inputs, stamp_file, write_json


def test_current_stamp_reuses_only_a_matching_report(tmp_path):
    target = tmp_path / "x.net.xml"
    key = hash_inputs([], {"grid": 5})
    assert current_stamp(stamp_file(target), key, target) is None  # nothing built yet
    target.write_text("net")
    assert current_stamp(stamp_file(target), key, target) is None  # no report
    write_json(stamp_file(target), {"inputs_hash": key, "nodes": 25})
    assert current_stamp(stamp_file(target), key, target) == {"inputs_hash": key, "nodes": 25}
    assert current_stamp(stamp_file(target), key, target, force=True) is None
    assert current_stamp(stamp_file(target), hash_inputs([], {"grid": 6}), target) is None
    stamp_file(target).write_text("{not json")
    assert current_stamp(stamp_file(target), key, target) is None  # unreadable: rebuild
    target.unlink()
    write_json(stamp_file(target), {"inputs_hash": key})
    assert current_stamp(stamp_file(target), key, target) is None  # target gone


def test_builtin_files_follow_the_same_scheme(tmp_path):
    own = tmp_path / "mine.requests.csv"
    own.write_text("id\n")
    assert _reusable(own, {"n": 1}) and _reusable(own, {"n": 1}, force=True)  # the user's file
    built = tmp_path / "default.requests.csv"
    built.write_text("id\n")
    _write_report(built, {"n": 1})
    assert stamp_file(built).is_file()
    assert _reusable(built, {"n": 1})
    assert not _reusable(built, {"n": 2}) and not _reusable(built, {"n": 1}, force=True)
    legacy = tmp_path / "old.net.xml"  # stamped by an earlier version: ours, rebuilt once
    legacy.write_text("net")
    legacy.with_name(legacy.name + ".stamp.json").write_text("{}")
    assert not _reusable(legacy, {"n": 1})
    _write_report(legacy, {"n": 1})
    assert _reusable(legacy, {"n": 1}) and not legacy.with_name("old.net.xml.stamp.json").exists()
