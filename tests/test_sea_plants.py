"""The sea and wind in the plants and scenes (issue 23): MuJoCo integrates the model plant's
equations with the environment's loads, the loads are pure functions of the seed, a run
records them, and bad [sea] and [wind] tables give one-line errors."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from formation_mj import load_scene, run
from formation_mj.config.craft_file import load_craft
from formation_mj.dynamics.current import Current
from formation_mj.environment.field import EnvironmentField
from formation_mj.environment.spectra import WaveSpectrum
from formation_mj.environment.waves import Sea
from formation_mj.environment.wind import Wind
from formation_mj.errors import ParameterError, SceneError
from formation_mj.plants.craft import CraftFleet, CraftModelPlant, CraftMujocoPlant
from helpers import random_maneuver

ROOT = Path(__file__).resolve().parents[1]


def _environment(crafts, scale: float, seed: int = 3) -> EnvironmentField:
    spectrum = WaveSpectrum("jonswap", hs=1.875, tp=6.85, gamma=3.3).froude_scaled(scale)
    sea = Sea(spectrum, from_direction=math.radians(40.0), spreading=4.0, components=60, froude_scale=scale)
    return EnvironmentField(crafts, sea, Wind(9.0, math.radians(300.0), froude_scale=scale), seed)


def _fleet(name: str, environment: bool = True) -> CraftFleet:
    craft = load_craft(name)
    scale = 70.0 if name == "cybership2" else 1.0
    crafts = (craft, craft)
    return CraftFleet(("a", "b"), crafts, np.array([[0.0, 0.0, 0.3], [3.0, 1.0, -1.0]]),
                      np.array([[0.2, 0.0, 0.0], [0.0, 0.05, 0.1]]), 0.02, Current((0.05, -0.03)),
                      environment=_environment(crafts, scale) if environment else None)


def _maneuver(plant, seconds: float) -> np.ndarray:
    return random_maneuver(plant, seconds, 5)


@pytest.mark.parametrize("engine", ["python", "native"])
@pytest.mark.parametrize("name", ["otter", "cybership2"])
def test_mujoco_integrates_the_model_plant_in_a_sea_with_wind(name, engine):
    """MuJoCo with the sea and wind in its callback, in Python or in fleet.c, against numpy."""
    fleet = _fleet(name)
    model = _maneuver(CraftModelPlant(fleet), 10.0)
    mujoco_plant = CraftMujocoPlant(fleet, engine=engine)
    assert mujoco_plant.engine == engine
    sim = _maneuver(mujoco_plant, 10.0)
    calm = _maneuver(CraftModelPlant(_fleet(name, environment=False)), 10.0)
    assert np.abs(model - calm).max() > 0.05  # the sea and wind moved the hulls
    assert np.abs(model - sim).max() <= 1e-9


def test_fleet_c_applies_each_load_as_python_does():
    """The native callback's generalized force against the Python callback's, load by load
    (waves only, wind only, both), at random states of a mixed fleet."""
    otter, cs2 = load_craft("otter"), load_craft("cybership2")
    crafts = (otter, cs2, otter)
    rng = np.random.default_rng(9)
    q0, v0 = rng.normal(size=(3, 3)) * 4, rng.normal(size=(3, 3)) * 0.5
    full = _environment(crafts, 1.0)
    shafts = rng.uniform(-50, 50, 2 + 3 + 2)
    for sea, wind in ((full.sea, None), (None, full.wind), (full.sea, full.wind)):
        env = EnvironmentField(crafts, sea, wind, 3)
        fleet = CraftFleet(("a", "b", "c"), crafts, q0, v0, 0.02, environment=env)
        forces = []
        for engine in ("python", "native"):
            plant = CraftMujocoPlant(fleet, engine=engine)
            with plant:
                plant.data.time = 7.3
                plant.data.act[plant.index["act"]] = shafts
                mujoco.mj_forward(plant.model, plant.data)
                forces.append(plant.data.qfrc_passive.copy())
        assert np.allclose(forces[0], forces[1], rtol=1e-12, atol=1e-9), (sea is not None, wind is not None)


def test_the_loads_are_a_pure_function_of_seed_time_and_state():
    crafts = (load_craft("otter"),) * 3
    rng = np.random.default_rng(0)
    q, nu = rng.normal(size=(3, 3)) * 5, rng.normal(size=(3, 3))
    a, b, c = _environment(crafts, 1.0), _environment(crafts, 1.0), _environment(crafts, 1.0, seed=4)
    for t in (0.0, 13.37):
        la, lb, lc = a.loads(t, q, nu), b.loads(t, q, nu), c.loads(t, q, nu)
        assert all(np.array_equal(la[k], lb[k]) for k in la)
        assert not np.allclose(la["waves"], lc["waves"])
        assert np.array_equal(a.total(t, q, nu), la["waves"] + la["drift"] + la["wind"])


def test_a_craft_without_an_environment_table_is_refused_in_a_sea(tmp_path):
    text = (ROOT / "models" / "otter.toml").read_text()
    text = text[:text.index("[environment]")] + text[text.index("# Two fixed stern propellers"):]
    text = text.replace('name = "otter"', 'name = "bare"').replace('mjcf = "otter.xml"',
                                                                 f'mjcf = "{ROOT / "models" / "otter.xml"}"')
    bare = tmp_path / "bare.toml"
    bare.write_text(text, encoding="utf-8")
    craft = load_craft(bare)
    assert craft.exposure is None
    with pytest.raises(ParameterError, match=r"craft 'bare' has no \[environment\] table"):
        _environment((craft,), 1.0)


@pytest.fixture(scope="module")
def sea_run():
    scene = load_scene(ROOT / "scenes" / "otter_wedge_sea4.toml", ("simulation.duration_s=6",))
    return scene, run(scene, "model")


def test_a_run_records_the_environment_by_kind(sea_run):
    scene, result = sea_run
    extras = result.trajectory.extras
    n = len(scene.vessels)
    k = len(result.trajectory.time)
    assert extras["wave_elevation"].shape == (k, n) and extras["wind_speed"].shape == (k, n)
    for kind in ("waves", "drift", "wind"):
        assert extras[f"{kind}_force"].shape == (k, n, 3)
    assert 0.1 < np.abs(extras["wave_elevation"]).max() < 3.0
    assert np.abs(extras["waves_force"]).max() > 10.0
    assert np.all(extras["wind_speed"][1:] > 3.0)
    sea = result.environment["sea"]
    assert sea["hs_m"] == pytest.approx(1.875) and sea["tp_s"] == pytest.approx(6.846, abs=1e-3)
    # fully developed: U_19.5 = sqrt(9.81 x 1.875 / 0.21) = 9.359 m/s, times (10 / 19.5)^(1/7) = 0.9089
    assert result.environment["wind"]["full_scale_speed_m_s"] == pytest.approx(9.359 * 0.9089, rel=1e-3)


def test_froude_scaled_sea_in_a_scene_summary(tmp_path):
    text = (ROOT / "scenes" / "cybership2_wedge.toml").read_text()
    path = tmp_path / "cs2_sea.toml"
    path.write_text(text.replace("[vessel_types.", "[sea]\nsea_state = 4\nfroude_scale = 70.0\n\n"
                                 "[wind]\nspeed_m_s = 9.0\n\n[vessel_types.", 1))
    scene = load_scene(path, ("simulation.duration_s=1",))
    assert scene.sea is not None and scene.wind is not None
    assert scene.sea.spectrum.hs == pytest.approx(1.875 / 70) and scene.wind.froude_scale == 70.0
    summary = run(scene, "model").environment
    assert summary["sea"]["full_scale_hs_m"] == pytest.approx(1.875)
    assert summary["sea"]["hs_m"] == pytest.approx(1.875 / 70)
    assert summary["wind"]["speed_m_s"] == pytest.approx(9.0 / math.sqrt(70))


@pytest.mark.parametrize("setting,message", [
    ("sea.sea_state=12", "sea.sea_state: must be a WMO sea-state code 0-9"),
    ("sea.gamma=0.5", "sea.gamma: must be in [1, 10]"),
    ("sea.spectrum='bretschneider'", "sea.spectrum: must be one of jonswap, pierson-moskowitz, table"),
    ("sea.components=0", "sea.components: must be an integer in [1, 10000]"),
    ("sea.froude_scale=-2", "sea.froude_scale: must be in [1, 1000]"),
    ("sea.froude_scale=0.5", "sea.froude_scale: must be in [1, 1000]"),
    ("sea.spectrum='pierson-moskowitz'", "sea.gamma: applies to a JONSWAP spectrum only"),
    ("sea.table_frequency_hz=[0.1, 0.2]", "sea.table_frequency_hz: unknown key"),
    ("sea.from_deg='north'", "sea.from_deg: expected a number"),
    ("sea.hs_m=2.0", "sea.hs_m: give sea_state or hs_m and tp_s, not both"),
    ("sea.spreading_s=-1", "sea.spreading_s: must be in [0, 100]"),
    ("sea.colour='blue'", "sea.colour: unknown key"),
    ("wind.speed_m_s=3", "wind.speed_m_s: give speed_m_s or fully_developed, not both"),
    ("wind.fully_developed=false", "wind.speed_m_s: required key is missing"),
    ("wind.gusts='harris'", "wind.gusts: must be one of norsok, none"),
    ("wind.froude_scale=10", "wind.froude_scale: differs from sea.froude_scale (1)"),
])
def test_bad_sea_and_wind_keys_are_named(setting, message):
    with pytest.raises(SceneError) as error:
        load_scene(ROOT / "scenes" / "otter_wedge_sea4.toml", (setting,))
    assert message in str(error.value) and "\n" not in str(error.value)


def test_sea_state_zero_is_calm():
    scene = load_scene(ROOT / "scenes" / "otter_wedge_sea4.toml", ("sea.sea_state=0",))
    assert scene.sea is None and scene.wind is not None and scene.wind.speed == 0.0


def test_a_run_folder_of_a_sea_has_its_figure_and_its_loads(sea_run, tmp_path):
    from formation_mj import write_run
    from formation_mj.simulation import Trajectory

    _, result = sea_run
    summary = write_run(result, tmp_path / "run", command=["test"])
    assert (tmp_path / "run" / "environment.png").stat().st_size > 10_000
    assert summary["environment"]["sea"]["components"] == 100
    follower = summary["followers"]["otter1"]
    assert follower["rms_error_second_half_m"] > 0 and follower["p95_error_second_half_m"] >= follower[
        "rms_error_second_half_m"] * 0.5
    assert follower["thruster_activity_rad_s2"] > 0
    with np.load(tmp_path / "run" / "trajectory.npz") as arrays:
        again = Trajectory.from_arrays(arrays)
    assert np.array_equal(again.extras["waves_force"], result.trajectory.extras["waves_force"])


def test_threads_split_a_large_fleets_sea_without_changing_a_bit(monkeypatch):
    """100 crafts x 259 wave components (four chunks of 64 and 3 more: no multiple of the
    vector width): fleet.c spreads the loads over threads; one thread, two and three give the
    same generalized forces bit for bit, and Python's to round-off."""
    otter = load_craft("otter")
    n = 100
    crafts = (otter,) * n
    rng = np.random.default_rng(2)
    poses = np.c_[rng.uniform(-50, 50, (n, 2)), rng.uniform(-3, 3, n)]
    velocities = rng.normal(0, 0.5, (n, 3))
    spectrum = WaveSpectrum("jonswap", hs=1.875, tp=6.85)
    env = EnvironmentField(crafts, Sea(spectrum, spreading=10.0, components=259), Wind(8.5, 0.3), 1)
    fleet = CraftFleet(tuple(f"o{i}" for i in range(n)), crafts, poses, velocities, 0.02, environment=env)
    forces = {}
    for engine, threads in (("native", "1"), ("native", "2"), ("native", "3"), ("python", "1")):
        monkeypatch.setenv("OMP_NUM_THREADS", threads)
        plant = CraftMujocoPlant(fleet, engine=engine)
        with plant:
            plant.data.time = 4.2
            mujoco.mj_forward(plant.model, plant.data)
            forces[engine, threads] = plant.data.qfrc_passive.copy()
    assert np.array_equal(forces["native", "1"], forces["native", "2"])
    assert np.array_equal(forces["native", "1"], forces["native", "3"])
    assert np.allclose(forces["native", "1"], forces["python", "1"], rtol=1e-11, atol=1e-9)


def test_validate_compares_a_craft_scene_on_the_plants_that_apply(tmp_path):
    """`formation-mj validate` of a craft scene in a sea: the model and MuJoCo plants, agreeing
    to round-off (mujoco-fluid has no craft model), exit 0."""
    import json

    out = tmp_path / "val"
    result = subprocess.run([sys.executable, "-m", "formation_mj", "validate", str(ROOT / "scenes" / "otter_wedge_sea4.toml"),
                             "--set", "simulation.duration_s=3", "--out", str(out), "--quiet"],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    report = json.loads((out / "validation.json").read_text())
    assert [(p["a"], p["b"]) for p in report["pairs"]] == [("mujoco", "model")]
    assert report["pairs"][0]["max_position_deviation_m"] <= 1e-9
