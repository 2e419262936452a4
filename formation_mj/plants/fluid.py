"""Calibrating MuJoCo's ellipsoid fluid model on each hull to the paper's damping.

MuJoCo's fluid force on an ellipsoid is linear in the viscosity and in its coefficients
``fluidcoef = (C_blunt, C_slender, C_angular, C_Kutta, C_Magnus)``, on top of the
velocity-dependent added-mass terms, which no coefficient switches off. We keep
``C_Kutta = C_Magnus = 0`` (the paper's model has no lift) and fit, by non-negative
least squares over the scene's operating speeds, the three drag coefficients of every
vessel type together with one viscosity for the scene (MuJoCo's viscous term is its
only one linear in speed, and the paper's damping is linear at low speed) so that
MuJoCo's drag matches the paper's damping
``-(d11 |vx|^a11 sgn vx, d22 |vy|^a22 sgn vy, d33 |w|^a33 sgn w)`` (N, N, N m).
MuJoCo itself evaluates every basis force (``mj_forward``), so the fit is of the
engine's model, not of a re-derivation. The residuals are reported per axis.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import mujoco
import numpy as np

from formation_mj.dynamics.vessel import VesselModel
from formation_mj.plants.mjcf import compile_plant
from formation_mj.config.specs import PlantSpec

__all__ = ["FluidCalibration", "FluidFit", "calibrate"]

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


@dataclasses.dataclass(frozen=True)
class FluidCalibration:
    """The scene's fitted viscosity (Pa s) and each vessel type's drag coefficients."""

    viscosity: float
    fits: dict[str, FluidFit]

    @property
    def coefficients(self) -> dict[str, np.ndarray]:
        return {name: fit.coefficients for name, fit in self.fits.items()}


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


class _Hull:
    """One vessel alone in MuJoCo with its fluid model on: qfrc_fluid for any coefficients."""

    def __init__(self, plant: PlantSpec, vessel: int):
        name = plant.hulls[vessel].type_name
        compiled = compile_plant(plant, fluid=FluidCalibration(0.0, {}), fluid_coefs={name: np.zeros(5)},
                                 vessels=(vessel,))
        self.model, self.data = compiled.model, mujoco.MjData(compiled.model)
        self.dofs, self.geom = compiled.dof_index[0], compiled.hull_geom[0]
        self.data.qpos[compiled.qpos_index[0, 2]] = 0.0

    def forces(self, coefs: np.ndarray, viscosity: float, v: np.ndarray) -> np.ndarray:
        """qfrc_fluid at heading 0 for each body velocity in v (n, 3)."""
        self.model.geom_fluid[self.geom, 1:6] = coefs  # after the ellipsoid flag: blunt, slender, angular, Kutta, Magnus
        self.model.opt.viscosity = viscosity
        out = np.empty_like(v)
        for k, vel in enumerate(v):
            self.data.qvel[:] = 0.0
            self.data.qvel[self.dofs] = vel
            mujoco.mj_forward(self.model, self.data)
            out[k] = self.data.qfrc_fluid[self.dofs]
        return out


def calibrate(plant: PlantSpec, progress: Callable[[float], None] | None = None) -> FluidCalibration:
    """Fit the viscosity and every vessel type's drag (one representative vessel per type);
    ``progress(fraction)`` after each type's samples."""
    v = _samples(plant.calibration_speeds)
    types = list(dict.fromkeys(hull.type_name for hull in plant.hulls))
    blocks: list[tuple[str, np.ndarray, np.ndarray]] = []
    for t, type_name in enumerate(types):
        if progress is not None and t:
            progress(t / len(types))
        i = next(k for k, hull in enumerate(plant.hulls) if hull.type_name == type_name)
        target = _paper_damping(plant.hulls[i].model, v)
        hull = _Hull(plant, i)  # one compilation per hull type, not the fleet once per basis force
        base = hull.forces(np.zeros(5), 0.0, v)
        viscous = hull.forces(np.zeros(5), 1.0, v) - base
        drag = [hull.forces(np.eye(5)[k], 0.0, v) - base for k in range(3)]
        columns = np.zeros(v.shape + (1 + 3 * len(types),))
        columns[..., 0] = viscous
        for k in range(3):
            columns[..., 1 + 3 * t + k] = drag[k]
        blocks.append((type_name, target, columns))
    # weight each type's axes by their typical force, so yaw moments count as much as forces
    scales = [np.sqrt(np.mean(target**2, axis=0)) for _, target, _ in blocks]
    a = np.concatenate([(cols / sc[None, :, None]).reshape(-1, cols.shape[-1]) for (_, _, cols), sc in zip(blocks, scales)])
    b = np.concatenate([(target / sc).ravel() for (_, target, _), sc in zip(blocks, scales)])
    from scipy.optimize import nnls  # scipy loads only where a calibration runs

    x, _ = nnls(a, b)
    fits = {}
    for t, ((type_name, target, cols), sc) in enumerate(zip(blocks, scales)):
        residual = cols @ x - target
        fits[type_name] = FluidFit(
            coefficients=np.array([*x[1 + 3 * t : 4 + 3 * t], 0.0, 0.0]),
            relative_rms_residual=np.sqrt(np.mean(residual**2, axis=0)) / sc,
            max_abs_residual=np.max(np.abs(residual), axis=0),
            samples=len(v),
        )
    if progress is not None:
        progress(1.0)
    return FluidCalibration(float(x[0]), fits)
