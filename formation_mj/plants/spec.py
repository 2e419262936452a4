"""What a plant needs to know, and nothing more: the hulls, the start, the step, the water.

The plants (``model``, ``mujoco``, ``mujoco-fluid``), the MJCF compiler and the fluid
calibration take a ``PlantSpec``; the controllers, the leader's schedule and the
network stay in the scene. ``plant_spec(scene)`` is the one place that reads a scene for
the plants.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from formation_mj.config.scene import Scene
from formation_mj.dynamics.current import Current
from formation_mj.dynamics.disturbances import DisturbanceField, DisturbanceSpec
from formation_mj.dynamics.vessel import VesselModel

__all__ = ["HullSpec", "PlantSpec", "plant_spec"]


@dataclasses.dataclass(frozen=True)
class HullSpec:
    """One vessel as the plants see it.

    Attributes:
        name: the vessel's name.
        type_name: its vessel type (the types share a hull file and a fluid calibration).
        mjcf: the hull file.
        model: the simulated model (the type's, scaled by the vessel's plant_scale).
        force_per_input: force and moment per unit scaled input, (N per m/s^2, N m per
            rad/s^2): the *nominal* m11 and m33, with which the controller asks for a force.
        limits: bounds on abs(surge force) (N) and abs(yaw moment) (N m); inf: none.
    """

    name: str
    type_name: str
    mjcf: Path
    model: VesselModel
    force_per_input: tuple[float, float]
    limits: tuple[float, float]


@dataclasses.dataclass(frozen=True)
class PlantSpec:
    """A fleet to simulate.

    Attributes:
        source: where it came from (a scene file), for messages.
        hulls: the vessels, in scene order (leader first).
        initial_poses: (N, 3) world-frame (x m, y m, theta rad).
        initial_velocities: (N, 3) body-frame (vx m/s, vy m/s, omega rad/s).
        physics_step: RK4 step, s.
        integrator, rtol, atol: the model plant's integrator ("rk4" or "adaptive") and the
            latter's tolerances.
        disturbances, seed: the disturbance specs and the seed of their random terms.
        current: the ocean current.
        collisions: hull-hull contacts in the MuJoCo plants.
        fluid_density: mujoco-fluid's water density, kg/m^3.
        calibration_speeds: mujoco-fluid's fit range (abs(vx) m/s, abs(vy) m/s, abs(omega) rad/s).
    """

    source: str
    hulls: tuple[HullSpec, ...]
    initial_poses: np.ndarray
    initial_velocities: np.ndarray
    physics_step: float
    integrator: str
    rtol: float
    atol: float
    disturbances: tuple[DisturbanceSpec, ...]
    seed: int
    current: Current
    collisions: bool
    fluid_density: float
    calibration_speeds: tuple[float, float, float]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(h.name for h in self.hulls)

    @property
    def models(self) -> tuple[VesselModel, ...]:
        """The simulated models."""
        return tuple(h.model for h in self.hulls)

    @property
    def force_per_input(self) -> np.ndarray:
        """(N, 2) nominal (m11, m33)."""
        return np.array([h.force_per_input for h in self.hulls], dtype=float)

    @property
    def force_limits(self) -> np.ndarray:
        """(N, 2) bounds on abs(surge force) N and abs(yaw moment) N m; inf: none."""
        return np.array([h.limits for h in self.hulls], dtype=float)

    @property
    def input_limits(self) -> np.ndarray:
        """(N, 2) bounds on abs(tau1) m/s^2 and abs(tau2) rad/s^2 as the controller commands them."""
        return self.force_limits / self.force_per_input

    @property
    def input_gains(self) -> np.ndarray:
        """(N, 2) simulated acceleration per commanded scaled input: nominal over simulated (m11, m33)."""
        simulated = np.array([[h.model.inertia.m11, h.model.inertia.m33] for h in self.hulls])
        return self.force_per_input / simulated

    def disturbance_field(self) -> DisturbanceField:
        return DisturbanceField(self.names, self.disturbances, self.seed)


def plant_spec(scene: Scene) -> PlantSpec:
    """The plant side of a scene."""
    q0, v0 = scene.initial_state()
    sim, mj = scene.simulation, scene.mujoco
    hulls = tuple(
        HullSpec(v.name, v.type.name, Path(v.type.mjcf), v.plant_model, (v.model.inertia.m11, v.model.inertia.m33),
                 (v.type.surge_force_limit, v.type.yaw_moment_limit))
        for v in scene.vessels
    )
    return PlantSpec(
        source=scene.path, hulls=hulls, initial_poses=q0, initial_velocities=v0, physics_step=sim.physics_step,
        integrator=sim.integrator, rtol=sim.rtol, atol=sim.atol, disturbances=scene.disturbances, seed=sim.seed,
        current=scene.current, collisions=mj.collisions, fluid_density=mj.fluid_density,
        calibration_speeds=mj.calibration_speeds,
    )
