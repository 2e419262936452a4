"""The closed loop: sample the plant, run every controller, hold the inputs, record.

``ClosedLoop`` is the one owner of a run's loop. It builds the plant from the
``PlantSpec`` and the network of controllers from the ``ControlSpec``
(``formation_mj.config.specs``), and then either

- ``run``s the whole scene, recording every control instant: in C (``fleet.c``'s
  ``fm_run``, ``formation_mj.native.loop``) where the plant's forces are native and every
  follower runs the paper's law, otherwise in Python over the plant's (C or Python)
  physics; or
- is stepped one instant at a time (``observe``, ``control``, ``advance``), as the
  Gymnasium environment does.

Both paths share the network, the plant and the record's layout, so a new feature of
the plant or of the network is added once.
"""

from __future__ import annotations

import enum
import time as clock
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from formation_mj.config.specs import RunSpec
from formation_mj.control.batch import BatchLaw
from formation_mj.control.controller import PaperLaw, singularity_message
from formation_mj.control.interface import FollowerLaw
from formation_mj.control.leader import LeaderAutopilot
from formation_mj.control.network import NetworkController
from formation_mj.control.reference import SPEED_SINGULARITY
from formation_mj.errors import ControllerSingularity, LawFailed, ReferenceSingularity
import formation_mj.native.header as header
from formation_mj.plants.base import Plant, PlantDiverged

__all__ = ["ClosedLoop", "LoopOutcome", "NativeStatus", "PLANTS", "build_plant", "native_reason"]

PLANTS = ("mujoco", "mujoco-fluid", "model")


def _status_enum() -> Any:
    """fleet.c's fm_run statuses (fleet.h's FM_STATUS, its one source): OK, WARNING, NONFINITE,
    BAD_INPUT, YAW_SINGULAR, SPEED_SINGULAR; a type checker cannot know the members."""
    return enum.IntEnum("NativeStatus", header.codes("FM_STATUS"))


NativeStatus = _status_enum()


def build_plant(spec: RunSpec, plant: str, engine: str = "auto") -> Plant:
    """The named plant (``PLANTS``) of a run spec (``engine``: see ``plants.mujoco_plant``)."""
    if plant not in PLANTS:
        raise ValueError(f"unknown plant {plant!r} (known: {', '.join(PLANTS)})")
    from formation_mj.plants.craft_loop import CraftLoopPlant, has_crafts

    if has_crafts(spec.plant):  # real craft through their thrusters (docs/vessels.md)
        return CraftLoopPlant(spec.plant, plant, engine)
    if plant == "model":
        from formation_mj.plants.model import ModelPlant

        return ModelPlant(spec.plant)
    from formation_mj.plants.mujoco_plant import MujocoPlant

    return MujocoPlant(spec.plant, fluid=plant == "mujoco-fluid", engine=engine)


class LoopOutcome:
    """What ``ClosedLoop.run`` recorded.

    Attributes:
        record: arrays by name, rows 0 .. kept - 1 valid: ``poses`` (K, N, 3), ``velocities``
            (K, N, 3), ``inputs`` (K, N, 2) and ``extra_<name>`` (K, F, ...).
        kept: rows recorded.
        diverged, reason: whether the run stopped early, and why ("" if it did not).
        wall_time, setup_time: s in the loop, and s building the plant before it.
        loop: "native" (fm_run) or "python".
    """

    def __init__(self, record: dict[str, np.ndarray], kept: int, diverged: bool, reason: str, wall_time: float,
                 setup_time: float, loop: str):
        self.record = {key: value[:kept] for key, value in record.items()}
        self.kept, self.diverged, self.reason = kept, diverged, reason
        self.wall_time, self.setup_time, self.loop = wall_time, setup_time, loop


class ClosedLoop:
    """One run's plant and network of controllers, and the loop between them.

    Args:
        spec: the run (``formation_mj.config.specs.run_spec``).
        plant: a name in ``PLANTS``.
        engine: ``"auto"``, ``"native"`` or ``"python"``: where the plant's forces run.
        laws: followers' laws by name, in place of the spec's law (e.g. an agent's).

    Use as a context manager: entering builds the plant and installs its callbacks.
    """

    def __init__(self, spec: RunSpec, plant: str = "mujoco", *, engine: str = "auto",
                 laws: Mapping[str, FollowerLaw | BatchLaw] | None = None):
        if plant not in PLANTS:
            raise ValueError(f"unknown plant {plant!r} (known: {', '.join(PLANTS)})")
        self.spec, self.plant_name, self.engine_choice = spec, plant, engine
        control = spec.control
        built = spec.control.build_laws() if laws is None else dict(laws)
        # fm_run implements this law alone, on the paper's hulls
        self.paper_only = (laws is None and control.law.factory is PaperLaw
                           and not spec.plant.has_crafts)
        models = dict(zip(control.names, control.models))
        autopilot = LeaderAutopilot(models[control.leader.vessel], control.leader.schedule,
                                    control.leader.autopilot_gain)
        self.network = NetworkController(control.names, control.models, control.topology, autopilot, built,
                                         control.period, control.network, control.formation)
        self.extras = _extra_layout(built, control.topology.order)
        self.plant: Any = None
        self.k = 0  # control instants advanced
        self.setup_time = 0.0

    # -- context ------------------------------------------------------------------------------
    def __enter__(self) -> "ClosedLoop":
        start = clock.perf_counter()
        self.plant = build_plant(self.spec, self.plant_name, self.engine_choice)
        self.plant.__enter__()
        self.setup_time = clock.perf_counter() - start
        return self

    def __exit__(self, *exc) -> None:
        if self.plant is not None:
            self.plant.__exit__(*exc)
        self.plant = None

    @property
    def engine(self) -> str:
        """Where the plant's forces run: "native" or "python"."""
        return getattr(self.plant, "engine", "python")

    @property
    def engine_note(self) -> str:
        return getattr(self.plant, "engine_note", "")

    @property
    def native(self) -> bool:
        """Whether ``run`` runs in C (native forces on a MuJoCo plant, the paper's law everywhere)."""
        return self.engine == "native" and self.paper_only

    @property
    def time(self) -> float:
        return self.k * self.spec.control.period

    # -- one instant at a time -----------------------------------------------------------------
    def observe(self) -> tuple[np.ndarray, np.ndarray]:
        """Poses q (N, 3) and body velocities v (N, 3) now."""
        return self.plant.state()

    def control(self, q: np.ndarray, v: np.ndarray, extras: dict[str, np.ndarray] | None = None) -> np.ndarray:
        """(N, 2) every vessel's input for the instant ``k`` from the state (q, v) (``NetworkController.step``)."""
        return self.network.step(self.time, q, v, extras)

    def advance(self, tau: np.ndarray) -> None:
        """Hold ``tau`` for one control period. Raises PlantDiverged."""
        self.plant.advance(tau, self.spec.control.period)
        self.k += 1

    # -- the whole run -------------------------------------------------------------------------
    def new_record(self) -> dict[str, np.ndarray]:
        """The run's arrays, NaN-filled (``LoopOutcome.record``)."""
        control = self.spec.control
        rows, n, f = control.steps + 1, len(control.names), len(control.topology.order)
        record = {"poses": np.full((rows, n, 3), np.nan), "velocities": np.full((rows, n, 3), np.nan),
                  "inputs": np.full((rows, n, 2), np.nan)}
        for name, (shape, dtype) in self.extras.items():
            record["extra_" + name] = np.full((rows, f) + shape, False if dtype is bool else np.nan, dtype=dtype)
        return record

    def run(self, progress: Callable[[float, float], None] | None = None) -> LoopOutcome:
        """Every control instant of the scene (inside the context), recorded; a run whose state
        or controller blows up stops there with ``diverged`` and the reason."""
        if self.plant is None:
            raise RuntimeError("use the loop as a context manager: with ClosedLoop(...) as loop")
        record = self.new_record()
        steps = self.spec.control.steps
        every = max(1, steps // 100)
        start = clock.perf_counter()
        if self.native:
            diverged, reason, k = self._run_native(record, every, progress)
        else:
            diverged, reason, k = self._run_python(record, every, progress)
        wall = clock.perf_counter() - start
        kept = k + 1 if not diverged else max(k, 1)
        if progress is not None:  # where it ended: the whole run, or where it stopped
            progress((kept - 1) * self.spec.control.period, self.spec.control.duration)
        return LoopOutcome(record, kept, diverged, reason, wall, self.setup_time, "native" if self.native else "python")

    def _run_python(self, rec, every, progress) -> tuple[bool, str, int]:
        """Returns ``(diverged, reason, k)`` with rows ``0 .. kept - 1`` valid."""
        control = self.spec.control
        steps, period = control.steps, control.period
        extras = {name: rec["extra_" + name] for name in self.extras}
        poses, velocities, inputs = rec["poses"], rec["velocities"], rec["inputs"]
        k = 0
        for k in range(self.k, steps + 1):
            t = k * period
            q, v = self.plant.state()
            poses[k], velocities[k] = q, v
            row = {name: array[k] for name, array in extras.items()}
            try:
                tau = self.network.step(t, q, v, row)
            except (ControllerSingularity, ReferenceSingularity, LawFailed) as exc:
                return True, f"t = {t:.3f} s: {exc}", k
            inputs[k] = tau
            if not np.all(np.isfinite(tau)):
                return True, f"t = {t:.3f} s: non-finite control input", k
            if k == steps:
                break
            try:
                self.advance(tau)
            except PlantDiverged as exc:
                return True, str(exc), k + 1
            if progress is not None and k % every == 0:
                progress(t, control.duration)
        return False, "", k

    def _run_native(self, rec, every, progress) -> tuple[bool, str, int]:
        """The paper's loop in C, in chunks of ``every`` instants (for progress)."""
        from formation_mj.native.loop import CompiledLoop

        control = self.spec.control
        steps, period = control.steps, control.period
        f = len(control.topology.order)
        record = {"poses": rec["poses"], "velocities": rec["velocities"], "inputs": rec["inputs"],
                  "z": rec["extra_z"], "errors": rec["extra_errors"], "references": np.full((steps + 1, f, 3), np.nan),
                  "psi": rec["extra_psi"], "low_speed": rec["extra_low_speed"],
                  "sway_residual": rec["extra_sway_residual"]}
        loop = CompiledLoop(control, self.plant, record)
        for k0 in range(0, steps + 1, every):
            k1 = min(k0 + every, steps + 1)
            status, k, cross, problem = loop.run(k0, k1, steps)
            self.k = min(k, steps)
            if status:  # rows 0 .. k are valid after a plant problem, 0 .. k - 1 after a controller's
                plant_problem = status in (NativeStatus.WARNING, NativeStatus.NONFINITE)
                return True, native_reason(status, k * period, cross, problem), k + 1 if plant_problem else k
            if progress is not None and k1 <= steps:
                progress((k1 - 1) * period, control.duration)
        return False, "", steps


def native_reason(status: int, t: float, detail: float, problem: str) -> str:
    """Why fleet.c stopped (a ``NativeStatus`` other than OK) at time t, s: the plant's
    ``problem`` for a plant status, else the controller's, with ``detail`` (fm_run's number)."""
    if status in (NativeStatus.WARNING, NativeStatus.NONFINITE):
        return problem
    if status == NativeStatus.YAW_SINGULAR:
        return f"t = {t:.3f} s: {singularity_message(detail)}"
    if status == NativeStatus.SPEED_SINGULAR:
        return f"t = {t:.3f} s: {SPEED_SINGULARITY}"
    return f"t = {t:.3f} s: non-finite control input"


def _extra_layout(laws: Mapping[str, FollowerLaw | BatchLaw], order: tuple[str, ...]) -> dict[str, tuple[tuple, type]]:
    """The extras recorded: those every follower's law declares, with shape and type."""
    if not order:
        return {}
    declared = [type(laws[name]) for name in order]
    first = declared[0]
    if any(kind is not first for kind in declared):  # mixed laws (e.g. an agent among them): none recorded
        return {}
    return {name: (tuple(shape), first.EXTRA_TYPES.get(name, float)) for name, shape in first.EXTRAS.items()}
