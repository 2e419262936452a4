"""formation-mj: a MuJoCo testbed for decentralized formation control of surface vessels."""

import os as _os

if "MUJOCO_GL" not in _os.environ:  # headless by default; a user's own MUJOCO_GL is respected
    _os.environ["MUJOCO_GL"] = "egl"
    _os.environ["_FORMATION_MJ_GL_DEFAULTED"] = "1"

from formation_mj.config.scene import Scene, load_scene
from formation_mj.control.controller import FollowerController, Gains
from formation_mj.control.reference import ReferenceOptions
from formation_mj.control.topology import Link, Topology
from formation_mj.dynamics.vessel import Inertia, LinearDamping, PowerDamping, VesselModel
from formation_mj.errors import (
    ControllerSingularity,
    FormationError,
    ParameterError,
    PlantError,
    ReferenceSingularity,
    SceneError,
    TopologyError,
)
from formation_mj.simulation import RunResult, Trajectory, run

__all__ = [
    "ControllerSingularity",
    "FollowerController",
    "FormationError",
    "Gains",
    "Inertia",
    "LinearDamping",
    "Link",
    "ParameterError",
    "PlantError",
    "PowerDamping",
    "ReferenceOptions",
    "ReferenceSingularity",
    "RunResult",
    "Scene",
    "SceneError",
    "Topology",
    "TopologyError",
    "Trajectory",
    "VesselModel",
    "load_scene",
    "run",
]
__version__ = "0.1.0"
