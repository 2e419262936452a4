"""Rendering tests need MuJoCo's headless backend chosen before anything imports mujoco."""

import os

if "MUJOCO_GL" not in os.environ:
    os.environ["MUJOCO_GL"] = "egl"
    os.environ["_FORMATION_MJ_GL_DEFAULTED"] = "1"
