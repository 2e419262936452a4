"""What each part of a run needs to know, read from a scene once.

``run_spec(scene)`` turns a validated scene into three typed, frozen specs, and every later
layer reads only its own:

- ``PlantSpec``: the hulls, the start, the step, the water (the plants, the MJCF
  compiler, the fluid calibration);
- ``ControlSpec``: the nominal models, the links, the leader, the law and its
  parameters, the network's faults, the formation schedule and the control period (the
  network controller, the compiled loop's packer, the Gymnasium environment);
- ``OutputSpec``: what the summaries measure against (settle threshold, safety distance).

``run_spec`` is the one place that reads a Scene for the layers below the loop.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from formation_mj.control.formation import Formation
from formation_mj.config.scene import LeaderSpec, Scene
from formation_mj.control.batch import BatchLaw
from formation_mj.control.interface import FollowerLaw, FollowerSetup
from formation_mj.control.laws import LawSpec, build_laws, follower_setups
from formation_mj.control.network import NetworkFaults
from formation_mj.control.reference import ReferenceOptions
from formation_mj.control.topology import Topology
from formation_mj.dynamics.craft import Craft
from formation_mj.dynamics.current import Current
from formation_mj.environment.exposure import HullExposure
from formation_mj.environment.field import EnvironmentField, ExposedHull
from formation_mj.environment.waves import Sea
from formation_mj.environment.wind import Wind
from formation_mj.dynamics.disturbances import DisturbanceField, DisturbanceSpec
from formation_mj.dynamics.vessel import VesselModel
from formation_mj.errors import ParameterError, PlantError

__all__ = ["HullSpec", "PlantSpec", "ControlSpec", "OutputSpec", "RunSpec", "plant_spec", "control_spec", "run_spec"]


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
        craft: a real craft (its maneuvering model and thrusters), simulated instead of
            ``model`` (``plants.craft_loop``); None for the paper's hulls.
        exposure: a paper hull's exposure to waves and wind (its type's ``[environment]``).
    """

    name: str
    type_name: str
    mjcf: Path
    model: VesselModel
    force_per_input: tuple[float, float]
    limits: tuple[float, float]
    craft: Craft | None = None
    exposure: HullExposure | None = None

    def exposed(self) -> ExposedHull:
        """What the sea and wind see of it."""
        if self.craft is not None:
            return ExposedHull.of_craft(self.craft)
        return ExposedHull.of_paper_hull(self.type_name, self.model, self.exposure)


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
        sea, wind: the irregular sea and the wind, or None.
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
    sea: Sea | None = None
    wind: Wind | None = None

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(h.name for h in self.hulls)

    @property
    def has_crafts(self) -> bool:
        """Whether any vessel is a craft (``HullSpec.craft``; ``plants.craft_loop`` runs those fleets)."""
        return any(h.craft is not None for h in self.hulls)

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

    def environment_field(self) -> EnvironmentField | None:
        """The sea and wind on these hulls (None in calm air and water). Raises PlantError
        where a hull lacks what they need (``ExposedHull``)."""
        if self.sea is None and self.wind is None:
            return None
        exposed = []
        for h in self.hulls:
            try:
                exposed.append(h.exposed())
            except ParameterError as exc:
                raise PlantError(f"{self.source}: vessel {h.name}: {exc}") from None
        try:
            return EnvironmentField(tuple(exposed), self.sea, self.wind, self.seed)
        except ParameterError as exc:
            raise PlantError(f"{self.source}: {exc}") from None


@dataclasses.dataclass(frozen=True)
class ControlSpec:
    """The network of controllers: everything the vessels' computers know, and the radio.

    Attributes:
        source: the scene file, for messages.
        names: every vessel, scene order (leader first).
        models: their nominal models (what the controllers are designed on).
        topology: the links (weights w_ij, offsets d_ij m) and the order followers compute in.
        leader: the leader's schedule and autopilot.
        law: the follower law and its keyword parameters.
        reference: the ``[reference]`` options (Section II-D's feasible reference).
        network: sensor noise and radio faults (with their seed).
        formation: the scheduled shapes and their frame.
        period: control period, s (inputs held this long).
        steps: control periods in the run.
        input_limits: (N, 2) bounds on abs(tau1) m/s^2 and abs(tau2) rad/s^2; inf: none.
    """

    source: str
    names: tuple[str, ...]
    models: tuple[VesselModel, ...]
    topology: Topology
    leader: LeaderSpec
    law: LawSpec
    reference: ReferenceOptions
    network: NetworkFaults
    formation: Formation
    period: float
    steps: int
    input_limits: np.ndarray

    @property
    def duration(self) -> float:
        """s."""
        return self.steps * self.period

    def follower_setups(self) -> dict[str, FollowerSetup]:
        """What each follower knows before it starts, by name, in ``Topology.order``."""
        return follower_setups(self.names, self.models, self.topology, self.period, self.input_limits,
                               self.reference, self.formation)

    def build_laws(self, law: LawSpec | None = None) -> dict[str, FollowerLaw | BatchLaw]:
        """The law (default this spec's) for every follower, by name (``control.laws.build_laws``)."""
        return build_laws(law or self.law, self.follower_setups())


@dataclasses.dataclass(frozen=True)
class OutputSpec:
    """What a run's summary measures against.

    Attributes:
        settle_threshold: formation error below which a follower counts as settled, m.
        safety_distance: hull centres closer than this are a close approach, m.
    """

    settle_threshold: float
    safety_distance: float


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """A scene read once: the plant's, the controllers' and the outputs' specs, and the
    scene's TOML as it ran (``data``: what a run folder's ``scene.toml`` holds)."""

    plant: PlantSpec
    control: ControlSpec
    outputs: OutputSpec
    data: dict[str, Any] = dataclasses.field(default_factory=dict, compare=False, repr=False)


def plant_spec(scene: Scene) -> PlantSpec:
    """The plant side of a scene."""
    q0, v0 = scene.initial_state()
    sim, mj = scene.simulation, scene.mujoco
    hulls = tuple(
        HullSpec(v.name, v.type.name, Path(v.type.mjcf), v.plant_model, (v.model.inertia.m11, v.model.inertia.m33),
                 (v.type.surge_force_limit, v.type.yaw_moment_limit), v.type.craft, v.type.exposure)
        for v in scene.vessels
    )
    return PlantSpec(
        source=scene.path, hulls=hulls, initial_poses=q0, initial_velocities=v0, physics_step=sim.physics_step,
        integrator=sim.integrator, rtol=sim.rtol, atol=sim.atol, disturbances=scene.disturbances, seed=sim.seed,
        current=scene.current, collisions=mj.collisions, fluid_density=mj.fluid_density,
        calibration_speeds=mj.calibration_speeds, sea=scene.sea, wind=scene.wind,
    )


def control_spec(scene: Scene, law: LawSpec | None = None) -> ControlSpec:
    """The controllers' side of a scene, with ``law`` (default the scene's, with its gains)."""
    sim = scene.simulation
    return ControlSpec(
        source=scene.path, names=scene.names, models=scene.models, topology=scene.topology, leader=scene.leader,
        law=scene.law_with_gains(law), reference=scene.reference, network=scene.network,
        formation=scene.formation, period=sim.control_period, steps=sim.control_steps,
        input_limits=scene.input_limits,
    )


def run_spec(scene: Scene, law: LawSpec | None = None) -> RunSpec:
    """A scene read once for a run of ``law`` (default the scene's)."""
    sim = scene.simulation
    return RunSpec(plant_spec(scene), control_spec(scene, law), OutputSpec(sim.settle_threshold, sim.safety_distance),
                   scene.data)
