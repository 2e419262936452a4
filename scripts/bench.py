"""Speed and scale benchmark: every figure of BENCHMARKS.md, as ratios measured in one run.

    python scripts/bench.py [--quick] [--json FILE]

1. Paper scene, mujoco plant, default settings: real-time factor of the closed loop (also
   with sensor noise, message loss and delay, which run in the native loop too), and
   its time per physics step over MuJoCo's own stepping of the same model with no
   callback and no controller (``mujoco.rollout``), with MuJoCo's profiling clock as
   installed and switched off as the closed loop does.
2. The default step's accuracy: settle time and final errors against a 10x finer step.
3. The model plant's and the Python engine's real-time factors on the same scene.
4. Scaling: generated wedge fleets over a star (formation-mj generate) of N = 3 ... 1000
   vessels: closed-loop time per step per vessel, and rollout's for the same model.
4b. Python follower laws (the PD example of scripts/examples, the two baselines, and the
   paper's law itself run by the Python loop) on the paper scene, mujoco plant, native
   forces, beside the native loop; and the ten-vessel leader-frame wedge (a changing,
   turning formation) in the native and the Python loop.
5. Campaign throughput with 1 and 2 workers (random initial conditions).
6. Rendering frames per second (scripts/bench_render.py).

Each timing is the best of a few repeats (machines are noisy; the best is the least
disturbed). --quick shortens every run so the whole benchmark takes under two minutes.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import formation_mj  # noqa: F401  (sets MUJOCO_GL=egl before mujoco is imported)

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "paper_triangle.toml"
CAMPAIGN = ROOT / "scenes" / "campaigns" / "random_initial_conditions.toml"
FLEETS = (3, 10, 30, 100, 300, 1000)


def best(function, repeats: int) -> float:
    """The smallest wall time of ``function()`` (s) over ``repeats`` calls."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def rollout_step(scene, timers: bool, steps: int) -> float:
    """s per physics step of mujoco.rollout on the scene's compiled model, no callback, no controller."""
    import contextlib

    import mujoco
    import numpy as np
    from mujoco import rollout

    from formation_mj import native
    from formation_mj.plants.mjcf import compile_scene

    model = compile_scene(scene).model
    data = mujoco.MjData(model)
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.zeros(mujoco.mj_stateSize(model, kind))
    mujoco.mj_getState(model, data, state, kind)
    control = np.zeros((1, steps, model.nu))
    with contextlib.nullcontext() if timers else native.timers_off():
        return best(lambda: rollout.rollout(model, data, state[None], control), 3) / steps


def closed_loop(scene, plant="mujoco", engine=None, repeats=3):
    """(best wall time of the loop, s; the last result)."""
    from formation_mj import simulation

    results = [simulation.run(scene, plant, engine=engine) for _ in range(repeats)]
    return min(r.wall_time for r in results), results[-1]


def paper_figures(quick: bool) -> dict:
    from formation_mj.config.scene import load_scene

    scene = load_scene(SCENE)
    sim = scene.simulation
    wall, result = closed_loop(scene, repeats=5)
    steps = sim.control_steps * sim.substeps
    step = wall / steps
    rollout_as_installed = rollout_step(scene, True, steps)
    rollout_no_clock = rollout_step(scene, False, steps)
    faulty = load_scene(SCENE, ("network.position_noise_m=0.01", "network.velocity_noise_m_s=0.01",
                                "network.loss_probability=0.3", "network.delay_steps=5"))
    faulty_wall, faulty_result = closed_loop(faulty, repeats=5)
    short = 10.0 if quick else sim.duration
    short_scene = load_scene(SCENE, (f"simulation.duration_s={short}",))
    model_wall, _ = closed_loop(short_scene, "model", repeats=1)
    python_wall, _ = closed_loop(short_scene, "mujoco", "python", repeats=1)
    return {
        "engine": result.engine,
        "physics_step_s": sim.physics_step,
        "control_period_s": sim.control_period,
        "duration_s": sim.duration,
        "real_time_factor": sim.duration / wall,
        "faulty_network_engine": faulty_result.engine,
        "faulty_network_real_time_factor": sim.duration / faulty_wall,
        "closed_loop_step_us": step * 1e6,
        "rollout_step_us": rollout_as_installed * 1e6,
        "rollout_step_no_clock_us": rollout_no_clock * 1e6,
        "closed_loop_over_rollout": step / rollout_as_installed,
        "closed_loop_over_rollout_no_clock": step / rollout_no_clock,
        "model_plant_real_time_factor": short / model_wall,
        "python_engine_real_time_factor": short / python_wall,
        "native_over_python_engine": (short / python_wall) and (sim.duration / wall) / (short / python_wall),
        "timed_duration_s_model_and_python": short,
    }


def python_law_figures(quick: bool) -> dict:
    """Real-time factors of Python laws on the paper scene (mujoco plant, native forces)."""
    import importlib.util

    from formation_mj import simulation
    from formation_mj.config.scene import load_scene
    from formation_mj.control.controller import PaperLaw

    spec = importlib.util.spec_from_file_location("custom_controller", ROOT / "scripts" / "examples" / "custom_controller.py")
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)

    class PaperInPython(PaperLaw):
        """The paper's law under another class: the loop runs it in Python."""

    scene = load_scene(SCENE, ("simulation.duration_s=20",) if quick else ())
    laws = {"example SlotPD": example.SlotPD, "cascade": "cascade", "los": "los", "paper law in Python": PaperInPython}
    rows = {}
    for label, law in laws.items():
        results = [simulation.run(scene, "mujoco", controller=law) for _ in range(3)]
        rows[label] = {"real_time_factor": scene.simulation.duration / min(r.wall_time for r in results),
                       "loop": results[-1].loop, "engine": results[-1].engine}
    native = [simulation.run(scene, "mujoco") for _ in range(3)]
    rows["paper law, native loop"] = {"real_time_factor": scene.simulation.duration / min(r.wall_time for r in native),
                                      "loop": native[-1].loop, "engine": native[-1].engine}
    wedge = load_scene(ROOT / "scenes" / "leader_frame_wedge.toml", ("simulation.duration_s=20",) if quick else ())
    for label, law in (("leader-frame wedge, 10 vessels, native loop", None),
                       ("leader-frame wedge, 10 vessels, paper law in Python", PaperInPython)):
        results = [simulation.run(wedge, "mujoco", controller=law) for _ in range(2)]
        rows[label] = {"real_time_factor": wedge.simulation.duration / min(r.wall_time for r in results),
                       "loop": results[-1].loop, "engine": results[-1].engine}
    return rows


def accuracy_figures() -> dict:
    from formation_mj import simulation
    from formation_mj.config.scene import load_scene
    from formation_mj.outputs import metrics

    default = load_scene(SCENE)
    finer = load_scene(SCENE, (f"simulation.physics_step_s={default.simulation.physics_step / 10}",))
    a, b = (metrics.summarize(simulation.run(s)) for s in (default, finer))
    settle = abs(a["formation_settle_time_s"] - b["formation_settle_time_s"])
    final = max(abs(a["followers"][n]["final_position_error_m"] - b["followers"][n]["final_position_error_m"])
                for n in a["followers"])
    return {"finer_step_s": finer.simulation.physics_step, "settle_time_difference_s": settle,
            "final_error_difference_m": final}


def fleet_figures(quick: bool) -> dict:
    from formation_mj.config.generate import FleetSpec, fleet_scene
    from formation_mj.config.scene import parse_scene

    duration = 5.0 if quick else 20.0
    out = {}
    for n in FLEETS:
        data = fleet_scene(FleetSpec(vessels=n, duration=duration), ROOT / "scenes")  # the default yaw law
        scene = parse_scene(data, str(ROOT / "scenes" / f"generated_{n}.toml"))
        wall, result = closed_loop(scene, repeats=2 if n >= 100 else 3)
        steps = scene.simulation.control_steps * scene.simulation.substeps
        closed, bare = wall / steps / n * 1e6, rollout_step(scene, False, min(steps, 2000)) / n * 1e6
        out[str(n)] = {
            "engine": result.engine,
            "diverged": result.diverged,
            "closed_loop_us_per_step_per_vessel": closed,
            "rollout_us_per_step_per_vessel": bare,
            "overhead_us_per_step_per_vessel": closed - bare,  # forces and controller, on top of MuJoCo
            "real_time_factor": duration / wall,
        }
    def spread(key: str) -> float:
        values = [out[str(n)][key] for n in FLEETS if n >= 10]
        return max(values) / min(values)

    return {"duration_s": duration, "fleets": out, "spread_10_to_1000": spread("closed_loop_us_per_step_per_vessel"),
            "rollout_spread_10_to_1000": spread("rollout_us_per_step_per_vessel"),
            "overhead_spread_10_to_1000": spread("overhead_us_per_step_per_vessel")}


def campaign_figures(quick: bool) -> dict:
    from formation_mj.campaigns.campaign import load_campaign
    from formation_mj.campaigns.runner import run_campaign
    from tomli_w import dumps

    data = tomllib.loads(CAMPAIGN.read_text())
    data["base"] = str(SCENE)
    # the whole shipped campaign even in --quick: the pool's start-up (~1 s) must be amortised
    # over enough runs for the figure to say what a real campaign gets
    figures = {"campaign": CAMPAIGN.name, "runs": data["samples"], "run_duration_s": data["set"]["simulation.duration_s"]}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench_campaign.toml"
        path.write_text(dumps(data))
        campaign = load_campaign(path)
        for workers in (1, 2):
            start = time.perf_counter()
            run_campaign(campaign, Path(tmp) / f"out{workers}", workers=workers, progress=None)
            figures[f"runs_per_s_{workers}_workers"] = data["samples"] / (time.perf_counter() - start)
    figures["two_over_one_worker"] = figures["runs_per_s_2_workers"] / figures["runs_per_s_1_workers"]
    return figures


def render_figures(quick: bool) -> dict:
    sys.path.insert(0, str(Path(__file__).parent))
    from bench_render import render_rate

    from formation_mj.outputs.gl import select_backend

    backend = select_backend()
    rate, bare, _ = render_rate(20.0, 150 if quick else 600)
    no_aa, _, _ = render_rate(20.0, 150 if quick else 600, multisamples=0)
    return {"backend": backend, "render_fps_640x360": rate, "bare_mujoco_render_fps_640x360": bare,
            "render_fps_640x360_no_multisampling": no_aa}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short runs: the whole benchmark in under two minutes")
    parser.add_argument("--json", help="write every figure here")
    args = parser.parse_args()
    import mujoco
    import numpy

    started = time.perf_counter()
    figures = {
        "machine": f"{platform.machine()}, {platform.processor() or 'cpu'}, python {platform.python_version()}",
        "mujoco": mujoco.__version__, "numpy": numpy.__version__, "quick": args.quick,
    }
    p = figures["paper"] = paper_figures(args.quick)
    print(f"paper scene, mujoco plant ({p['engine']} engine, step {p['physics_step_s']} s): "
          f"{p['real_time_factor']:.0f}x real time (target >= 500)")
    print(f"  with noise 0.01 m and 0.01 m/s, 30 % loss and a 5-period delay ({p['faulty_network_engine']} engine): "
          f"{p['faulty_network_real_time_factor']:.0f}x real time (target >= 500)")
    print(f"  closed-loop step {p['closed_loop_step_us']:.2f} us; mujoco.rollout {p['rollout_step_us']:.2f} us "
          f"({p['rollout_step_no_clock_us']:.2f} us without MuJoCo's profiling clock): ratio "
          f"{p['closed_loop_over_rollout']:.2f} ({p['closed_loop_over_rollout_no_clock']:.2f}) (target <= 3)")
    print(f"  model plant {p['model_plant_real_time_factor']:.1f}x real time; Python engine "
          f"{p['python_engine_real_time_factor']:.1f}x (native is {p['native_over_python_engine']:.0f}x faster)")
    laws = figures["python_laws"] = python_law_figures(args.quick)
    native_rtf = laws["paper law, native loop"]["real_time_factor"]
    for label, row in laws.items():
        print(f"  {label}: {row['real_time_factor']:.0f}x real time ({row['loop']} loop, {row['engine']} forces)"
              + (f" (target >= 100; native loop {native_rtf / row['real_time_factor']:.1f}x faster)"
                 if label == "example SlotPD" else ""))
    a = figures["accuracy"] = accuracy_figures()
    print(f"default step against {a['finer_step_s']} s: settle time differs by {a['settle_time_difference_s']:.3f} s "
          f"(target <= 0.1), final errors by {a['final_error_difference_m']:.2e} m (target <= 1e-3)")
    f = figures["scaling"] = fleet_figures(args.quick)
    for n, row in f["fleets"].items():
        print(f"  N = {n:>3}: {row['closed_loop_us_per_step_per_vessel']:.2f} us per step per vessel (rollout "
              f"{row['rollout_us_per_step_per_vessel']:.2f}, overhead {row['overhead_us_per_step_per_vessel']:.2f}), "
              f"{row['real_time_factor']:.1f}x real time"
              + (" DIVERGED" if row["diverged"] else ""))
    print(f"scaling: per-vessel time spread from N = 10 to 1000: {f['spread_10_to_1000']:.2f}x (target <= 1.5); "
          f"MuJoCo's own rollout {f['rollout_spread_10_to_1000']:.2f}x, our forces and controller on top of it "
          f"{f['overhead_spread_10_to_1000']:.2f}x")
    c = figures["campaign"] = campaign_figures(args.quick)
    print(f"campaign of {c['runs']} runs of {c['run_duration_s']:g} s: {c['runs_per_s_1_workers']:.1f} runs/s with 1 "
          f"worker, {c['runs_per_s_2_workers']:.1f} with 2: {c['two_over_one_worker']:.2f}x (target >= 1.8)")
    r = figures["rendering"] = render_figures(args.quick)
    print(f"rendering 640x360 ({r['backend']}): {r['render_fps_640x360']:.1f} frames/s (target >= 60); "
          f"MuJoCo's Renderer alone {r['bare_mujoco_render_fps_640x360']:.1f}; without multisampling "
          f"{r['render_fps_640x360_no_multisampling']:.1f}")
    figures["benchmark_wall_s"] = time.perf_counter() - started
    print(f"benchmark took {figures['benchmark_wall_s']:.0f} s")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2) + "\n")


if __name__ == "__main__":
    main()
