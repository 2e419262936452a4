"""Every scene key sets its own dataclass field, by name (issue 18).

For every key of every table of ``formation_mj.config.scene`` (``KEYS`` and
``PLANT_SCALE_KEYS``), the shipped scene ``scenes/paper_triangle.toml`` (with the sections it
lacks added) is parsed with that key alone changed to another valid value (and what keeps
the scene valid, where one key alone cannot): the field the case names, written here and not
read from the table, holds the new value in the field's unit, and no other field of that
object changed. A key of a table without a case here fails, so a new key needs one.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
from collections.abc import Callable
from typing import Any

import pytest

from formation_mj.config.scene import KEYS, PLANT_SCALE_KEYS, Scene, gains_scene_keys, parse_scene, set_key
from formation_mj.control.controller import Gains

from helpers import PAPER_SCENE, ROOT

FILE = str(PAPER_SCENE)
TABLES = {**{cls.__name__: keys for cls, keys in KEYS.items()}, "plant_scale": PLANT_SCALE_KEYS}


def _link(follower: str, neighbour: str, weight: float, offset: list[float]) -> dict:
    return {"follower": follower, "neighbour": neighbour, "weight": weight, "offset_m": offset}


def _base() -> dict:
    """The paper scene, plus what some keys need: a fourth vessel on a link of its own (a
    bridge, whose offset is free), a disturbance, and an oscillating current's period."""
    with open(PAPER_SCENE, "rb") as f:
        data = tomllib.load(f)
    data["vessels"].append({"name": "vessel3", "type": "linear", "position_m": [-1.0, -3.0], "heading_deg": 0.0})
    data["links"].append(_link("vessel3", "vessel0", 1.0, [0.0, -2.0]))  # links[3]
    data["disturbances"] = [{"vessel": "vessel2", "axis": "x", "kind": "sinusoid", "bound": 0.05,
                             "frequency_hz": 0.2, "phase_deg": 30.0, "start_s": 1.0, "duration_s": 2.0}]
    data["current"] = {"period_s": 20.0}
    return data


def _shapes(data: dict) -> None:
    """Two scheduled shapes: the links' offsets come from the first one's slots."""
    data["formation"] = {"shapes": [
        {"slots_m": {"vessel1": [-1.0, -1.0], "vessel2": [1.0, -1.0], "vessel3": [0.0, -2.0]}},
        {"name": "line", "start_s": 50.0,
         "slots_m": {"vessel1": [0.0, 1.0], "vessel2": [0.0, -1.0], "vessel3": [0.0, 2.0]}},
    ]}
    for link in data["links"]:
        del link["offset_m"]


def _rename(data: dict) -> None:
    """vessel1 is boat1 wherever a link names it."""
    for link in data["links"]:
        for role in ("follower", "neighbour"):
            link[role] = "boat1" if link[role] == "vessel1" else link[role]


def _led_by_vessel1(data: dict) -> None:
    """Links of the same slots with vessel1 leading."""
    data["links"] = [_link("vessel0", "vessel1", 1.0, [1.0, 1.0]), _link("vessel2", "vessel1", 1.0, [2.0, 0.0]),
                     _link("vessel3", "vessel1", 1.0, [1.0, -1.0])]


def _zero_weight_link(data: dict) -> None:
    """links[3] is a zero-weight vessel2 <- vessel3 (its follower can move); vessel3 listens to vessel0."""
    data["links"][3:] = [_link("vessel2", "vessel3", 0.0, [1.0, 1.0]), _link("vessel3", "vessel0", 1.0, [0.0, -2.0])]


def _set(key: str, value: Any) -> Callable[[dict], None]:
    return lambda data: set_key(data, key, value, FILE)


# Table -> (where its keys are in the scene, the object they set).
WHERE: dict[str, tuple[str, Callable[[Scene], Any]]] = {
    "Scene": ("", lambda s: s),
    "Simulation": ("simulation", lambda s: s.simulation),
    "Gains": ("controller", lambda s: s.gains),
    "ReferenceOptions": ("reference", lambda s: s.reference),
    "VesselType": ("vessel_types.nonlinear", lambda s: s.vessels[2].type),
    "Inertia": ("vessel_types.nonlinear", lambda s: s.vessels[2].type.model.inertia),
    "LinearDamping": ("vessel_types.linear", lambda s: s.vessels[1].type.model.damping),
    "PowerDamping": ("vessel_types.nonlinear", lambda s: s.vessels[2].type.model.damping),
    "VesselSpec": ("vessels[1]", lambda s: s.vessels[1]),
    "plant_scale": ("vessels[1].plant_scale", lambda s: {**_fields(s.vessels[1].plant_model.inertia),
                                                         **_fields(s.vessels[1].plant_model.damping)}),
    "LeaderSpec": ("leader", lambda s: s.leader),
    "LeaderSchedule": ("leader", lambda s: s.leader.schedule),
    "Segment": ("leader.segments[1]", lambda s: s.leader.schedule.segments[1]),
    "Formation": ("formation", lambda s: s.formation),
    "Shape": ("formation.shapes[1]", lambda s: s.formation.shapes[1]),
    "Link": ("links[3]", lambda s: s.topology.links[3]),
    "DisturbanceSpec": ("disturbances[0]", lambda s: s.disturbances[0]),
    "MujocoSettings": ("mujoco", lambda s: s.mujoco),
    "NetworkFaults": ("network", lambda s: s.network),
    "Current": ("current", lambda s: s.current),
}


@dataclasses.dataclass(frozen=True)
class Case:
    """Another valid value of one key, and the field it must set (written here, not read from
    the table under test). A ``(field, value)`` pair in CASES stands for ``Case(field, value)``."""

    field: str  # the field the key sets
    value: Any  # the key's new value in the scene
    expected: Any = None  # the field's new value, or a function of the unchanged scene; None: the value
    base: Callable[[dict], None] | None = None  # what both scenes need
    edit: Callable[[dict], None] | None = None  # what else the changed scene needs to stay valid
    also: tuple[str, ...] = ()  # fields of the object that follow from this one


def _scaled(name: str, part: str) -> Case:
    """plant_scale.NAME = 1.1: the simulated model's field NAME is 1.1 times the nominal one."""
    return Case(name, 1.1, lambda s: getattr(getattr(s.vessels[1].model, part), name) * 1.1)


def _same_names(*pairs: tuple[str, Any]) -> dict[str, tuple[str, Any]]:
    """Cases of keys named as their fields."""
    return {name: (name, value) for name, value in pairs}


CASES: dict[str, dict[str, Any]] = {
    "Scene": _same_names(("name", "renamed"), ("description", "another")),
    "Simulation": {
        "duration_s": ("duration", 50.0), "physics_step_s": ("physics_step", 0.005),
        "control_period_s": ("control_period", 0.02), **_same_names(("integrator", "adaptive"), ("rtol", 1e-8),
                                                                     ("atol", 1e-9), ("seed", 7), ("engine", "python")),
        "settle_threshold_m": ("settle_threshold", 0.1), "safety_distance_m": ("safety_distance", 0.5),
    },
    "Gains": {
        **_same_names(("lambda1", 1.1), ("lambda2", 1.2), ("lambda3", 1.3), ("k1", 3.5), ("k2", 1.5), ("k3", 0.5),
                      ("yaw_law", "bounded"), ("epsilon", 0.01), ("psi_ratio_bound", 0.6), ("yaw_gain_bound", 40.0),
                      ("sway_gain", 1.5), ("slope_scale", 0.06), ("target_bound", 1.5)),
        "target_filter_s": ("target_filter", 0.4),
    },
    "ReferenceOptions": {"low_speed": ("low_speed", "regularized"), "speed_scale_m_s": ("speed_scale", 0.04),
                         "initial_heading": ("initial_heading", "own"), "max_yaw_rate_rad_s": ("max_yaw_rate", 0.8)},
    "VesselType": {"mjcf": Case("mjcf", "../models/paper_linear_vessel.xml", ROOT / "models/paper_linear_vessel.xml"),
                   "surge_force_limit_n": ("surge_force_limit", 5.0), "yaw_moment_limit_nm": ("yaw_moment_limit", 1.0)},
    "Inertia": _same_names(("m11", 1.4), ("m22", 3.9), ("m33", 0.95)),
    "LinearDamping": _same_names(("d11", 3.5), ("d22", 13.0), ("d33", 0.9)),
    "PowerDamping": _same_names(("d11", 5.3), ("d22", 14.2), ("d33", 2.3), ("alpha11", 1.6), ("alpha22", 1.8),
                                ("alpha33", 1.7)),
    "VesselSpec": {"name": Case("name", "boat1", edit=_rename),
                   "type": Case("type", "nonlinear", lambda s: s.vessels[2].type, also=("plant_model",)),
                   "position_m": ("position", [-1.4, -0.9]), "heading_deg": Case("heading", 10.0, math.radians(10.0)),
                   "velocity": ("velocity", [0.1, 0.0, 0.0])},
    "plant_scale": {**{k: _scaled(k, "inertia") for k in ("m11", "m22", "m33")},
                    **{k: _scaled(k, "damping") for k in ("d11", "d22", "d33")}},
    "LeaderSpec": {"vessel": Case("vessel", "vessel1", edit=_led_by_vessel1),
                   "autopilot_gain_per_s": ("autopilot_gain", 3.0)},
    "LeaderSchedule": {"transition_s": ("transition", 5.0)},
    "Segment": {"duration_s": ("duration", 30.0), "surge_speed_m_s": ("surge_speed", 0.25),
                "yaw_rate_deg_s": Case("yaw_rate", -5.0, math.radians(-5.0))},
    "Formation": {"frame": ("frame", "leader"), "transition_s": ("transition", 5.0)},
    "Shape": {"start_s": Case("start", 60.0, base=_shapes), "name": Case("name", "abreast", base=_shapes)},
    "Link": {"follower": Case("follower", "vessel1", base=_zero_weight_link,
                              edit=_set("links[3].offset_m", [-1.0, 1.0]), also=("offset",)),
             "neighbour": ("neighbour", "vessel1"), "offset_m": ("offset", [0.5, -2.0]),
             "weight": Case("weight", 0.6,  # vessel3's other neighbour takes the rest
                            edit=lambda d: d["links"].append(_link("vessel3", "vessel1", 0.4, [1.0, -1.0])))},
    "DisturbanceSpec": {**_same_names(("vessel", "vessel1"), ("axis", "y"), ("kind", "random"), ("bound", 0.07),
                                      ("frequency_hz", 0.3)),
                        "phase_deg": Case("phase", 45.0, math.radians(45.0)), "start_s": ("start", 2.0),
                        "duration_s": ("duration", 3.0)},
    "MujocoSettings": {"collisions": ("collisions", True), "fluid_density_kg_m3": ("fluid_density", 1025.0),
                       "calibration_speeds": ("calibration_speeds", [1.0, 0.3, 1.2])},
    "NetworkFaults": {"position_noise_m": ("position_noise", 0.01), "velocity_noise_m_s": ("velocity_noise", 0.02),
                      "delay_steps": ("delay_steps", 2), "loss_probability": ("loss_probability", 0.1)},
    "Current": {"velocity_m_s": ("velocity", [0.1, -0.05]),
                "gradient_per_s": Case("gradient", [0.01, 0.02, 0.03, 0.04], ((0.01, 0.02), (0.03, 0.04))),
                "amplitude_m_s": ("amplitude", [0.05, 0.02]), "period_s": ("period", 30.0)},
}


def _fields(obj: Any) -> dict[str, Any]:
    """The compared fields of a dataclass (a dict stands for itself)."""
    if isinstance(obj, dict):
        return obj
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj) if f.compare}


ALL = [(table, key) for table, keys in TABLES.items() for key in keys]


@pytest.mark.parametrize(("table", "key"), ALL, ids=[f"{t}.{k}" for t, k in ALL])
def test_one_key_sets_its_field(table, key):
    if table not in WHERE or key not in CASES.get(table, {}):
        pytest.fail(f"scene key {table}.{key} is not covered: give it a case in CASES (and WHERE)")
    path, get = WHERE[table]
    case = CASES[table][key]
    case = case if isinstance(case, Case) else Case(*case)
    field = case.field
    data = _base()
    if case.base:
        case.base(data)
    before = parse_scene(copy.deepcopy(data), FILE)
    set_key(data, f"{path}.{key}" if path else key, case.value, FILE)
    if case.edit:
        case.edit(data)
    after = parse_scene(data, FILE)
    expected = case.expected(before) if callable(case.expected) else case.expected
    if expected is None:
        expected = tuple(case.value) if isinstance(case.value, list) else case.value
    old, new = _fields(get(before)), _fields(get(after))
    assert old[field] != expected, f"the case of {table}.{key} must change {field}"
    assert new[field] == expected, f"{table}.{key} = {case.value!r} did not set {field}"
    changed = {name for name in old if old[name] != new[name]} - {field}
    assert changed == set(case.also), f"{table}.{key} also changed {sorted(changed)}"


def test_every_case_is_a_key():
    """No case outlives its key (the coverage itself is checked key by key above)."""
    assert set(CASES) == set(TABLES)
    for table, keys in TABLES.items():
        assert set(CASES[table]) == set(keys), table


def test_gains_scene_keys_round_trip():
    """Gains written as scene keys (``gains_scene_keys``) parse back to the same gains."""
    gains = Gains(lambda1=1.7, lambda2=2.3, lambda3=2.9, k1=3.1, k2=0.8, k3=1.3, yaw_law="bounded", epsilon=0.01,
                  psi_ratio_bound=0.4, yaw_gain_bound=30.0, sway_gain=0.9, slope_scale=0.07, target_bound=1.2,
                  target_filter=0.25)
    keys = gains_scene_keys(gains)
    assert set(keys) == set(KEYS[Gains]) and keys["target_filter_s"] == 0.25
    data = _base()
    data["controller"] = keys
    assert parse_scene(data, FILE).gains == gains
