"""The sea and wind on the paper's hulls (issue 23): a hull type's [environment] table, the
loads entering (1b) as delta = tau_env / (m11, m22, m33), the same in the numpy plant, MuJoCo's
Python callback, fleet.c and the compiled loop, and one-line errors for what is missing."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from formation_mj import load_scene, run
from formation_mj.config.specs import plant_spec
from formation_mj.errors import SceneError
from formation_mj.plants.model import ModelPlant
from formation_mj.plants.mujoco_plant import MujocoPlant
from helpers import HAS_COMPILER

ROOT = Path(__file__).resolve().parents[1]
SEA_SCENE = ROOT / "scenes" / "paper_triangle_sea3.toml"


def _scene(*settings: str, duration: float = 6.0):
    return load_scene(SEA_SCENE, (f"simulation.duration_s={duration}", *settings))


@pytest.fixture(scope="module")
def runs():
    """6 s of the closed loop on each plant and engine, and the calm scene's."""
    out = {"model": run(_scene(), "model"), "calm": run(load_scene(ROOT / "scenes" / "paper_triangle.toml",
                                                                     ("simulation.duration_s=6",)), "model")}
    engines = ("python", "native") if HAS_COMPILER else ("python",)
    for engine in engines:
        out[engine] = run(_scene(f"simulation.engine='{engine}'"), "mujoco")
    return out


def test_every_engine_integrates_the_same_sea(runs):
    """The model plant, MuJoCo with the Python callback, and (where it builds) the compiled
    loop with fleet.c's callback agree to 1e-9 m over 6 s of the closed loop; the sea moved the
    hulls by more than a millimetre from the calm scene's paths."""
    model = runs["model"].trajectory.poses
    for engine in ("python", "native"):
        if engine in runs:
            assert np.abs(runs[engine].trajectory.poses - model).max() <= 1e-9, engine
    assert np.abs(model[:, :, :2] - runs["calm"].trajectory.poses[:, :, :2]).max() > 1e-3
    if "native" in runs:
        assert runs["native"].engine == "native"


def test_the_run_records_the_sea_at_each_hull(runs):
    extras = runs["model"].trajectory.extras
    hs = runs["model"].environment["sea"]["hs_m"]
    assert hs == pytest.approx(0.875 / 70.0)
    assert 0.2 * hs < np.abs(extras["wave_elevation"]).max() < 2.0 * hs
    assert np.abs(extras["waves_force"]).max() > 0.05  # N, on a 1.4 kg hull among 0.56 s waves
    assert np.abs(extras["wind_force"]).max() > 0.0


def test_the_loads_enter_as_delta_over_the_models_masses():
    """The model plant's right-hand side with the sea minus without it is R(theta) tau_env / m
    in x, y and tau_env / m33 in yaw, at a random state (m of the simulated model, per axis)."""
    scene = _scene()
    sea = ModelPlant(plant_spec(scene))
    spec = plant_spec(scene)
    calm = ModelPlant(dataclasses.replace(spec, sea=None, wind=None))
    rng = np.random.default_rng(4)
    n = len(scene.vessels)
    x = np.concatenate([rng.normal(0, 2, (n, 3)), rng.normal(0, 0.3, (n, 3))])
    tau = rng.normal(0, 1, (n, 2))
    t = 3.7
    difference = sea._f(t, x, tau)[n:] - calm._f(t, x, tau)[n:]
    q, qdot = x[:n], x[n:]
    c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
    nu = np.stack([c * qdot[:, 0] + s * qdot[:, 1], -s * qdot[:, 0] + c * qdot[:, 1], qdot[:, 2]], axis=1)
    masses = np.array([[v.plant_model.inertia.m11, v.plant_model.inertia.m22, v.plant_model.inertia.m33]
                       for v in scene.vessels])
    body = sea.environment.total(t, q, nu) / masses
    expected = np.stack([c * body[:, 0] - s * body[:, 1], s * body[:, 0] + c * body[:, 1], body[:, 2]], axis=1)
    np.testing.assert_allclose(difference, expected, rtol=1e-12, atol=1e-15)
    assert np.abs(body).max() > 1e-3


@pytest.mark.skipif(not HAS_COMPILER, reason="no C compiler: native engine unavailable")
@pytest.mark.parametrize("fluid", [False, True])
def test_fleet_c_applies_the_sea_as_python_does(fluid):
    """The generalized passive force of fleet.c's callback against the Python callback's at a
    random state, on the paper plant and on the fluid plant (where the sea is a force on bodies
    that carry m11 in surge and sway)."""
    spec = plant_spec(_scene())
    rng = np.random.default_rng(8)
    n = len(spec.hulls)
    q, qdot = rng.normal(0, 2, (n, 3)), rng.normal(0, 0.3, (n, 3))
    forces = []
    for engine in ("python", "native"):
        plant = MujocoPlant(spec, fluid=fluid, engine=engine)
        with plant:
            plant.data.time = 5.1
            plant.data.qpos[plant._qpos] = q
            plant.data.qvel[plant._dof] = qdot
            mujoco.mj_forward(plant.model, plant.data)
            forces.append(plant.data.qfrc_passive.copy())
    assert np.allclose(forces[0], forces[1], rtol=1e-12, atol=1e-13)
    plant = MujocoPlant(spec, fluid=fluid, engine="python")
    calm_spec = dataclasses.replace(spec, sea=None, wind=None)
    calm = MujocoPlant(calm_spec, fluid=fluid, engine="python")
    for p in (plant, calm):
        with p:
            p.data.time, p.data.qpos[p._qpos], p.data.qvel[p._dof] = 5.1, q, qdot
            mujoco.mj_forward(p.model, p.data)
    sea_force = plant.data.qfrc_passive - calm.data.qfrc_passive
    if fluid:  # the sea's body-frame force itself, rotated to the world
        c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
        nu = np.stack([c * qdot[:, 0] + s * qdot[:, 1], -s * qdot[:, 0] + c * qdot[:, 1], qdot[:, 2]], axis=1)
        body = plant.environment.total(5.1, q, nu)
        world = np.stack([c * body[:, 0] - s * body[:, 1], s * body[:, 0] + c * body[:, 1], body[:, 2]], axis=1)
        np.testing.assert_allclose(sea_force[plant._dof], world, rtol=1e-10, atol=1e-13)
    assert np.abs(sea_force).max() > 1e-3


def _write(path: Path, text: str) -> Path:
    """A scene file outside scenes/: its hull files by absolute path."""
    path.write_text(text.replace('"../models/', f'"{ROOT / "models"}/'))
    return path


@pytest.mark.parametrize("drop,message", [
    ("wave_damping_surge_kg_s = 2.0   # d11 alpha11 0.07^(alpha11 - 1)\n"
     "wave_damping_sway_kg_s = 3.4    # d22 alpha22 0.07^(alpha22 - 1)",
     "vessel_types.nonlinear.environment: its damping is a power law, so its wave loads need "
     "wave_damping_surge_kg_s and wave_damping_sway_kg_s"),
    ("wave_damping_sway_kg_s = 3.4    # d22 alpha22 0.07^(alpha22 - 1)",
     "vessel_types.nonlinear.environment.wave_damping_sway_kg_s: give both wave damping keys or neither"),
    ("length_m = 0.38", "vessel_types.linear.environment.length_m: required key is missing"),
    ("draft_m = 0.03", "vessel_types.linear.environment.draft_m: required key is missing"),
])
def test_a_paper_hulls_missing_exposure_is_named_in_one_line(tmp_path, drop, message):
    path = tmp_path / "scene.toml"
    text = SEA_SCENE.read_text()
    for line in drop.splitlines():
        assert line in text
        text = text.replace(line, "", 1)  # the first: the linear hull's where both have it
    with pytest.raises(SceneError) as error:
        load_scene(_write(path, text))
    assert message in str(error.value) and "\n" not in str(error.value)


def test_bad_exposure_values_are_named(tmp_path):
    path = tmp_path / "scene.toml"
    _write(path, SEA_SCENE.read_text().replace("beam_m = 0.12", "beam_m = -0.12", 1))
    with pytest.raises(SceneError, match=r"vessel_types\.linear\.environment\.beam_m: must be positive"):
        load_scene(path)
    _write(path, SEA_SCENE.read_text().replace("wave_damping_sway_kg_s = 3.4", "wave_damping_sway_kg_s = -1"))
    with pytest.raises(SceneError, match=r"environment\.wave_damping_surge_kg_s: must be finite and >= 0"):
        load_scene(path)


def test_a_sea_on_hulls_without_an_environment_table_is_refused_in_one_line():
    result = subprocess.run([sys.executable, "-m", "formation_mj", "run", str(ROOT / "scenes" / "paper_triangle.toml"),
                             "--set", "sea.sea_state=3", "--quiet"], capture_output=True, text=True)
    assert result.returncode != 0
    assert ("sea: vessel type 'linear' (one of the paper's hulls) has no [vessel_types.linear.environment] table"
            in result.stderr)
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_a_craft_types_environment_belongs_to_its_craft_file(tmp_path):
    path = tmp_path / "scene.toml"
    text = (ROOT / "scenes" / "otter_wedge_sea4.toml").read_text()
    path.write_text(text.replace('craft = "otter"', 'craft = "otter"\n[vessel_types.otter.environment]\ndraft_m = 0.2', 1))
    with pytest.raises(SceneError, match=r"vessel_types\.otter\.environment: a craft's exposure to waves and wind "
                                         r"is its craft file's"):
        load_scene(path)


def test_a_craft_files_wave_damping_overrides_its_own(tmp_path):
    """A craft file's wave_damping_*_kg_s replace the linear damping its wave loads take
    (its maneuvering model keeps its own), and the first-order surge load changes with them."""
    import math

    from formation_mj.config.craft_file import load_craft
    from formation_mj.environment.field import EnvironmentField, ExposedHull
    from formation_mj.environment.spectra import WaveSpectrum
    from formation_mj.environment.waves import Sea

    text = (ROOT / "models" / "otter.toml").read_text().replace('mjcf = "otter.xml"',
                                                                 f'mjcf = "{ROOT / "models" / "otter.xml"}"')
    text = text.replace("[environment]\n", "[environment]\nwave_damping_surge_kg_s = 500.0\nwave_damping_sway_kg_s = 900.0\n", 1)
    path = tmp_path / "otter_damped.toml"
    path.write_text(text)
    own, damped = load_craft("otter"), load_craft(path)
    assert ExposedHull.of_craft(damped).surge_damping == 500.0 and ExposedHull.of_craft(damped).sway_damping == 900.0
    # without the keys, its own: -X_u and -Y_v of models/otter.toml
    assert (ExposedHull.of_craft(own).surge_damping, ExposedHull.of_craft(own).sway_damping) == pytest.approx(
        (77.554432, 162.5))
    sea = Sea(WaveSpectrum("jonswap", hs=1.0, tp=5.0), from_direction=math.radians(30.0), components=40)
    q, nu = np.array([[1.0, 2.0, 0.4]]), np.zeros((1, 3))
    loads = [EnvironmentField((c,), sea, None, 5).loads(3.0, q, nu)["waves"] for c in (own, damped)]
    assert not np.allclose(loads[0], loads[1])
    text = text.replace("wave_damping_sway_kg_s = 900.0\n", "")
    path.write_text(text)
    with pytest.raises(SceneError, match=r"environment\.wave_damping_sway_kg_s: give both wave damping keys or neither"):
        load_craft(path)


def test_a_spec_built_in_python_names_the_hull_that_lacks_wave_damping():
    """A PlantSpec made without a scene file (whose parser would refuse it first): the plant
    names the vessel whose power-law damping has no wave damping."""

    from formation_mj.errors import PlantError

    spec = plant_spec(_scene())
    hulls = tuple(dataclasses.replace(h, exposure=dataclasses.replace(h.exposure, wave_damping=None))
                  for h in spec.hulls)
    with pytest.raises(PlantError, match=r"vessel vessel2: its damping is a power law, so its wave loads need"):
        ModelPlant(dataclasses.replace(spec, hulls=hulls))
