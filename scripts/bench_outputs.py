"""Time writing a 100-vessel run's folder (issue 18): ``write_run`` without video, and its parts.

    python scripts/bench_outputs.py [--result FILE] [--repeats N] [--json FILE]

Runs ``scenes/fleet_wedge_100.toml`` (100 vessels, 10,001 samples; about 20-60 s) once, or
loads a RunResult pickled earlier with ``--result`` (written there when the file does not
exist yet, so the next call skips the run), then reports the best of ``--repeats`` calls of

- ``write_run`` as a whole (summary, trajectory.npz, scene copy, the four PNG figures), and
- its parts: ``metrics.summarize`` (with ``metrics.separation`` on its own),
  ``output.write_npz`` of the trajectory, the provenance, and each figure,
- and ``nearest_distances`` of the run's poses (built with the Trajectory, not by write_run).

Target: write_run <= 10 s on the project's 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import pickle
import sys
import tempfile
import time
from pathlib import Path

import formation_mj  # noqa: F401  (sets MUJOCO_GL=egl before mujoco is imported)

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "fleet_wedge_100.toml"
TARGET_S = 10.0


def best(function, repeats: int) -> tuple[float, float]:
    """The smallest wall time and the smallest CPU time of this process (s) of ``function()``
    over ``repeats`` calls: on a machine shared with other work the CPU time says what the
    code costs, the wall time what a user waits."""
    walls, cpus = [], []
    for _ in range(repeats):
        start, cpu = time.perf_counter(), time.process_time()
        function()
        walls.append(time.perf_counter() - start)
        cpus.append(time.process_time() - cpu)
    return min(walls), min(cpus)


def load_result(path: str | None):
    """The pickled RunResult at ``path``, or a fresh run (pickled there) if there is none
    or it no longer loads (the classes changed since it was written)."""
    if path and Path(path).is_file():
        try:
            with open(path, "rb") as f:
                return pickle.load(f)
        except (AttributeError, ImportError, EOFError, pickle.UnpicklingError) as exc:
            print(f"{path}: does not load ({exc}): running the scene again", file=sys.stderr)
    result = formation_mj.run(SCENE)
    if path:
        with open(path, "wb") as f:
            pickle.dump(result, f)
    return result


def output_figures(result, repeats: int) -> dict:
    import numpy as np

    from formation_mj.outputs import metrics, output, plots
    from formation_mj.outputs.provenance import provenance
    from formation_mj.outputs.run_folder import write_run

    try:
        from formation_mj.dynamics.geometry import nearest_distances
    except ImportError:  # before issue 18
        from formation_mj.simulation import nearest_distances

    scene, traj = result.scene, result.trajectory
    models = scene.models
    sim = scene.simulation
    options = plots.FigureOptions()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        parts = {
            "write_run": lambda: write_run(result, out / "run", command=["bench_outputs"]),
            "summarize": lambda: metrics.summarize(result),
            "separation": lambda: metrics.separation(traj, sim.safety_distance, sim.control_period),
            "write_npz": lambda: output.write_npz(out / "trajectory.npz", traj.arrays()),
            "provenance": lambda: provenance(result.engine, result.loop, ["bench_outputs"]),
            "plot_paths": lambda: plots.plot_paths(traj, scene.topology, out / "paths.png", options=options),
            "plot_errors": lambda: plots.plot_errors(traj, out / "errors.png", options=options),
            "plot_error_norm": lambda: plots.plot_error_norm(traj, sim.settle_threshold, out / "error_norm.png",
                                                             options=options),
            "plot_inputs": lambda: plots.plot_inputs(traj, np.array([m.inertia.m11 for m in models]),
                                                     np.array([m.inertia.m33 for m in models]), scene.input_limits,
                                                     out / "inputs.png", options=options),
            "nearest_distances": lambda: nearest_distances(traj.poses),
        }
        seconds = {}
        for name, function in parts.items():
            wall, cpu = best(function, repeats)
            seconds[name] = {"wall_s": wall, "cpu_s": cpu}
        return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--result", help="a pickled RunResult of the 100-vessel scene (written here if absent)")
    parser.add_argument("--repeats", type=int, default=2, help="best of this many calls of each (default 2)")
    parser.add_argument("--json", help="write every figure here")
    args = parser.parse_args()
    result = load_result(args.result)
    k, n = result.trajectory.poses.shape[:2]
    figures = {"scene": SCENE.name, "samples": k, "vessels": n, "repeats": args.repeats,
               "seconds": output_figures(result, args.repeats)}
    s = figures["seconds"]
    print(f"{SCENE.name}: {n} vessels, {k} samples; best of {args.repeats}, wall (CPU of this process)")
    print(f"write_run (no video): {s['write_run']['wall_s']:.2f} s ({s['write_run']['cpu_s']:.2f} s) "
          f"(target <= {TARGET_S:g})")
    for name, value in s.items():
        if name != "write_run":
            print(f"  {name}: {value['wall_s']:.3f} s ({value['cpu_s']:.3f} s)")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2) + "\n")
    sys.exit(0)


if __name__ == "__main__":
    main()
