"""Cost per craft and physics step of fleets of Otters, 10 to 1,000 (issues 22 and 23).

    python scripts/bench_crafts.py [--sizes 10,100,1000] [--seconds 1.0] [--repeats 3] [--paper] [--sea]

For each fleet size, times ``CraftMujocoPlant.advance_commands`` (MuJoCo's RK4 with the
thrusters as actuators, and the passive-force callback in C and in Python), the numpy
plant, and the closed loop's allocation (``ThrusterSet.allocate_many``, as ``CraftLoopPlant.advance`` calls it), with the shaft
commands held, and prints microseconds per craft and physics step and each size's ratio
to the smallest, measured in this one run (the machine is noisy: compare ratios).

``--paper`` also times MuJoCo's own step (no callback) of generated fleets of the paper's
hulls, 10 to 1,000 vessels, compiled with and without their surge actuators (zero-gain
actuators whose ``data.ctrl`` holds the surge force): what those actuators cost.

``--sea`` times the sea and wind (issue 23): per craft and step, the C callback in calm
water against sea state 4 with wind (100 wave and 50 gust components) at each size;
ASVLite's scale (500 Otters in a sea of 260 components, with wind) as a real-time factor
beside MuJoCo's own step of the same model without any callback; and the closed loop of
``scenes/otter_wedge.toml`` against ``scenes/otter_wedge_sea4.toml`` (60 s each, the
paper's law).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from formation_mj.config.craft_file import load_craft
from formation_mj.environment.field import EnvironmentField
from formation_mj.environment.spectra import WaveSpectrum, sea_state
from formation_mj.environment.waves import Sea
from formation_mj.environment.wind import Wind, fully_developed_wind_speed
from formation_mj.plants.craft import CraftFleet, CraftModelPlant, CraftMujocoPlant

STEP = 0.02  # s, the otter_wedge scene's physics step


def fleet(n: int, sea_components: int = 0, step: float = STEP) -> CraftFleet:
    """n Otters 6 m apart, RK4 steps of ``step`` s; with ``sea_components``, in sea state 4 with its wind."""
    craft = load_craft("otter")
    side = int(np.ceil(np.sqrt(n)))
    poses = np.array([[6.0 * (i % side), 6.0 * (i // side), 0.3] for i in range(n)])
    environment = None
    if sea_components:
        hs, tp = sea_state(4)
        sea = Sea(WaveSpectrum("jonswap", hs=hs, tp=tp), spreading=10.0, components=sea_components)
        environment = EnvironmentField((craft,) * n, sea, Wind(fully_developed_wind_speed(hs), 0.3), 0)
    return CraftFleet(tuple(f"o{i}" for i in range(n)), (craft,) * n, poses, np.tile([1.0, 0.0, 0.0], (n, 1)), step,
                      environment=environment)


def per_step(plant, seconds: float, repeats: int) -> float:
    """Best wall time of ``seconds`` simulated, per physics step, s."""
    steps = round(seconds / plant.step)
    best = float("inf")
    with plant:
        rng = np.random.default_rng(0)
        low, high = plant.fleet.command_limits()
        plant.set_commands(rng.uniform(0.3 * high, high))
        for _ in range(repeats):
            start = time.perf_counter()
            plant.advance_commands(seconds)
            best = min(best, (time.perf_counter() - start) / steps)
    return best


def allocation_cost(n: int, repeats: int) -> float:
    """Best wall time of one allocation per craft (a few demands saturate), s."""
    craft = load_craft("otter")
    wanted = np.random.default_rng(1).normal(0.0, [40.0, 0.0, 10.0], (n, 3))
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        craft.thrusters.allocate_many(wanted)
        best = min(best, (time.perf_counter() - start) / n)
    return best


def surge_actuator_cost(sizes: list[int], repeats: int) -> None:
    """MuJoCo's step per vessel of the paper's hulls with and without the surge actuators."""
    import mujoco

    from formation_mj.config.generate import FleetSpec, fleet_scene
    from formation_mj.config.scene import parse_scene
    from formation_mj.config.specs import plant_spec
    from formation_mj.plants.mjcf import compile_plant

    root = Path(__file__).resolve().parents[1]

    def step_time(model, steps: int) -> float:
        data, best = mujoco.MjData(model), float("inf")
        for _ in range(repeats):
            mujoco.mj_resetData(model, data)
            start = time.perf_counter()
            for _ in range(steps):
                mujoco.mj_step(model, data)
            best = min(best, (time.perf_counter() - start) / steps)
        return best

    print(f"{'vessels':>8} {'with, us/vessel/step':>21} {'without':>8} {'ratio':>6}")
    for n in sizes:
        data = fleet_scene(FleetSpec(vessels=n, duration=5.0), root / "scenes")
        spec = plant_spec(parse_scene(data, str(root / "scenes" / f"generated_{n}.toml")))
        steps = max(50, 50_000 // n)
        with_, without = (step_time(compile_plant(spec, surge_actuators=flag).model, steps) / n for flag in (True, False))
        print(f"{n:8d} {with_ * 1e6:21.2f} {without * 1e6:8.2f} {with_ / without:6.2f}")


def sea_cost(sizes: list[int], seconds: float, repeats: int) -> None:
    """The sea and wind in fleet.c: per craft and step against calm water, ASVLite's scale, the closed loop."""
    import mujoco

    print(f"{'crafts':>7} {'calm us/craft/step':>19} {'ratio':>6} {'sea 4 + wind':>13} {'ratio':>6} {'sea / calm':>10}")
    rows = [(n, per_step(CraftMujocoPlant(fleet(n), engine="native"), seconds, repeats) / n,
             per_step(CraftMujocoPlant(fleet(n, 100), engine="native"), seconds, repeats) / n) for n in sizes]
    for n, calm, sea in rows:
        print(f"{n:7d} {calm * 1e6:19.2f} {calm / rows[0][1]:6.2f} {sea * 1e6:13.2f} {sea / rows[0][2]:6.2f} "
              f"{sea / calm:10.2f}")
    for step in (STEP, 0.05):  # the otter_wedge scene's step, and craft_findings.py's
        big = CraftMujocoPlant(fleet(500, 260, step), engine="native")
        wall = per_step(big, seconds, repeats)
        data, bare = mujoco.MjData(big.model), float("inf")
        for _ in range(repeats):
            start = time.perf_counter()
            for _ in range(round(seconds / step)):
                mujoco.mj_step(big.model, data)
            bare = min(bare, (time.perf_counter() - start) / round(seconds / step))
        print(f"500 Otters, 260 wave components and wind, {step} s steps: {step / wall:.2f}x real time "
              f"({wall * 1e3:.2f} ms per step; MuJoCo's own step of the same model without the callback "
              f"{bare * 1e3:.2f} ms)")
    from formation_mj import load_scene, run

    root = Path(__file__).resolve().parents[1]
    loops = {}
    for name in ("otter_wedge", "otter_wedge_sea4"):
        scene = load_scene(root / "scenes" / f"{name}.toml", ("simulation.duration_s=60",))
        loops[name] = min(run(scene, "mujoco").wall_time for _ in range(repeats))
    print(f"closed loop, 60 s of ten Otters: calm {loops['otter_wedge']:.2f} s, sea state 4 with wind "
          f"{loops['otter_wedge_sea4']:.2f} s, ratio {loops['otter_wedge_sea4'] / loops['otter_wedge']:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="10,100,1000")
    parser.add_argument("--seconds", type=float, default=1.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--paper", action="store_true", help="also the paper hulls' surge actuators' cost")
    parser.add_argument("--sea", action="store_true", help="only the sea's and wind's cost (issue 23)")
    args = parser.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]
    if args.sea:
        sea_cost(sizes, args.seconds, args.repeats)
        return
    rows = []
    for n in sizes:
        native_s = per_step(CraftMujocoPlant(fleet(n), engine="native"), args.seconds, args.repeats) / n
        python_s = per_step(CraftMujocoPlant(fleet(n), engine="python"), args.seconds, args.repeats) / n
        model_s = per_step(CraftModelPlant(fleet(n)), args.seconds, args.repeats) / n
        rows.append((n, native_s, python_s, model_s, allocation_cost(n, args.repeats)))
    base = rows[0]
    heads = ("mujoco native", "mujoco python", "numpy plant", "allocation")
    print(f"{'crafts':>7} " + " ".join(f"{h + ' us':>17} {'ratio':>6}" for h in heads))
    for n, *values in rows:
        print(f"{n:7d} " + " ".join(f"{v * 1e6:17.2f} {v / b:6.2f}" for v, b in zip(values, base[1:])))
    if args.paper:
        surge_actuator_cost(sizes, args.repeats)


if __name__ == "__main__":
    main()
