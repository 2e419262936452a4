"""formation-mj: a MuJoCo testbed for decentralized formation control of surface vessels."""

import os as _os

if "MUJOCO_GL" not in _os.environ:  # headless by default; a user's own MUJOCO_GL is respected
    _os.environ["MUJOCO_GL"] = "egl"
    _os.environ["_FORMATION_MJ_GL_DEFAULTED"] = "1"

from formation_mj.control.controller import ControllerSingularity, FollowerController, Gains
from formation_mj.control.reference import ReferenceOptions, ReferenceSingularity
from formation_mj.config.scene import Scene, SceneError, load_scene
from formation_mj.simulation import RunResult, Trajectory, run
from formation_mj.control.topology import Link, Topology, TopologyError
from formation_mj.dynamics.vessel import Inertia, LinearDamping, ParameterError, PowerDamping, VesselModel

__all__ = [
    "ControllerSingularity",
    "FollowerController",
    "Gains",
    "Inertia",
    "LinearDamping",
    "Link",
    "ParameterError",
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
