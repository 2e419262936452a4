"""``formation-mj`` command line: thin argument parsing around the library."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from formation_mj import metrics, output, plots, simulation
from formation_mj.scene import SceneError, load_scene

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit code 2, no usage dump
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def _progress(t: float, duration: float) -> None:
    """One updating line on a terminal; a line per 10 % in a log."""
    percent = 100 * t / duration
    if sys.stderr.isatty():
        sys.stderr.write(f"\r  t = {t:7.2f} / {duration:.2f} s ({percent:3.0f} %)")
    elif round(percent) % 10 == 0 and round(percent) > 0:
        sys.stderr.write(f"  t = {t:7.2f} / {duration:.2f} s ({percent:3.0f} %)\n")
    sys.stderr.flush()


def _num(value: float | None, fmt: str, unit: str = "", missing: str = "n/a") -> str:
    return missing if value is None else f"{value:{fmt}}{unit}"


def _cmd_run(args: argparse.Namespace) -> int:
    scene = load_scene(args.scene, tuple(args.set))
    out = Path(args.out) if args.out else Path("runs") / f"{Path(args.scene).stem}-{args.plant}"
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SceneError(f"{out}: cannot create output folder: {exc.strerror}") from None
    print(f"running {scene.path} on the {args.plant} plant for {scene.simulation.duration:g} s", file=sys.stderr)
    result = simulation.run(scene, args.plant, progress=None if args.quiet else _progress)
    if not args.quiet and sys.stderr.isatty():
        sys.stderr.write("\n")
    summary = metrics.summarize(result)
    output.write_json(out / "summary.json", summary)
    output.write_npz(out / "trajectory.npz", result.trajectory.arrays())
    plots.plot_paths(result.trajectory, scene.topology, out / "paths.png", title=f"{scene.name}: paths ({args.plant} plant)")
    plots.plot_errors(result.trajectory, out / "errors.png", title=f"{scene.name}: configuration errors ({args.plant} plant)")
    print(f"wrote {out}/summary.json, trajectory.npz, paths.png, errors.png")
    print(
        f"formation settle time: {_num(summary['formation_settle_time_s'], '.2f', ' s', 'never')}; "
        + "; ".join(f"{n}: final error {_num(f['final_position_error_m'], '.2e', ' m')}" for n, f in summary["followers"].items())
        + f"; real-time factor {_num(summary['real_time_factor'], '.1f')}"
    )
    if result.diverged:
        print(f"formation-mj: run diverged: {result.reason} (results so far written to {out})", file=sys.stderr)
        return 1
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="formation-mj", description="Formation-control testbed for underactuated surface vessels.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", help="run one scene and write summary, trajectory and figures")
    run.add_argument("scene", help="scene file (TOML)")
    run.add_argument("--plant", choices=simulation.PLANTS, default="mujoco", help="which plant to simulate (default: mujoco)")
    run.add_argument("--out", help="output folder (default: runs/SCENE-PLANT)")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override a scene key, e.g. --set controller.epsilon=0 (TOML literal)")
    run.add_argument("--quiet", action="store_true", help="no progress line")
    run.set_defaults(func=_cmd_run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except SceneError as exc:
        print(f"formation-mj: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
