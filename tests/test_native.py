"""The compiled loop (formation_mj/native/fleet.c) against the Python reference implementation.

Every feature the C port covers runs on both engines and must give the same trajectory
to round-off (the two sum in different orders and call different pow routines, so not
bit for bit): leader schedule, reference generator with each initial-heading and
low-speed option, the regularised and the literal yaw law, a topology with a cycle, model
mismatch, actuator limits, every disturbance kind, a sheared and oscillating current,
and the fluid plant with MuJoCo's wind. Divergences stop both at the same instant with
the same message.
"""

import hashlib
import os
import shutil
import stat
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from formation_mj import native, simulation
from formation_mj.errors import PlantError
from formation_mj.outputs import metrics
from formation_mj.plants.mujoco_plant import MujocoPlant, resolve_engine
from formation_mj.config.specs import plant_spec
from helpers import HAS_COMPILER, every_disturbance, paper_scene

pytestmark = pytest.mark.skipif(not HAS_COMPILER, reason="no C compiler: native engine unavailable")


def test_the_native_engine_builds_where_a_compiler_exists():
    assert resolve_engine("auto") == ("native", "")

FIELDS = ("poses", "velocities", "inputs", "z", "errors", "references", "psi")


_disturbed = every_disturbance


def _current(d):
    d["current"] = {"velocity_m_s": [0.05, -0.03], "gradient_per_s": [0.0, 0.01, -0.01, 0.0],
                    "amplitude_m_s": [0.02, 0.01], "period_s": 5.0}


def _cycle(d):  # vessel1 also listens to vessel2, which is computed after it: last instant's message
    d["links"][0]["weight"] = 0.7
    d["links"].append({"follower": "vessel1", "neighbour": "vessel2", "weight": 0.3, "offset_m": [-2.0, 0.0]})


def _mismatch_and_limits(d):
    d["vessels"][2]["plant_scale"] = {"m11": 1.2, "d22": 0.8, "m33": 0.9}
    d["vessel_types"]["nonlinear"].update(surge_force_limit_n=8.0, yaw_moment_limit_nm=2.0)


DISTINCT = dict(lambda1=1.7, lambda2=2.3, lambda3=2.9, k1=3.1, k2=0.8, k3=1.3)  # a swapped pair shows


def _law(law, **params):
    def edit(d):
        d["controller"].update(DISTINCT, yaw_law=law, **params)
        d["reference"].update(speed_scale_m_s=0.04, max_yaw_rate_rad_s=0.7)
        d["vessels"][1].update(position_m=[-3.0, 1.5], heading_deg=-120.0)  # the yaw law kept busy
    return edit


CASES = {
    "paper": lambda d: None,
    "backstepping-distinct-gains": _law("backstepping", sway_gain=0.9, slope_scale=0.07, target_bound=1.2,
                                        target_filter_s=0.25),
    "bounded-distinct-gains": _law("bounded", epsilon=0.03, psi_ratio_bound=0.4, yaw_gain_bound=30.0),
    "regularized-reference": lambda d: d["reference"].update(low_speed="regularized", speed_scale_m_s=0.02),
    "disturbances": _disturbed,
    "current": _current,
    "cycle-own-heading": lambda d: (_cycle(d), d["reference"].update(initial_heading="own")),
    "neighbour-heading-epsilon": lambda d: (d["reference"].update(initial_heading="neighbours"),
                                            d["controller"].update(epsilon=0.05, psi_ratio_bound=0.0)),
    "mismatch-and-limits": _mismatch_and_limits,
    "finer-substeps": lambda d: d["simulation"].update(physics_step_s=0.0025),
    # 4 s: at 5.3 s vessel 1 passes Psi ~ 5e-7 with z3 ~ 7e-5, where the regularised (23) turns a
    # 1e-16 difference in Psi into 5e-5 in tau2 (both engines, any order of summation)
    "leader-under-way": lambda d: (d["vessels"][0].update(velocity=[0.2, 0.0, 0.02]),
                                   d["simulation"].update(duration_s=4.0)),
}


def _both(edit, plant="mujoco", duration=6.0):
    def full(d):
        d["simulation"]["duration_s"] = duration
        edit(d)  # may shorten the run
    scene = paper_scene(full)
    return {engine: simulation.run(scene, plant, engine=engine) for engine in ("native", "python")}


def _assert_same(runs, atol=1e-9):
    a, b = runs["native"], runs["python"]
    assert (a.engine, b.engine) == ("native", "python")
    assert (a.diverged, a.reason) == (b.diverged, b.reason)
    assert a.trajectory.time.shape == b.trajectory.time.shape
    for field in FIELDS:
        np.testing.assert_allclose(getattr(a.trajectory, field), getattr(b.trajectory, field), rtol=0, atol=atol,
                                   err_msg=field)
    np.testing.assert_array_equal(a.trajectory.low_speed, b.trajectory.low_speed)
    np.testing.assert_array_equal(a.trajectory.saturated, b.trajectory.saturated)


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_native_loop_matches_the_python_loop(case):
    runs = _both(CASES[case])
    _assert_same(runs)
    assert np.ptp(runs["native"].trajectory.poses[:, 0, :2], axis=0).max() > 0.8  # the leader really moved


def test_native_literal_law_matches_until_z3_nears_zero():
    """1.4 s: at 1.43 s vessel 2 has z3 = 6e-4, where the literal law turns a 1e-16
    difference into 6e-9 in tau2 (docs/yaw-law.md: it is ill-conditioned)."""
    runs = _both(_law("literal"), duration=1.4)
    _assert_same(runs)
    assert np.abs(runs["native"].trajectory.inputs[:, 1:, 1]).max() > 10  # the 1/z3 term is exercised


def test_native_loop_matches_on_the_fluid_plant_with_wind_and_disturbances():
    runs = _both(lambda d: (_disturbed(d), d.update(current={"velocity_m_s": [0.05, 0.0],
                                                             "amplitude_m_s": [0.0, 0.03], "period_s": 4.0})),
                 plant="mujoco-fluid", duration=4.0)
    _assert_same(runs)


def test_literal_low_speed_stops_both_engines_at_the_same_instant():
    """The leader starts at rest: the literal reference divides by vx_bar = 0 at t = 0."""
    runs = _both(lambda d: d["reference"].update(low_speed="literal", initial_heading="own"), duration=1.0)
    _assert_same(runs)
    assert runs["native"].diverged and "vx_bar is exactly zero" in runs["native"].reason


@pytest.mark.parametrize("physics_step", [0.05, 0.0125])
def test_blow_up_stops_both_engines_with_the_same_message(physics_step):
    """Checked after every physics step, so the engines stop at the same step, inside a
    control period too (stepping on from a bad state once crashed MuJoCo)."""
    def edit(d):
        d["simulation"].update(physics_step_s=physics_step, control_period_s=0.05)
        d["controller"].update(k1=400.0, lambda1=300.0, lambda2=300.0)
    runs = _both(edit, duration=5.0)
    assert runs["native"].diverged
    assert runs["native"].reason == runs["python"].reason
    assert runs["native"].trajectory.time.shape == runs["python"].trajectory.time.shape
    assert metrics.summarize(runs["native"])["diverged"] is True


@pytest.mark.slow
@pytest.mark.parametrize("faults", [
    {"position_noise_m": 0.02, "velocity_noise_m_s": 0.03},
    {"loss_probability": 0.6},
    {"delay_steps": 7},
    {"delay_steps": 3, "loss_probability": 0.4, "position_noise_m": 0.01, "velocity_noise_m_s": 0.01},
], ids=["noise", "loss", "delay", "all"])
def test_network_faults_run_natively_with_the_same_draws(faults):
    """Noise, loss and delay in the native loop: the same trajectory as the Python loop,
    with a cycle in the topology so that a held and a delayed message cross one."""
    runs = _both(lambda d: (_cycle(d), d.update(network=faults), d["simulation"].update(seed=11)), duration=6.0)
    assert runs["native"].engine == "native"
    _assert_same(runs)
    clean = _both(_cycle, duration=6.0)["native"].trajectory
    assert np.max(np.abs(runs["native"].trajectory.poses - clean.poses)) > 1e-4  # the faults acted


def test_native_run_restores_the_callbacks_when_interrupted():
    """A progress callback that raises leaves MuJoCo's passive callback and timer as they were."""
    timer = ctypes_timer()
    scene = paper_scene(lambda d: d["simulation"].update(duration_s=5.0))

    def interrupt(t, duration):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        simulation.run(scene, "mujoco", engine="native", progress=interrupt)
    assert mujoco.get_mjcb_passive() is None
    assert ctypes_timer() == timer is not None


def test_python_and_native_forces_refuse_to_mix():
    scene = paper_scene()
    with MujocoPlant(plant_spec(scene), engine="native"):
        with pytest.raises(RuntimeError, match="native passive forces are active"):
            with MujocoPlant(plant_spec(scene), engine="python"):
                pass
    assert mujoco.get_mjcb_passive() is None


def test_a_broken_compiler_is_reported_and_auto_falls_back(monkeypatch, tmp_path):
    monkeypatch.setenv("CC", "false")
    monkeypatch.setenv("FORMATION_MJ_CACHE", str(tmp_path))
    native.load.cache_clear()
    try:
        with pytest.raises(native.NativeUnavailable, match="compiling fleet.c failed"):
            native.load()
        engine, why = resolve_engine("auto")
        assert engine == "python" and "compiling fleet.c failed" in why
        result = simulation.run(paper_scene(lambda d: d["simulation"].update(duration_s=0.5)), "mujoco")
        assert result.engine == "python" and "compiling" in result.engine_note
    finally:
        native.load.cache_clear()


def ctypes_timer():
    import ctypes

    return ctypes.c_void_p.in_dll(native.mujoco_library(), "mjcb_time").value


def test_the_ctypes_mirrors_match_the_c_structs():
    """load() checks every field's name and offset and each size; a mirror that lost a field
    or has two fields of one type swapped (same offsets) fails the check."""
    import ctypes

    from formation_mj.native import structs

    lib = native.load()
    structs.check_layout(lib)

    class Short(ctypes.Structure):  # a mirror that lost its first field
        _fields_ = structs.Record._fields_[1:]

    fields = list(structs.Loop._fields_)
    k2, k3 = (next(i for i, f in enumerate(fields) if f[0] == name) for name in ("k2", "k3"))
    fields[k2], fields[k3] = fields[k3], fields[k2]

    class Swapped(ctypes.Structure):  # k2 and k3 swapped: the same size and offsets
        _fields_ = fields

    for name, mirror in (("Record", Short), ("Loop", Swapped)):
        original = getattr(structs, name)
        setattr(structs, name, mirror)
        try:
            with pytest.raises(native.NativeUnavailable, match="fm_record|fm_loop"):
                structs.check_layout(lib)
        finally:
            setattr(structs, name, original)


def test_an_unwritable_cache_is_reported_and_auto_falls_back(monkeypatch, tmp_path):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    monkeypatch.setenv("FORMATION_MJ_CACHE", str(blocker / "cache"))
    native.load.cache_clear()
    try:
        with pytest.raises(native.NativeUnavailable, match="cannot write the build cache"):
            native.load()
        assert resolve_engine("auto")[0] == "python"
    finally:
        native.load.cache_clear()


def test_a_scene_that_demands_the_native_engine_where_it_cannot_build_is_a_plant_error(monkeypatch):
    monkeypatch.setenv("FORMATION_MJ_NATIVE", "0")
    native.load.cache_clear()
    try:
        scene = paper_scene(lambda d: d["simulation"].update(duration_s=0.5, engine="native"))
        with pytest.raises(PlantError, match=r"simulation.engine: native engine unavailable: disabled"):
            simulation.run(scene, "mujoco")
    finally:
        native.load.cache_clear()


@pytest.fixture
def private_cache(monkeypatch, tmp_path):
    """A fresh build cache for one test; load() forgets its library before and after."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("FORMATION_MJ_CACHE", str(cache))
    native.load.cache_clear()
    yield cache
    native.load.cache_clear()


def _library(cache):
    (lib,) = cache.glob("fleet-*.so")
    return lib


def _replace(path, data: bytes):
    """Put new bytes at ``path`` as a new file (the loaded library's pages stay valid)."""
    fresh = path.with_name(path.name + ".new")
    fresh.write_bytes(data)
    os.replace(fresh, path)


def test_the_cache_is_private_and_records_the_hash_of_what_it_built(private_cache):
    old = os.umask(0)  # the worst umask: what it builds must not be writable by others anyway
    try:
        native.load()
    finally:
        os.umask(old)
    lib = _library(private_cache)
    assert stat.S_IMODE(private_cache.stat().st_mode) == 0o700
    assert not lib.stat().st_mode & 0o022
    assert lib.with_name(lib.name + ".sha256").read_text().strip() == hashlib.sha256(lib.read_bytes()).hexdigest()


@pytest.mark.slow
@pytest.mark.parametrize("damage", ["garbage", "stale-record", "no-record"])
def test_a_corrupt_or_replaced_library_is_rebuilt_not_loaded(private_cache, damage):
    native.load()
    lib = _library(private_cache)
    good = lib.read_bytes()
    record = lib.with_name(lib.name + ".sha256")
    if damage == "garbage":
        _replace(lib, b"not a shared library")
    elif damage == "stale-record":
        record.write_text("0" * 64 + "\n")
    else:
        record.unlink()
    native.load.cache_clear()
    assert resolve_engine("auto") == ("native", "")  # rebuilt, not a silent fall back to Python
    assert lib.read_bytes() == good and record.read_text().strip() == hashlib.sha256(good).hexdigest()


def test_a_library_missing_a_function_falls_back_with_the_reason(private_cache):
    native.load()
    lib = _library(private_cache)
    source = private_cache / "other.c"
    source.write_text("int fm_register(void) { return 0; }\n")  # a library, but not fleet.c
    other = private_cache / "other.so"
    subprocess.run([os.environ.get("CC") or "cc", "-shared", "-fPIC", str(source), "-o", str(other)], check=True)
    os.replace(other, lib)
    lib.with_name(lib.name + ".sha256").write_text(hashlib.sha256(lib.read_bytes()).hexdigest() + "\n")
    # a fresh process: this one's dlopen would hand back the library it already loaded from that path
    probe = "from formation_mj.plants.mujoco_plant import resolve_engine; print(resolve_engine('auto'))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    assert out.startswith("('python'") and "lacks a function of fleet.c" in out


def test_a_cache_folder_of_another_user_is_refused(private_cache):
    if os.getuid() != 0:
        pytest.skip("only root can give a folder to another user")
    private_cache.mkdir()
    os.chown(private_cache, 12345, 12345)
    engine, why = resolve_engine("auto")
    assert engine == "python" and "belongs to another user" in why


def test_the_compiler_is_part_of_the_cache_key(private_cache, monkeypatch):
    """The same compiler named by another path is another key (a $CC change rebuilds)."""
    default = shutil.which("cc") or shutil.which("gcc")
    other = os.path.realpath(default)
    if other == default:
        pytest.skip("the compiler has no second name here")
    native.load()
    monkeypatch.setenv("CC", other)
    native.load.cache_clear()
    native.load()
    assert len(list(private_cache.glob("fleet-*.so"))) == 2
