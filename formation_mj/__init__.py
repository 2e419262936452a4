"""formation-mj: a MuJoCo testbed for decentralized formation control of surface vessels."""

import os as _os

if "MUJOCO_GL" not in _os.environ:  # headless by default; a user's own MUJOCO_GL is respected
    _os.environ["MUJOCO_GL"] = "egl"
    _os.environ["_FORMATION_MJ_GL_DEFAULTED"] = "1"

from formation_mj.config.catalog import scene_names, scene_path
from formation_mj.config.scene import Scene, load_scene
from formation_mj.control.broadcast import Broadcast, make_broadcast
from formation_mj.control.batch import BatchLaw, BatchObservation, Messages
from formation_mj.control.controller import FollowerController, Gains, PaperLaw
from formation_mj.control.interface import FollowerLaw, FollowerSetup, Observation
from formation_mj.control.laws import LAWS, LawSpec, resolve_law
from formation_mj.control.reference import Reference, ReferenceGenerator, ReferenceOptions
from formation_mj.control.topology import Link, Topology
from formation_mj.dynamics.vessel import Inertia, LinearDamping, PowerDamping, VesselModel, body_acceleration
from formation_mj.errors import (
    ControllerSingularity,
    FormationError,
    ParameterError,
    PlantError,
    ReferenceSingularity,
    SceneError,
    TopologyError,
)
from formation_mj.library import run
from formation_mj.outputs.run_folder import write_run
from formation_mj.simulation import RunResult, Trajectory

__all__ = [
    "LAWS",
    "BatchLaw",
    "BatchObservation",
    "Broadcast",
    "ControllerSingularity",
    "FollowerController",
    "FollowerLaw",
    "FollowerSetup",
    "FormationError",
    "Gains",
    "Inertia",
    "LawSpec",
    "LinearDamping",
    "Link",
    "Messages",
    "Observation",
    "PaperLaw",
    "ParameterError",
    "PlantError",
    "PowerDamping",
    "Reference",
    "ReferenceGenerator",
    "ReferenceOptions",
    "ReferenceSingularity",
    "RunResult",
    "Scene",
    "SceneError",
    "Topology",
    "TopologyError",
    "Trajectory",
    "VesselModel",
    "body_acceleration",
    "load_scene",
    "make_broadcast",
    "resolve_law",
    "run",
    "scene_names",
    "scene_path",
    "write_run",
]
__version__ = "0.1.0"
