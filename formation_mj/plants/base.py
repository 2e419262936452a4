"""The interface every plant implements, so the controller never knows which one it drives."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from formation_mj.errors import PlantDiverged

__all__ = ["Plant", "PlantDiverged", "whole_steps"]


def whole_steps(duration: float, step: float) -> int:
    """Physics steps in ``duration``; raises ValueError unless it is a whole multiple of ``step``."""
    n = round(duration / step)
    if n < 1 or abs(n * step - duration) > 1e-9 * duration:
        raise ValueError(f"duration {duration} s is not a whole multiple of the physics step {step} s")
    return n


class Plant(Protocol):
    """A simulated fleet driven with zero-order-hold inputs.

    Plants are context managers: ``__enter__`` installs whatever process-global hooks
    they need (MuJoCo callbacks) and ``__exit__`` restores them, even on error.
    """

    name: str

    @property
    def time(self) -> float:
        """Simulation time, s."""

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Poses q (N, 3) (m, m, rad) and body velocities v (N, 3) (m/s, m/s, rad/s)."""

    def advance(self, tau: np.ndarray, duration: float) -> None:
        """Hold scaled inputs ``tau`` (N, 2) for ``duration`` s.

        Raises:
            PlantDiverged: the state became non-finite.
        """

    def __enter__(self) -> "Plant": ...

    def __exit__(self, *exc) -> None: ...
