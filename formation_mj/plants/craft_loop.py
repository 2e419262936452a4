"""Real craft in the closed loop: each controller's (tau1, tau2) through its craft's allocation.

A controller commands the scaled inputs of the paper's model (tau1 m/s^2, tau2 rad/s^2)
on its nominal model; the craft is asked for the surge force ``m11 tau1`` (N) and yaw
moment ``m33 tau2`` (N m) with that nominal m11 and m33, and no sway force. Its thrusters'
allocation (``dynamics.thrusters.ThrusterSet.allocate``) turns that into shaft-speed
commands, held for the control period, which reach MuJoCo as actuator controls
(``plants.craft``). The plant keeps, per vessel, the time each thruster was saturated and
how far the force and moment the propellers actually gave (their shaft speeds lag) were
from the commanded ones.
"""

from __future__ import annotations

import numpy as np

from formation_mj.config.specs import PlantSpec
from formation_mj.errors import PlantError
from formation_mj.plants.craft import CRAFT_PLANTS, CraftFleet, CraftModelPlant, CraftMujocoPlant

__all__ = ["CraftLoopPlant", "has_crafts"]


def has_crafts(spec: PlantSpec) -> bool:
    """Whether the spec's vessels are crafts (all of them; a mix with the paper's hulls is refused)."""
    if spec.has_crafts and not all(h.craft is not None for h in spec.hulls):
        plain = [h.name for h in spec.hulls if h.craft is None]
        raise PlantError(f"{spec.source}: vessel_types: a fleet of crafts cannot include the paper's hulls yet "
                         f"({', '.join(plain[:3])}{' ...' if len(plain) > 3 else ''}): give every type a craft")
    return spec.has_crafts


class CraftLoopPlant:
    """The ``Plant`` protocol over a fleet of crafts, on the model plant or in MuJoCo.

    ``engine`` ("auto", "native", "python") is where MuJoCo's callback runs (the model
    plant is numpy's); the loop itself, the laws and the allocation run in Python.
    """

    def __init__(self, spec: PlantSpec, kind: str, engine: str = "auto"):
        if kind not in CRAFT_PLANTS:
            raise PlantError(f"{spec.source}: a fleet of crafts runs on the {' or '.join(CRAFT_PLANTS)} plant, "
                             f"not {kind}")
        if spec.integrator != "rk4":
            raise PlantError(f"{spec.source}: simulation.integrator: crafts are integrated with rk4 only")
        self.name = kind
        self.spec = spec
        field = spec.disturbance_field()
        crafts = tuple(h.craft for h in spec.hulls)
        self.environment = spec.environment_field()
        self.fleet = CraftFleet(spec.names, crafts, np.asarray(spec.initial_poses, dtype=float),  # type: ignore[arg-type]
                                np.asarray(spec.initial_velocities, dtype=float), spec.physics_step, spec.current,
                                None if field.empty else field, self.environment)
        self.inner: CraftMujocoPlant | CraftModelPlant
        if kind == "mujoco":
            try:
                self.inner = CraftMujocoPlant(self.fleet, engine=engine)
            except RuntimeError as exc:  # "native" asked for and unavailable here
                raise PlantError(f"{spec.source}: simulation.engine: native engine unavailable: {exc}") from None
            self.engine, self.engine_note = self.inner.engine, self.inner.engine_note
        else:
            self.inner = CraftModelPlant(self.fleet)
            self.engine, self.engine_note = "python", ""
        self._slices = self.fleet.thruster_slices
        self._groups = self.fleet.groups()
        self._per_input = spec.force_per_input  # (N, 2) nominal m11, m33
        n, p = len(crafts), self.fleet.thruster_count
        self._commands = np.zeros(p)
        self.saturated_time = np.zeros(p)  # s each thruster was held at a limit
        self._travel = np.zeros(p)  # sum of |change of shaft command| between periods, rad/s
        self._error_squares = np.zeros((n, 2))  # integral of (applied - commanded)^2 dt, surge N^2 s, yaw (N m)^2 s
        self._error_peak = np.zeros((n, 2))
        self._commanded_squares = np.zeros((n, 2))
        self._sway_peak = np.zeros(n)  # the largest sway force the thrusters gave, N (none asked)
        self._period_total = 0.0

    def __enter__(self) -> "CraftLoopPlant":
        self.inner.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.inner.__exit__(*exc)

    @property
    def time(self) -> float:
        return self.inner.time

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        return self.inner.state()

    def advance(self, tau: np.ndarray, duration: float) -> None:
        """Allocate ``m11 tau1, m33 tau2`` to each craft's thrusters and hold the commands ``duration`` s."""
        wanted = self._per_input * np.asarray(tau, dtype=float)  # (N, 2) surge force N, yaw moment N m
        demand = np.stack([wanted[:, 0], np.zeros(len(wanted)), wanted[:, 1]], axis=1)
        for craft, rows, thrusters in self._groups:
            commands, saturated = craft.thrusters.allocate_many(demand[rows])
            if self._period_total > 0:  # the first command is a start, not activity
                self._travel[thrusters] += np.abs(commands - self._commands[thrusters])
            self._commands[thrusters] = commands
            self.saturated_time[thrusters] += duration * saturated
        self.inner.set_commands(self._commands)
        self.inner.advance_commands(duration)
        applied = self.inner.thrusts()  # (N, 3) at the end of the period
        error = applied[:, [0, 2]] - wanted
        self._error_squares += duration * error**2
        self._commanded_squares += duration * wanted**2
        np.maximum(self._error_peak, np.abs(error), out=self._error_peak)
        np.maximum(self._sway_peak, np.abs(applied[:, 1]), out=self._sway_peak)
        self._period_total += duration

    def thruster_report(self) -> dict[str, dict]:
        """Per vessel: each thruster's saturated time and activity (the mean rate of change of its
        shaft command, rad/s^2: what wears a thruster), and the commanded against the applied surge
        force and yaw moment (RMS commanded, RMS and largest difference, sampled at the end of
        every control period)."""
        span = max(self._period_total, 1e-300)
        out: dict[str, dict] = {}
        for i, (name, craft) in enumerate(zip(self.fleet.names, self.fleet.crafts)):
            rms_commanded = np.sqrt(self._commanded_squares[i] / span)
            rms_error = np.sqrt(self._error_squares[i] / span)
            out[name] = {
                "craft": craft.name,
                "saturated_s": {t: float(s) for t, s in zip(craft.thrusters.names,
                                                            self.saturated_time[self._slices[i]])},
                "shaft_command_rate_rad_s2": {t: float(x / span) for t, x in zip(craft.thrusters.names,
                                                                                 self._travel[self._slices[i]])},
                "rms_commanded_surge_force_n": float(rms_commanded[0]),
                "rms_commanded_yaw_moment_nm": float(rms_commanded[1]),
                "rms_surge_force_error_n": float(rms_error[0]),
                "rms_yaw_moment_error_nm": float(rms_error[1]),
                "max_surge_force_error_n": float(self._error_peak[i, 0]),
                "max_yaw_moment_error_nm": float(self._error_peak[i, 1]),
                "max_sway_force_n": float(self._sway_peak[i]),
            }
        return out
