"""Scene files: TOML (read with the standard library) describing one formation run.

Every key, its type and unit are listed in docs/scenes.md. Loading is strict:
an unknown key, a wrong type, a missing required key, a non-finite number, an unknown
vessel or an invalid topology raises ``SceneError`` whose message names the file, the
key and the problem on one line.

Every scene key reaches its dataclass field by name through one table, ``KEYS`` (dataclass ->
scene key -> ``Key``: the field, the TOML type, the default and the unit conversion), and
each object is built with keyword arguments; a ``ParameterError`` of a field is reported
against the scene key that set it through the same table. Keys that choose a class or hold
a sub-table (``controller.law``/``parameters``, ``vessel_types.*.damping``, ``plant_scale``,
``leader.segments``, ``formation.shapes``/``slots_m``) are read where they are used.
"""

from __future__ import annotations

import copy
import dataclasses
import enum
import math
import re
import tomllib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from formation_mj.config.craft_file import load_craft, read_exposure
from formation_mj.config.hull import check_craft_hull, check_hull
from formation_mj.config.environment_tables import read_sea, read_wind
from formation_mj.config.toml_table import TomlTable
from formation_mj.control.controller import Gains, PaperLaw
from formation_mj.control.formation import Formation, Shape
from formation_mj.control.batch import BatchLaw
from formation_mj.control.interface import FollowerLaw, FollowerSetup
from formation_mj.control.laws import LawSpec, UnloadedLaw, build_laws, follower_setups, resolve_law
from formation_mj.control.leader import LeaderSchedule, Segment
from formation_mj.control.network import NetworkFaults
from formation_mj.control.reference import ReferenceOptions
from formation_mj.control.topology import Link, Topology, TopologyError
from formation_mj.dynamics.craft import Craft
from formation_mj.dynamics.current import Current
from formation_mj.environment.exposure import HullExposure
from formation_mj.environment.field import ExposedHull
from formation_mj.environment.waves import Sea
from formation_mj.environment.wind import Wind
from formation_mj.dynamics.disturbances import DisturbanceSpec
from formation_mj.dynamics.vessel import Inertia, LinearDamping, ParameterError, PowerDamping, VesselModel
from formation_mj.errors import SceneError

__all__ = [
    "KEYS",
    "Key",
    "LeaderSpec",
    "MujocoSettings",
    "Scene",
    "SceneError",
    "TomlTable",
    "Simulation",
    "VesselSpec",
    "VesselType",
    "gains_scene_keys",
    "load_scene",
    "parse_scene",
    "read_scene_data",
    "set_key",
]

INTEGRATORS = ("rk4", "adaptive")
MAX_FILE_BYTES = 16 * 2**20  # a scene or campaign file
MAX_LITERAL = 1000  # characters of one --set value
MAX_TRAJECTORY_BYTES = 8 * 2**30  # what one run may record in memory (Scene.record_bytes)
MAX_SUBSTEPS = 1_000_000  # physics steps per control period
MAX_CONTROL_STEPS = 100_000_000  # control periods in one run
ENGINES = ("auto", "native", "python")  # formation_mj.plants.mujoco_plant
GAIN_KEYS = ("lambda1", "lambda2", "lambda3", "k1", "k2", "k3")  # required: the paper's gains
LAW_KEYS = ("epsilon", "psi_ratio_bound", "yaw_gain_bound", "sway_gain", "slope_scale", "target_bound")


@dataclasses.dataclass(frozen=True)
class Simulation:
    """Durations, steps and integrator of a run."""

    duration: float  # s
    physics_step: float  # s
    control_period: float  # s, a whole multiple of physics_step
    integrator: str = "rk4"  # "rk4" or "adaptive" (model plant)
    rtol: float = 1e-10  # adaptive relative tolerance
    atol: float = 1e-12  # adaptive absolute tolerance
    seed: int = 0  # seeds the random disturbances
    settle_threshold: float = 0.05  # formation error below which a follower counts as settled, m
    engine: str = "auto"  # MuJoCo plants: "auto", "native" (C loop) or "python" (reference)
    safety_distance: float = 0.4  # m between hull centres: closer is a close approach (summary)

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return round(self.control_period / self.physics_step)

    @property
    def control_steps(self) -> int:
        return round(self.duration / self.control_period)


@dataclasses.dataclass(frozen=True)
class VesselType:
    """A vessel type: the paper's model, its MJCF hull and optional actuator limits.

    With ``craft`` the plants simulate the craft (its maneuvering model through its
    thrusters) and ``model`` is only the controller's nominal model of it."""

    name: str
    model: VesselModel
    mjcf: Path  # hull MJCF, resolved against the scene file's folder
    surge_force_limit: float = math.inf  # |m11 tau1| limit, N (inf: none)
    yaw_moment_limit: float = math.inf  # |m33 tau2| limit, N m (inf: none)
    craft: Craft | None = None  # a real craft (Fossen's model, thrusters): simulated instead of ``model``
    exposure: HullExposure | None = None  # a paper hull's [environment] (a craft's is its craft file's)

    @property
    def input_limits(self) -> np.ndarray:
        """Limits on the scaled inputs (tau1 m/s^2, tau2 rad/s^2), shape (2,)."""
        m = self.model.inertia
        return np.array([self.surge_force_limit / m.m11, self.yaw_moment_limit / m.m33])


@dataclasses.dataclass(frozen=True)
class VesselSpec:
    """One vessel of the scene and its initial state."""

    name: str
    type: VesselType
    position: tuple[float, float]  # m
    heading: float  # rad
    velocity: tuple[float, float, float]  # body frame (m/s, m/s, rad/s)
    plant_model: VesselModel  # what the plants simulate: the type's model scaled by plant_scale

    @property
    def model(self) -> VesselModel:
        """The nominal model the controller and the broadcasts use."""
        return self.type.model


@dataclasses.dataclass(frozen=True)
class MujocoSettings:
    """Options of the MuJoCo plants."""

    collisions: bool = False  # hull-hull contacts
    fluid_density: float = 1000.0  # mujoco-fluid water density, kg/m^3
    calibration_speeds: tuple[float, float, float] = (1.2, 0.4, 1.5)  # fit range |vx| m/s, |vy| m/s, |omega| rad/s
    # (the viscosity is fitted with the drag: formation_mj.plants.fluid)


@dataclasses.dataclass(frozen=True)
class LeaderSpec:
    vessel: str
    schedule: LeaderSchedule
    autopilot_gain: float  # 1/s


@dataclasses.dataclass(frozen=True)
class Scene:
    """A validated scene."""

    path: str
    name: str
    description: str
    simulation: Simulation
    gains: Gains
    reference: ReferenceOptions
    vessels: tuple[VesselSpec, ...]
    topology: Topology
    leader: LeaderSpec
    disturbances: tuple[DisturbanceSpec, ...]
    mujoco: MujocoSettings
    network: NetworkFaults = NetworkFaults()  # sensor noise and radio faults
    current: Current = Current()  # ocean current field
    sea: Sea | None = None  # [sea]: the irregular sea
    wind: Wind | None = None  # [wind]: mean wind and gusts
    overrides: tuple[str, ...] = ()  # the --set KEY=VALUE assignments applied on top of the file
    law: LawSpec = LawSpec("paper", PaperLaw)  # [controller] law and its parameters
    formation: Formation = Formation()  # [formation]: frame and scheduled shapes
    # the parsed TOML the scene was built from, overrides applied (what a run folder copies)
    data: dict = dataclasses.field(default_factory=dict, compare=False, repr=False)

    def law_with_gains(self, spec: LawSpec | None = None) -> LawSpec:
        """A law (default the scene's) as it runs here: the paper's law takes the scene's gains
        unless ``spec.parameters`` names ``gains``."""
        spec = spec or self.law
        if spec.factory is PaperLaw and "gains" not in spec.parameters:
            return dataclasses.replace(spec, parameters={**spec.parameters, "gains": self.gains})
        return spec

    def build_laws(self, spec: LawSpec | None = None) -> dict[str, FollowerLaw | BatchLaw]:
        """The law (default the scene's) for every follower, by name (``control.laws.build_laws``)."""
        return build_laws(self.law_with_gains(spec), self.follower_setups())

    def follower_setups(self) -> dict[str, FollowerSetup]:
        """What each follower knows before it starts (``FollowerSetup``), by name, in ``Topology.order``."""
        return follower_setups(self.names, self.models, self.topology, self.simulation.control_period,
                               self.input_limits, self.reference, self.formation)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.vessels)

    @property
    def models(self) -> tuple[VesselModel, ...]:
        """Nominal models (the controllers')."""
        return tuple(v.model for v in self.vessels)

    @property
    def plant_models(self) -> tuple[VesselModel, ...]:
        """Simulated models (differ from the nominal ones by each vessel's plant_scale)."""
        return tuple(v.plant_model for v in self.vessels)

    @property
    def input_limits(self) -> np.ndarray:
        """Bounds on each vessel's |tau1| (m/s^2) and |tau2| (rad/s^2), shape (N, 2); inf = none."""
        return np.array([v.type.input_limits for v in self.vessels])

    @property
    def record_bytes(self) -> int:
        """Memory the run's trajectory takes (simulation.Trajectory), bytes."""
        n, f = len(self.vessels), len(self.topology.order)
        return (self.simulation.control_steps + 1) * (8 * (3 + 3 + 2) * n + n + 8 * (3 + 3 + 3 + 1) * f + f)

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Initial poses q0 (N, 3) and body velocities v0 (N, 3)."""
        q0 = np.array([[*v.position, v.heading] for v in self.vessels], dtype=float)
        v0 = np.array([v.velocity for v in self.vessels], dtype=float)
        return q0, v0


class _Default(enum.Enum):
    """A ``Key`` default that is not a value."""

    REQUIRED = "required"  # the key must be given
    KEEP = "keep"  # when the key is absent, the field keeps its dataclass default


REQUIRED, KEEP = _Default.REQUIRED, _Default.KEEP


@dataclasses.dataclass(frozen=True)
class Unit:
    """From a scene key's value to its field's value (``to_field``) and back (``to_scene``)."""

    to_field: Callable[[Any], Any]
    to_scene: Callable[[Any], Any]


def _same(value: Any) -> Any:
    return value


SAME = Unit(_same, _same)
DEGREES = Unit(math.radians, math.degrees)  # the key in degrees, the field in radians
ROWS = Unit(lambda g: (g[:2], g[2:]), lambda m: [*m[0], *m[1]])  # [a, b, c, d] <-> ((a, b), (c, d))


@dataclasses.dataclass(frozen=True)
class Key:
    """How one scene key sets one field of a dataclass."""

    field: str  # the field's name
    kind: str  # the TOML type (_check): "str", "bool", "int", "float" or "vec<n>" (n numbers)
    default: Any = REQUIRED  # used when absent, in the key's unit; or REQUIRED, or KEEP
    positive: bool = False  # the value must be > 0
    unit: Unit = SAME  # the key's unit to the field's


# Scene key -> Key, per dataclass, in the order the keys are read (which error comes first).
# Units are in the keys' names (docs/scenes.md) and in the dataclasses' field comments.
KEYS: dict[type, dict[str, Key]] = {
    Scene: {"name": Key("name", "str"), "description": Key("description", "str", "")},
    Simulation: {
        "duration_s": Key("duration", "float", positive=True),
        "physics_step_s": Key("physics_step", "float", positive=True),
        "control_period_s": Key("control_period", "float", positive=True),
        "integrator": Key("integrator", "str", KEEP),
        "rtol": Key("rtol", "float", KEEP, positive=True),
        "atol": Key("atol", "float", KEEP, positive=True),
        "seed": Key("seed", "int", KEEP),
        "settle_threshold_m": Key("settle_threshold", "float", KEEP, positive=True),
        "engine": Key("engine", "str", KEEP),
        "safety_distance_m": Key("safety_distance", "float", KEEP, positive=True),
    },
    Gains: {  # [controller]; the paper's gains are required by its law only (parse_scene)
        **{k: Key(k, "float") for k in GAIN_KEYS},
        "yaw_law": Key("yaw_law", "str", KEEP),
        **{k: Key(k, "float", KEEP) for k in LAW_KEYS},
        "target_filter_s": Key("target_filter", "float", KEEP),
    },
    ReferenceOptions: {
        "low_speed": Key("low_speed", "str"),
        "speed_scale_m_s": Key("speed_scale", "float"),
        "initial_heading": Key("initial_heading", "str"),
        "max_yaw_rate_rad_s": Key("max_yaw_rate", "float", KEEP),
    },
    VesselType: {  # [vessel_types.NAME], with Inertia and the damping; mjcf is resolved against the scene's folder
        "mjcf": Key("mjcf", "str"),
        "surge_force_limit_n": Key("surge_force_limit", "float", KEEP, positive=True),
        "yaw_moment_limit_nm": Key("yaw_moment_limit", "float", KEEP, positive=True),
    },
    Inertia: {k: Key(k, "float") for k in ("m11", "m22", "m33")},
    LinearDamping: {k: Key(k, "float") for k in ("d11", "d22", "d33")},
    PowerDamping: {k: Key(k, "float") for k in ("d11", "d22", "d33", "alpha11", "alpha22", "alpha33")},
    VesselSpec: {  # [[vessels]]; type names a vessel type
        "name": Key("name", "str"),
        "type": Key("type", "str"),
        "position_m": Key("position", "vec2"),
        "heading_deg": Key("heading", "float", unit=DEGREES),
        "velocity": Key("velocity", "vec3", (0.0, 0.0, 0.0)),
    },
    LeaderSpec: {
        "vessel": Key("vessel", "str"),
        "autopilot_gain_per_s": Key("autopilot_gain", "float", positive=True),
    },
    LeaderSchedule: {"transition_s": Key("transition", "float", positive=True)},  # [leader]
    Segment: {  # [[leader.segments]]
        "duration_s": Key("duration", "float", positive=True),
        "surge_speed_m_s": Key("surge_speed", "float"),
        "yaw_rate_deg_s": Key("yaw_rate", "float", unit=DEGREES),
    },
    Formation: {"frame": Key("frame", "str", KEEP), "transition_s": Key("transition", "float", KEEP)},
    Shape: {"start_s": Key("start", "float"), "name": Key("name", "str", KEEP)},  # [[formation.shapes]]
    Link: {  # [[links]]; with [formation] shapes the offset comes from the first shape's slots
        "follower": Key("follower", "str"),
        "neighbour": Key("neighbour", "str"),
        "weight": Key("weight", "float"),
        "offset_m": Key("offset", "vec2"),
    },
    DisturbanceSpec: {  # [[disturbances]]
        "vessel": Key("vessel", "str"),
        "axis": Key("axis", "str"),
        "kind": Key("kind", "str"),
        "bound": Key("bound", "float"),
        "frequency_hz": Key("frequency_hz", "float", KEEP),
        "phase_deg": Key("phase", "float", KEEP, unit=DEGREES),
        "start_s": Key("start", "float", KEEP),
        "duration_s": Key("duration", "float", KEEP),
    },
    MujocoSettings: {
        "collisions": Key("collisions", "bool", KEEP),
        "fluid_density_kg_m3": Key("fluid_density", "float", KEEP, positive=True),
        "calibration_speeds": Key("calibration_speeds", "vec3", KEEP),
    },
    NetworkFaults: {  # the seed is simulation.seed
        "position_noise_m": Key("position_noise", "float", KEEP),
        "velocity_noise_m_s": Key("velocity_noise", "float", KEEP),
        "delay_steps": Key("delay_steps", "int", KEEP),
        "loss_probability": Key("loss_probability", "float", KEEP),
    },
    Current: {
        "velocity_m_s": Key("velocity", "vec2", KEEP),
        "gradient_per_s": Key("gradient", "vec4", KEEP, unit=ROWS),
        "amplitude_m_s": Key("amplitude", "vec2", KEEP),
        "period_s": Key("period", "float", KEEP),
    },
}
SCALABLE = ("m11", "m22", "m33", "d11", "d22", "d33")
# [vessels.plant_scale]: factor on the nominal model's Inertia or damping field of the same name
PLANT_SCALE_KEYS = {k: Key(k, "float", 1.0, positive=True) for k in SCALABLE}
# [vessel_types.NAME] damping -> its class
DAMPING: dict[str, type[LinearDamping] | type[PowerDamping]] = {"linear": LinearDamping, "power": PowerDamping}


def gains_scene_keys(gains: Gains) -> dict[str, object]:
    """The ``[controller]`` keys that set ``gains``: scene key -> value in the key's unit (the
    inverse of reading them, through ``KEYS[Gains]``: e.g. ``target_filter`` is ``target_filter_s``)."""
    return {name: key.unit.to_scene(getattr(gains, key.field)) for name, key in KEYS[Gains].items()}


T = TypeVar("T")


def _read(table: TomlTable, keys: Mapping[str, Key], defaults: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The fields that ``keys`` set from ``table``: field name -> value in the field's unit
    (an absent KEEP key sets none); ``defaults`` replaces some keys' defaults, by scene key."""
    fields: dict[str, Any] = {}
    for name, key in keys.items():
        default = (defaults or {}).get(name, key.default)
        if default is KEEP and name not in table.data:
            continue
        value = table.get(name, key.kind, dataclasses.MISSING if isinstance(default, _Default) else default)
        if key.positive and not value > 0:
            raise table.error(f"must be positive, got {value!r}", name)
        fields[key.field] = key.unit.to_field(value)
    return fields


def _scene_key(keys: Mapping[str, Key], field: str | None) -> str | None:
    """The scene key of ``keys`` that sets ``field`` (a field's name, or already its scene key)."""
    return next((name for name, key in keys.items() if field in (name, key.field)), None)


def _build(table: TomlTable, factory: type[T], fields: Mapping[str, Any], name: str | None = None) -> T:
    """``factory(**fields)``, a validating constructor. Its ParameterError is reported against
    the scene key that set the field (through ``KEYS[factory]``, else a key of that name read
    from ``table``, e.g. ``shapes``), or with its field against ``name`` or the table."""
    try:
        return factory(**fields)
    except ParameterError as exc:
        key = _scene_key(KEYS.get(factory, {}), exc.field) or (exc.field if exc.field in table.used else None)
        if name is None and key:
            raise table.error(exc.problem, key) from None
        raise table.error(str(exc), name) from None
    except TopologyError as exc:
        raise table.error(str(exc), name) from None


def _simulation(top: TomlTable) -> Simulation:
    t = top.table("simulation")
    sim = _build(t, Simulation, _read(t, KEYS[Simulation]))
    t.finish()
    if sim.seed < 0:
        raise t.error(f"must be >= 0, got {sim.seed!r}", "seed")
    if sim.engine not in ENGINES:
        raise t.error(f"must be one of {', '.join(ENGINES)}, got {sim.engine!r}", "engine")
    if sim.integrator not in INTEGRATORS:
        raise t.error(f"must be one of {', '.join(INTEGRATORS)}, got {sim.integrator!r}", "integrator")
    ratio = sim.control_period / sim.physics_step
    if not ratio <= MAX_SUBSTEPS:
        raise t.error(f"more than {MAX_SUBSTEPS} physics steps per control period ({ratio:.3g})", "physics_step_s")
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise t.error(
            f"control period {sim.control_period} s is not a whole multiple of physics_step_s = {sim.physics_step} s",
            "control_period_s",
        )
    steps = sim.duration / sim.control_period
    if not steps <= MAX_CONTROL_STEPS:
        raise t.error(f"more than {MAX_CONTROL_STEPS} control periods ({steps:.3g})", "duration_s")
    if abs(steps - round(steps)) > 1e-9 * steps:
        raise t.error(
            f"duration {sim.duration} s is not a whole multiple of control_period_s = {sim.control_period} s",
            "duration_s",
        )
    return sim


TYPE_NAME = re.compile(r"[A-Za-z0-9_-]{1,64}")


def _vessel_types(top: TomlTable, folder: Path) -> dict[str, VesselType]:
    types = top.table("vessel_types")
    out = {}
    for name in list(types.data):
        if not TYPE_NAME.fullmatch(name):
            raise types.error(f"a vessel type's name is 1 to 64 letters, digits, '_' and '-' (it names its hull's "
                              f"copy in a run folder), got {name!r}", name)
        t = types.table(name)
        craft = _craft(t, folder)
        if craft is not None and "damping" not in t.data:  # the nominal model: the craft's (docs/vessels.md)
            given = [k for k in ("m11", "m22", "m33", "d11", "d22", "d33") if k in t.data]
            if given:
                raise t.error("a craft's nominal model takes damping and all of m11, m22, m33 and its damping "
                              "coefficients, or none of them (then the craft's own diagonal)", given[0])
            model = craft.nominal
        else:
            damping = t.get("damping", "str")
            inertia = _build(t, Inertia, _read(t, KEYS[Inertia]))
            if damping not in DAMPING:
                raise t.error(f"must be 'linear' or 'power', got {damping!r}", "damping")
            damp: LinearDamping | PowerDamping = _build(t, DAMPING[damping], _read(t, KEYS[DAMPING[damping]]))
            model = _build(t, VesselModel, {"inertia": inertia, "damping": damp})
        fields = _read(t, KEYS[VesselType], {"mjcf": str(craft.mjcf)} if craft is not None else None)
        if craft is not None:
            for key in ("surge_force_limit_n", "yaw_moment_limit_nm"):
                if key in t.data:
                    raise t.error("a craft's limits are its thrusters' (its craft file)", key)
        fields["mjcf"] = mjcf = (folder / fields["mjcf"]).resolve()
        if not mjcf.is_file():
            raise t.error(f"MJCF file not found: {mjcf}", "mjcf")
        problem = check_hull(mjcf) if craft is None else check_craft_hull(mjcf)  # the naming contract (config/hull.py)
        if problem:
            raise t.error(problem, "mjcf")
        if craft is not None and "environment" in t.data:
            raise t.error("a craft's exposure to waves and wind is its craft file's [environment]", "environment")
        exposure = read_exposure(t) if craft is None else None
        try:
            ExposedHull.of_paper_hull(name, model, exposure)  # its wave loads' damping is defined
        except ParameterError as exc:
            raise t.error(exc.problem, "environment") from None
        t.finish()
        out[name] = VesselType(name=name, model=model, craft=craft, exposure=exposure, **fields)
    if not out:
        raise types.error("at least one vessel type is required")
    return out


def _craft(table: TomlTable, folder: Path) -> Craft | None:
    """``craft``: a shipped craft's name (``otter``) or a craft file, relative to the scene's folder."""
    if "craft" not in table.data:
        return None
    value = table.get("craft", "str")
    path = folder / value
    try:
        return load_craft(path if value.endswith(".toml") or "/" in value else value)
    except SceneError as exc:
        raise table.error(str(exc), "craft") from None


def _scaled(table: TomlTable, model: VesselModel) -> VesselModel:
    """The model with its inertia and damping fields multiplied by the ``plant_scale`` factors."""
    factors = _read(table, PLANT_SCALE_KEYS)
    if all(f == 1.0 for f in factors.values()):
        return model

    def scaled(part: Any) -> Any:
        fields = {f.name: getattr(part, f.name) * factors.get(f.name, 1.0) for f in dataclasses.fields(part)}
        return _build(table, type(part), fields)

    return VesselModel(inertia=scaled(model.inertia), damping=scaled(model.damping))


def _mujoco(top: TomlTable) -> MujocoSettings:
    t = top.table("mujoco", required=False)
    settings = _build(t, MujocoSettings, _read(t, KEYS[MujocoSettings]))
    if not all(1e-3 <= x <= 100.0 for x in settings.calibration_speeds):  # the fit needs the drag to be measurable
        raise t.error(f"must be three speeds between 0.001 and 100 (m/s, m/s, rad/s), got "
                      f"{list(settings.calibration_speeds)}", "calibration_speeds")
    t.finish()
    return settings


def _vessels(top: TomlTable, types: dict[str, VesselType]) -> tuple[VesselSpec, ...]:
    specs: list[VesselSpec] = []
    for t in top.tables("vessels"):
        fields = _read(t, KEYS[VesselSpec])
        name, type_name = fields["name"], fields["type"]
        if not name or not name.isprintable() or "/" in name:  # it prefixes MuJoCo names and labels figures
            raise t.error(f"must be a non-empty printable name without '/', got {name!r}", "name")
        if type_name not in types:
            raise t.error(f"unknown vessel type {type_name!r} (known: {', '.join(sorted(types))})", "type")
        if name in {s.name for s in specs}:
            raise t.error(f"duplicate vessel name {name!r}", "name")
        fields["type"] = types[type_name]
        scale = t.table("plant_scale", required=False)
        if scale.data and types[type_name].craft is not None:
            raise t.error("a craft is simulated from its craft file: change that, not plant_scale", "plant_scale")
        specs.append(VesselSpec(**fields, plant_model=_scaled(scale, types[type_name].model)))
        scale.finish()
        t.finish()
    if len(specs) < 2:
        raise top.error("a scene needs a leader and at least one follower", "vessels")
    return tuple(specs)


def _leader(top: TomlTable, vessels: tuple[VesselSpec, ...]) -> LeaderSpec:
    t = top.table("leader")
    spec = _read(t, KEYS[LeaderSpec])
    initial = {v.name: v.velocity for v in vessels}
    if spec["vessel"] not in initial:
        raise t.error(f"unknown vessel {spec['vessel']!r}", "vessel")
    schedule = _read(t, KEYS[LeaderSchedule])
    segments = []
    for s in t.tables("segments"):
        segments.append(_build(s, Segment, _read(s, KEYS[Segment])))
        if segments[-1].duration < schedule["transition"]:
            raise s.error(f"must be >= transition_s = {schedule['transition']} s, got {segments[-1].duration!r}",
                          "duration_s")
        s.finish()
    t.finish()
    vx, _, omega = initial[spec["vessel"]]  # the first segment ramps from the leader's initial motion
    schedule.update(segments=tuple(segments), start_speed=vx, start_yaw_rate=omega)
    return LeaderSpec(**spec, schedule=_build(t, LeaderSchedule, schedule, "segments"))


def _formation(top: TomlTable, names: tuple[str, ...], leader: str) -> Formation:
    """[formation]: the frame, and optionally scheduled shapes of slots relative to the leader."""
    t = top.table("formation", required=False)
    fields = _read(t, KEYS[Formation])
    shapes = []
    for k, s in enumerate(t.tables("shapes", required=False)):
        slots_table = s.table("slots_m")
        slots: dict[str, tuple[float, float]] = {leader: (0.0, 0.0)}
        for name in slots_table.data:
            if name not in names:
                raise slots_table.error(f"unknown vessel {name!r}", name)
            if name == leader:
                raise slots_table.error("the leader's slot is (0, 0) by definition: leave it out", name)
            slots[name] = slots_table.get(name, "vec2")
        missing = [n for n in names if n not in slots]
        if missing:
            raise slots_table.error(f"every follower needs a slot: missing {', '.join(missing)}")
        defaults = {"name": f"shape {k}", **({"start_s": 0.0} if k == 0 else {})}
        shapes.append(Shape(slots=slots, **_read(s, KEYS[Shape], defaults)))
        s.finish()
    formation = _build(t, Formation, {**fields, "shapes": tuple(shapes)})
    t.finish()
    return formation


def _topology(top: TomlTable, names: tuple[str, ...], leader: str, formation: Formation) -> Topology:
    links = []
    for t in top.tables("links"):
        fields = _read(t, KEYS[Link], {"offset_m": KEEP} if formation.shapes else None)
        for role in ("follower", "neighbour"):
            if fields[role] not in names:
                raise t.error(f"unknown vessel {fields[role]!r}", role)
        if formation.shapes:  # the offsets are the first shape's slots' differences
            if "offset_m" in t.data:
                raise t.error("the offsets come from [formation] shapes: leave offset_m out", "offset_m")
            first, follower, neighbour = formation.shapes[0].slots, fields["follower"], fields["neighbour"]
            fields["offset"] = (first[follower][0] - first[neighbour][0], first[follower][1] - first[neighbour][1])
        t.finish()
        links.append(Link(**fields))
    ordered = (leader,) + tuple(n for n in names if n != leader)
    try:
        return Topology(vessels=ordered, leader=leader, links=tuple(links))
    except TopologyError as exc:
        if exc.link is None:
            raise top.error(str(exc), "links") from None
        key = _scene_key(KEYS[Link], exc.field)
        raise top.error(str(exc), f"links[{exc.link}]" + (f".{key}" if key else "")) from None


def _disturbances(top: TomlTable, names: set[str]) -> tuple[DisturbanceSpec, ...]:
    out = []
    for t in top.tables("disturbances", required=False):
        fields = _read(t, KEYS[DisturbanceSpec])
        if fields["vessel"] not in names:
            raise t.error(f"unknown vessel {fields['vessel']!r}", "vessel")
        out.append(_build(t, DisturbanceSpec, fields))
        t.finish()
    return tuple(out)


def parse_scene(data: dict, file: str, *, force: bool = False, laws: bool = True) -> Scene:
    """Validate a parsed TOML document; ``file`` is used in error messages; ``force`` lifts
    the memory limit of the run's trajectory (MAX_TRAJECTORY_BYTES). ``laws=False`` imports
    no law code (the law is an ``UnloadedLaw`` of its name): for drawing recorded poses."""
    top = TomlTable(file, "", data)
    head = _read(top, KEYS[Scene])
    simulation = _simulation(top)
    c = top.table("controller")
    law_name = c.get("law", "str", "paper")
    # The paper's law requires its gains; other laws ignore them (absent, Gains' defaults).
    gains = _build(c, Gains, _read(c, KEYS[Gains], None if law_name == "paper" else dict.fromkeys(GAIN_KEYS, KEEP)))
    law_parameters = c.table("parameters", required=False).data
    try:
        factory, origin = resolve_law(law_name, Path(file).resolve().parent) if laws else (UnloadedLaw, "not loaded")
    except ParameterError as exc:
        raise c.error(exc.problem, "law") from None
    law = LawSpec(law_name, factory, dict(law_parameters), origin)
    c.finish()
    controller_table = c
    r = top.table("reference")
    reference = _build(r, ReferenceOptions, _read(r, KEYS[ReferenceOptions]))
    r.finish()
    types = _vessel_types(top, Path(file).resolve().parent)
    vessels = _vessels(top, types)
    names = tuple(v.name for v in vessels)
    leader = _leader(top, vessels)
    formation = _formation(top, names, leader.vessel)
    topology = _topology(top, names, leader.vessel, formation)
    disturbances = _disturbances(top, set(names))
    mujoco_settings = _mujoco(top)
    n = top.table("network", required=False)
    network = _build(n, NetworkFaults, {**_read(n, KEYS[NetworkFaults]), "seed": simulation.seed})
    n.finish()
    c = top.table("current", required=False)
    current = _build(c, Current, _read(c, KEYS[Current]))
    c.finish()
    sea = read_sea(top)
    wind = read_wind(top, sea)
    bare = [v.type.name for v in vessels if v.type.craft is None and v.type.exposure is None]
    if (sea is not None or wind is not None) and bare:
        raise top.error(f"vessel type {bare[0]!r} (one of the paper's hulls) has no [vessel_types.{bare[0]}.environment] "
                        "table: waves and wind need its length, beam, draft and areas above water (docs/sea.md)",
                        "sea" if sea is not None else "wind")
    top.finish()
    # Leader first, as Topology.vessels orders them.
    vessels = tuple(sorted(vessels, key=lambda v: topology.vessels.index(v.name)))
    scene = Scene(
        path=file, **head, simulation=simulation, gains=gains, reference=reference, vessels=vessels,
        topology=topology, leader=leader, disturbances=disturbances, mujoco=mujoco_settings, network=network,
        current=current, sea=sea, wind=wind, law=law, formation=formation, data=copy.deepcopy(data),
    )
    if laws:
        _check_law(scene, controller_table)
    if scene.record_bytes > MAX_TRAJECTORY_BYTES and not force:
        raise top.error(f"the run would record {scene.record_bytes / 2**30:.3g} GiB, more than the "
                        f"{MAX_TRAJECTORY_BYTES // 2**30} GiB limit: shorten it, lengthen control_period_s, "
                        "or --force", "simulation.duration_s")
    return scene


def _check_law(scene: Scene, table: TomlTable) -> None:
    """Build the scene's law for every follower once, so bad parameters fail at load."""
    law = scene.law
    try:
        scene.build_laws()
    except ParameterError as exc:
        if law.factory is PaperLaw:
            raise table.error(exc.problem, _scene_key(KEYS[Gains], exc.field) or exc.field) from None
        raise table.error(exc.problem, f"parameters.{exc.field}" if exc.field else "parameters") from None
    except TypeError as exc:  # e.g. an unexpected keyword argument
        raise table.error(f"{law.name}: {exc}", "parameters") from None
    except Exception as exc:  # the user's constructor failed: one line, named
        raise table.error(f"{law.name} could not be built: {type(exc).__name__}: {exc}", "law") from None


_INDEXED = re.compile(r"^([A-Za-z0-9_-]+)\[(\d+)\]$")


def set_key(data: dict, key: str, value: Any, file: str) -> None:
    """Set a dotted key (``controller.k1``, ``disturbances[0].bound``) in a parsed scene.

    Tables on the way are created; array elements must exist.

    Raises:
        SceneError: a part of the path is not a table, or an index is out of range.
    """
    *parents, leaf = key.strip().split(".")
    node: Any = data
    above = ""
    for part in [*parents, leaf]:
        match = _INDEXED.match(part)
        name, index = (match.group(1), int(match.group(2))) if match else (part, None)
        if not isinstance(node, dict):
            raise SceneError(f"{file}: {key}: {above} is not a table")
        above = part
        if part is leaf and index is None:
            node[name] = value
            return
        if index is None:
            node = node.setdefault(name, {})
            continue
        items = node.get(name)
        if not isinstance(items, list) or index >= len(items):
            raise SceneError(f"{file}: {key}: {name} has no element {index}")
        if part is leaf:
            items[index] = value
            return
        node = items[index]


def _override(data: dict, assignment: str, file: str) -> None:
    key, sep, literal = assignment.partition("=")
    if not sep or not key.strip():
        raise SceneError(f"{file}: --set {assignment!r}: expected KEY=VALUE (e.g. controller.k1=3.0)")
    if "\n" in literal or "\r" in literal:  # TOML would read the rest as more keys of its own
        raise SceneError(f"{file}: --set {key}: the value must be one line")
    if len(literal) > MAX_LITERAL:
        raise SceneError(f"{file}: --set {key}: the value is longer than {MAX_LITERAL} characters")
    try:
        value = tomllib.loads(f"v = {literal.strip()}")["v"]
    except ValueError as exc:  # TOMLDecodeError, and integers over 4300 digits
        raise SceneError(f"{file}: --set {key}: value is not a TOML literal ({exc})") from None
    try:
        set_key(data, key, value, file)
    except SceneError as exc:
        raise SceneError(str(exc).replace(f"{file}: ", f"{file}: --set ", 1)) from None


def read_scene_data(path: str | Path) -> dict:
    """The parsed TOML of a scene (or campaign) file, unvalidated.

    Raises:
        SceneError: the file cannot be read or is not TOML.
    """
    try:
        with open(path, "rb") as f:
            text = f.read(MAX_FILE_BYTES + 1)  # a bounded read: /dev/zero is a file too
        if len(text) > MAX_FILE_BYTES:
            raise SceneError(f"{path}: larger than {MAX_FILE_BYTES // 2**20} MiB: not a scene file")
        return tomllib.loads(text.decode())
    except SceneError:
        raise
    except OSError as exc:
        raise SceneError(f"{path}: cannot read: {exc.strerror}") from None
    except ValueError as exc:  # TOMLDecodeError, UnicodeDecodeError, integers over 4300 digits
        raise SceneError(f"{path}: not valid TOML: {exc}") from None


def load_scene(path: str | Path, overrides: tuple[str, ...] = (), *, force: bool = False,
               laws: bool = True) -> Scene:
    """Read and validate a scene file, applying ``--set KEY=VALUE`` overrides first
    (``force``, ``laws``: see ``parse_scene``).

    Raises:
        SceneError: one line naming the file, the key and the problem.
    """
    file = str(path)
    data = read_scene_data(path)
    for assignment in overrides:
        _override(data, assignment, file)
    return dataclasses.replace(parse_scene(data, file, force=force, laws=laws), overrides=tuple(overrides))
