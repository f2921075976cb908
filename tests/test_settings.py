"""Typed settings: one frozen class per closed section of config.SCHEMA, built once."""

from __future__ import annotations

import dataclasses

import pytest

from sumo_ridepool.config import OPEN_SECTIONS, SCHEMA
from sumo_ridepool.settings import SECTIONS, Settings


def test_every_section_is_one_class_and_the_schema_table_is_generated_from_it():
    assert set(SECTIONS) == set(SCHEMA)
    for name, cls in SECTIONS.items():
        if name in OPEN_SECTIONS:
            continue
        assert {f.name for f in dataclasses.fields(cls)} == set(SCHEMA[name]), name
        for f in dataclasses.fields(cls):
            assert SCHEMA[name][f.name][3] == f.metadata["help"]


def test_from_scenario_settings_is_typed_and_frozen(tiny):
    scn = tiny("constraints.delta_s=45", "fleet.capacity=2", "dispatcher.name=rtv",
               "dispatcher.max_trip_size=2", 'sumo.extra_args=["--threads", "1"]')
    st = Settings.from_mapping(scn.settings)
    assert st.constraints.delta_s == 45.0 and isinstance(st.constraints.delta_s, float)
    assert st.fleet.capacity == 2 and st.scenario.seed == scn.settings["scenario"]["seed"]
    assert st.dispatcher.name == "rtv" and st.dispatcher.params["max_trip_size"] == 2
    assert st.sumo.extra_args == ("--threads", "1") and st.technique == "none"
    assert st.costs.p_ko == scn.settings["costs"]["p_ko"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        st.constraints.delta_s = 1.0
    with pytest.raises(TypeError):
        st.dispatcher.params["max_trip_size"] = 3  # read-only mapping
    scn.settings["constraints"]["delta_s"] = 10  # a later edit of the dict is not seen
    assert st.constraints.delta_s == 45.0
