"""fleet.h, the one declaration of what C and Python share, as Python reads it (no compiler needed)."""

import dataclasses

from formation_mj.control.controller import YAW_LAWS, Gains
from formation_mj.control.reference import LOW_SPEED
from formation_mj.native import header, structs
from formation_mj.simulation import NativeStatus


def test_nested_lists_expand_in_place():
    loop = [name for _, name in header.fields("FM_LOOP_FIELDS")]
    gains = [name for _, name in header.fields("FM_GAIN_FIELDS")]
    start = loop.index("lambda1")
    assert loop[start:start + len(gains)] == gains
    assert loop[:3] == ["n", "leader", "nominal"] and loop[-4:] == ["physics_steps", "contact_steps", "contact_onsets", "touching"]
    assert ("COEFFS", "nominal") in header.fields("FM_LOOP_FIELDS")


def test_every_gain_c_reads_is_a_field_of_gains():
    assert set(structs.GAIN_FIELDS) <= {f.name for f in dataclasses.fields(Gains)}
    assert "yaw_law" not in structs.GAIN_FIELDS  # a code, passed as FM_YAW_LAWS


def test_codes_name_what_python_names():
    # the statuses closed_loop.ClosedLoop._run_native handles, by name
    assert set(NativeStatus.__members__) == {"OK", "WARNING", "NONFINITE", "BAD_INPUT", "YAW_SINGULAR", "SPEED_SINGULAR"}
    assert NativeStatus.OK == 0 and NativeStatus.SPEED_SINGULAR == 5
    assert set(structs.YAW_LAW_CODES) == set(YAW_LAWS) and set(structs.LOW_SPEED_CODES) == set(LOW_SPEED)
    assert sorted(structs.YAW_LAW_CODES.values()) == list(range(len(YAW_LAWS)))

