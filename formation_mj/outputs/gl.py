"""Choosing MuJoCo's headless OpenGL backend before ``mujoco`` is imported.

MuJoCo reads ``MUJOCO_GL`` once, at import. formation-mj sets it to ``egl`` when the
user has not (``formation_mj/__init__.py``), which works on a CPU-only machine through
Mesa's EGL (llvmpipe) and on a GPU node through the NVIDIA driver's EGL. Before a
command renders, ``select_backend`` checks in a subprocess that the backend really starts
and falls back to OSMesa with a message; a backend the user chose is respected as is.
"""

from __future__ import annotations

import os
import subprocess
import sys

from formation_mj.errors import RenderingUnavailable

__all__ = ["RenderingUnavailable", "select_backend", "DEFAULTED_ENV"]

DEFAULTED_ENV = "_FORMATION_MJ_GL_DEFAULTED"  # marks MUJOCO_GL as our default, not the user's
PROBE = "import mujoco; c = mujoco.GLContext(16, 16); c.make_current(); c.free()"
INSTALL_HINT = (
    "install Mesa's EGL (Debian/Ubuntu: apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1) "
    "or OSMesa (apt-get install libosmesa6); on a GPU node, the NVIDIA driver's EGL (libnvidia-egl)"
)


def _starts(backend: str) -> tuple[bool, str]:
    env = {**os.environ, "MUJOCO_GL": backend, "PYOPENGL_PLATFORM": backend}
    try:
        done = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        return False, "timed out"
    last = done.stderr.strip().splitlines()[-1] if done.stderr.strip() else ""
    return done.returncode == 0, last


def _mujoco_imported() -> bool:
    return "mujoco" in sys.modules


def select_backend() -> str:
    """The backend rendering will use; sets MUJOCO_GL (must run before ``import mujoco``).

    Raises:
        RenderingUnavailable: neither EGL nor OSMesa starts (or the user's choice fails).
    """
    chosen = os.environ.get("MUJOCO_GL", "")
    user_choice = chosen and not os.environ.get(DEFAULTED_ENV)
    candidates = [chosen] if user_choice else ["egl", "osmesa"]
    if _mujoco_imported():  # too late to change: check what is in force
        candidates = [chosen or "glfw"]
    reasons: list[str] = []
    for backend in candidates:
        ok, reason = _starts(backend)
        if ok:
            if backend != candidates[0]:
                print(f"formation-mj: EGL could not start ({reasons[-1]}); rendering with OSMesa", file=sys.stderr)
            os.environ["MUJOCO_GL"] = os.environ["PYOPENGL_PLATFORM"] = backend
            return backend
        reasons.append(f"{backend}: {reason or 'failed'}")
    raise RenderingUnavailable(f"no OpenGL backend starts ({'; '.join(reasons)}): {INSTALL_HINT}")
