"""The Gymnasium environment's first home; it lives in ``formation_mj.rl`` now (kept importable)."""

from formation_mj.rl.env import FormationEnv

__all__ = ["FormationEnv"]
