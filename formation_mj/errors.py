"""Every error formation-mj raises on purpose, under one base.

``except FormationError`` catches what the testbed reports (bad parameters and files,
singular laws, diverged plants, an engine or renderer that cannot start) and nothing
else; each class also derives from the built-in exception it refines, so existing
``except ValueError`` code keeps working. The modules that raise them re-export them.
"""

from __future__ import annotations

__all__ = [
    "LawFailed",
    "FormationError", "ParameterError", "SceneError", "TopologyError", "PlantError", "OutputError",
    "ControllerSingularity",
    "ReferenceSingularity", "PlantDiverged", "NativeUnavailable", "RenderingUnavailable",
]


class FormationError(Exception):
    """Base of every error formation-mj raises on purpose."""


class ParameterError(FormationError, ValueError):
    """A parameter is out of its domain.

    ``field`` names the parameter (the dataclass field, e.g. ``"k1"``) when there is one;
    the message is then ``"<field> <problem>"``, and a scene reports ``problem`` against
    the scene key that set the field.
    """

    def __init__(self, problem: str, field: str | None = None):
        super().__init__(f"{field} {problem}" if field else problem)
        self.field = field
        self.problem = problem


class SceneError(FormationError, ValueError):
    """A scene or campaign file is unusable: ``file: key: problem``."""


class TopologyError(FormationError, ValueError):
    """The communication graph is unusable; the message says why.

    Attributes:
        link: index of the offending link, or None for a whole-graph problem.
        field: the offending field of that link ("weight", "offset", ...), or None.
    """

    def __init__(self, message: str, link: int | None = None, field: str | None = None):
        super().__init__(message)
        self.link, self.field = link, field


class OutputError(FormationError, OSError):
    """A result cannot be written (the folder is not writable, the disk is full); the CLI
    says so in one line and exits with code 4."""


class PlantError(FormationError, ValueError):
    """A plant cannot be built as asked (e.g. MuJoCo's fluid model with a sheared current)."""


class ControllerSingularity(FormationError, ArithmeticError):
    """The literal law (23) would divide by z3 == 0."""


class ReferenceSingularity(FormationError, ArithmeticError):
    """The literal reference (12) divides by a zero reference surge speed."""


class LawFailed(FormationError, ValueError):
    """A follower law raised, or returned inputs or messages of the wrong shape: one line
    naming the law and its followers; the loop ends the run there as diverged."""


class PlantDiverged(FormationError, RuntimeError):
    """A plant's state became non-finite or MuJoCo warned: the run cannot go on."""


class NativeUnavailable(FormationError, RuntimeError):
    """The compiled loop cannot be built or loaded here (the message says why)."""


class RenderingUnavailable(FormationError, RuntimeError):
    """No OpenGL backend could start (the message lists what was tried)."""
