"""Calibrating MuJoCo's ellipsoid fluid model on each hull to the paper's damping.

MuJoCo's fluid force on an ellipsoid is linear in its coefficients
``fluidcoef = (C_blunt, C_slender, C_angular, C_Kutta, C_Magnus)`` on top of the
velocity-dependent added-mass terms, which no coefficient switches off. We keep
``C_Kutta = C_Magnus = 0`` (the paper's model has no lift) and fit the three drag
coefficients by non-negative least squares so that the drag matches the paper's
damping ``-(d11 |vx|^a11 sgn vx, d22 |vy|^a22 sgn vy, d33 |w|^a33 sgn w)`` (N, N, N m)
over the scene's operating speeds. MuJoCo itself evaluates every basis force
(``mj_forward``), so the fit is of the engine's model, not of a re-derivation.

The quadratic drag cannot match linear damping exactly; the relative residuals are
reported per axis.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
from scipy.optimize import nnls

from formation_mj.mjcf import compile_scene
from formation_mj.scene import Scene
from formation_mj.vessel import VesselModel

__all__ = ["FluidFit", "calibrate", "fluid_coefficients"]

RANDOM_SAMPLES = 150
AXIS_SAMPLES = 21
ASTERN_FRACTION = 0.2  # surge samples reach -0.2 of the forward range


@dataclasses.dataclass(frozen=True)
class FluidFit:
    """Fitted fluid coefficients of one vessel type.

    Attributes:
        coefficients: MuJoCo ``fluidcoef``, shape (5,).
        relative_rms_residual: RMS(fit - paper) / RMS(paper) on (surge, sway, yaw).
        max_abs_residual: largest |fit - paper| on (surge N, sway N, yaw N m).
        samples: number of body velocities fitted.
    """

    coefficients: np.ndarray
    relative_rms_residual: np.ndarray
    max_abs_residual: np.ndarray
    samples: int


def _samples(speeds: tuple[float, float, float]) -> np.ndarray:
    u, v, w = speeds
    lo = np.array([-ASTERN_FRACTION * u, -v, -w])
    hi = np.array([u, v, w])
    axes = []
    for k in range(3):
        line = np.zeros((AXIS_SAMPLES, 3))
        line[:, k] = np.linspace(lo[k], hi[k], AXIS_SAMPLES)
        axes.append(line)
    rng = np.random.default_rng(0)
    return np.concatenate(axes + [rng.uniform(lo, hi, size=(RANDOM_SAMPLES, 3))])


def _paper_damping(model: VesselModel, v: np.ndarray) -> np.ndarray:
    d = np.array([model.damping.d11, model.damping.d22, model.damping.d33])
    return -d * np.abs(v) ** np.array(model.damping.exponents) * np.sign(v)


def _fluid_forces(scene: Scene, coefs: np.ndarray, vessel: int, v: np.ndarray) -> np.ndarray:
    """qfrc_fluid of ``vessel`` at heading 0 for each body velocity in v (n, 3)."""
    types = {t.type.name for t in scene.vessels}
    compiled = compile_scene(scene, fluid_coefs={name: coefs for name in types})
    model, data = compiled.model, mujoco.MjData(compiled.model)
    data.qpos[compiled.qpos_index[vessel, 2]] = 0.0
    out = np.empty_like(v)
    dofs = compiled.dof_index[vessel]
    for k, vel in enumerate(v):
        data.qvel[:] = 0.0
        data.qvel[dofs] = vel
        mujoco.mj_forward(model, data)
        out[k] = data.qfrc_fluid[dofs]
    return out


def calibrate(scene: Scene) -> dict[str, FluidFit]:
    """Fit each vessel type's drag coefficients (one representative vessel per type)."""
    fits = {}
    v = _samples(scene.mujoco.calibration_speeds)
    for type_name in dict.fromkeys(vessel.type.name for vessel in scene.vessels):
        i = next(k for k, vessel in enumerate(scene.vessels) if vessel.type.name == type_name)
        target = _paper_damping(scene.vessels[i].model, v)
        base = _fluid_forces(scene, np.zeros(5), i, v)
        basis = np.stack([_fluid_forces(scene, np.eye(5)[k], i, v) - base for k in range(3)], axis=-1)
        scale = np.sqrt(np.mean(target**2, axis=0))  # weight each axis by its typical force
        a = (basis / scale[None, :, None]).reshape(-1, 3)
        b = (target / scale).ravel()
        c, _ = nnls(a, b)
        fitted = basis @ c
        residual = fitted - target
        fits[type_name] = FluidFit(
            coefficients=np.array([c[0], c[1], c[2], 0.0, 0.0]),
            relative_rms_residual=np.sqrt(np.mean(residual**2, axis=0)) / scale,
            max_abs_residual=np.max(np.abs(residual), axis=0),
            samples=len(v),
        )
    return fits


def fluid_coefficients(scene: Scene) -> dict[str, np.ndarray]:
    """``fluidcoef`` per vessel type for ``compile_scene``."""
    return {name: fit.coefficients for name, fit in calibrate(scene).items()}
