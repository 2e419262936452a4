"""The craft plants: MuJoCo integrates exactly the model plant's equations, thrusters are actuators."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from formation_mj.config.craft_file import load_craft
from formation_mj.dynamics.current import Current
from formation_mj.plants.craft import CraftFleet, CraftModelPlant, CraftMujocoPlant
from helpers import random_maneuver


def _fleet(name: str, step: float, current=Current()) -> CraftFleet:
    craft = load_craft(name)
    return CraftFleet(("a", "b"), (craft, craft), np.array([[0.0, 0.0, 0.3], [3.0, 1.0, -1.0]]),
                      np.array([[0.2, 0.0, 0.0], [0.0, 0.05, 0.1]]), step, current)


def _maneuver(plant, seconds: float) -> None:
    """Commands that change every second: turns both ways, astern."""
    random_maneuver(plant, seconds, 11)


def _compare(name: str, seconds: float, step: float) -> float:
    fleet = _fleet(name, step, Current((0.05, -0.03), ((0.0, 0.01), (0.0, 0.0))))
    model, sim = CraftModelPlant(fleet), CraftMujocoPlant(fleet)
    _maneuver(model, seconds)
    _maneuver(sim, seconds)
    qa, qb = model.state()[0], sim.state()[0]
    assert np.abs(qa[:, :2]).max() > 2.0  # it went somewhere
    np.testing.assert_allclose(model.shaft_speeds(), sim.shaft_speeds(), rtol=0, atol=1e-9)
    return float(np.abs(qa - qb).max())


@pytest.mark.parametrize("name", ["otter", "cybership2"])
def test_mujoco_integrates_the_model_plant_equations(name):
    assert _compare(name, 10.0, 0.02) <= 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("name", ["otter", "cybership2"])
def test_mujoco_agrees_with_the_model_plant_over_a_100_s_maneuver(name):
    assert _compare(name, 100.0, 0.02) <= 1e-9


def test_thrusters_are_mujoco_actuators_with_shaft_dynamics():
    fleet = _fleet("otter", 0.02)
    plant = CraftMujocoPlant(fleet)
    m = plant.model
    ids = plant.index["actuator"]
    assert [m.actuator(i).name for i in ids] == ["a/thruster_port", "a/thruster_starboard", "b/thruster_port",
                                                  "b/thruster_starboard"]
    assert np.all(m.actuator_dyntype[ids] == mujoco.mjtDyn.mjDYN_FILTER)
    np.testing.assert_allclose(m.actuator_dynprm[ids, 0], 0.1)
    np.testing.assert_allclose(m.actuator_ctrlrange[ids], [[-101.736666, 103.930864]] * 4)
    with plant:
        plant.set_commands(np.array([50.0, 500.0, -500.0, 0.0]))  # beyond the limits: held at them
        plant.advance_commands(0.1)
        np.testing.assert_allclose(plant.data.ctrl[ids], [50.0, 103.930864, -101.736666, 0.0])
        # one shaft time constant: 1 - 1/e of the way (RK4 of the filter, to 1e-6)
        np.testing.assert_allclose(plant.data.act[plant.index["act"]],
                                   np.array([50.0, 103.930864, -101.736666, 0.0]) * (1 - np.exp(-1.0)), rtol=1e-5)


def test_equal_thrust_keeps_a_straight_course():
    """Equal commands either side: the moment is exactly zero, so a directionally unstable hull
    stays on course instead of turning on round-off."""
    craft = load_craft("otter")
    fleet = CraftFleet(("a",), (craft,), np.zeros((1, 3)), np.zeros((1, 3)), 0.1)
    with CraftModelPlant(fleet) as plant:
        plant.set_commands(craft.command_fractions([1.0, 1.0]))
        plant.advance_commands(60.0)
        q, v = plant.state()
    assert q[0, 1] == 0.0 and q[0, 2] == 0.0 and v[0, 0] == pytest.approx(3.0864, abs=1e-3)


@pytest.mark.parametrize("name", ["otter", "cybership2"])
def test_the_native_engine_computes_the_same_craft_forces(name):
    """fleet.c's crafts against the Python callback: a current with a gradient and disturbances
    of every kind (constant, sinusoid, random, gust), 20 s of changing commands."""
    from formation_mj.dynamics.disturbances import DisturbanceField, DisturbanceSpec

    names = ("a", "b")
    field = DisturbanceField(names, (DisturbanceSpec("a", "x", "constant", 0.02),
                                     DisturbanceSpec("b", "y", "sinusoid", 0.03, frequency_hz=0.2),
                                     DisturbanceSpec("a", "yaw", "random", 0.01, frequency_hz=0.5),
                                     DisturbanceSpec("b", "x", "gust", 0.05, start=3.0, duration=2.0)), seed=4)
    craft = load_craft(name)
    fleet = CraftFleet(names, (craft, craft), np.array([[0.0, 0.0, 0.3], [3.0, 1.0, -1.0]]),
                       np.array([[0.2, 0.0, 0.0], [0.0, 0.05, 0.1]]), 0.02,
                       Current((0.05, -0.03), ((0.0, 0.01), (0.0, 0.0))), field)
    python, native = CraftMujocoPlant(fleet, engine="python"), CraftMujocoPlant(fleet, engine="native")
    assert (python.engine, native.engine) == ("python", "native")
    _maneuver(python, 20.0)
    _maneuver(native, 20.0)
    assert np.abs(python.state()[0] - native.state()[0]).max() <= 1e-9
    np.testing.assert_allclose(python.shaft_speeds(), native.shaft_speeds(), rtol=0, atol=1e-9)


@pytest.mark.parametrize("engine", ["native", "python"])
def test_mujocos_rollout_drives_the_thrusters_through_ctrl(engine):
    """mujoco.rollout with the plant's own MjData (its callback registered) and a ctrl sequence of
    shaft commands gives exactly the plant's trajectory, shaft speeds (act) included."""
    from mujoco import rollout

    craft = load_craft("otter")
    fleet = CraftFleet(("a",), (craft,), np.zeros((1, 3)), np.array([[0.5, 0.0, 0.0]]), 0.02)
    plant = CraftMujocoPlant(fleet, engine=engine)
    full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    with plant:
        m, d = plant.model, plant.data
        start = np.empty(mujoco.mj_stateSize(m, full))
        mujoco.mj_getState(m, d, start, full)
        commands = craft.command_fractions([0.8, 0.4])
        states, _ = rollout.rollout(m, d, start, np.tile(commands, (250, 1)))
        mujoco.mj_setState(m, d, start, full)
        plant.set_commands(commands)
        plant.advance_commands(5.0)
        q = plant.state()[0][0]
        qpos = states[0, -1, 1:1 + m.nq]
        act = states[0, -1, 1 + m.nq + m.nv:1 + m.nq + m.nv + m.na]
    np.testing.assert_array_equal(qpos[plant.index["qpos"][0]], q)
    np.testing.assert_array_equal(act, plant.shaft_speeds())
    assert abs(q[2]) > 0.5  # it turned
