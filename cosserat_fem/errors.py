"""One family of errors for everything a user can get wrong.

Every message names the culprit (argument, field or inequality), the bad value, and what is
allowed or what to try, so that a user never has to read a traceback from inside numpy.
"""

from __future__ import annotations

__all__ = [
    "CosseratError",
    "MaterialError",
    "MeshError",
    "ConstraintError",
    "LoadError",
    "SolverError",
    "ScenarioError",
    "RigidMotionError",
    "StudyError",
    "ContactError",
    "RenderError",
]


class CosseratError(ValueError):
    """Base class of every error raised on purpose by cosserat-fem."""


class MaterialError(CosseratError):
    """A material constant is malformed or the energy it defines is not positive definite."""


class MeshError(CosseratError):
    """A parametric domain, mesh or rest shape is malformed or degenerate."""


class ConstraintError(CosseratError):
    """A constraint selects no node, or the constraints cannot make a static problem definite."""


class LoadError(CosseratError):
    """A load is malformed or acts where it cannot."""


class SolverError(CosseratError, RuntimeError):
    """A solve failed: the message says what failed, the last residuals, and what to try."""


class ScenarioError(CosseratError):
    """A scenario file has an unknown key, a wrong type or an out-of-range value."""


class RigidMotionError(ConstraintError, SolverError):
    """The constraints leave a rigid motion free, so a static problem has no unique solution.

    A :class:`ConstraintError` (the constraints are at fault) that is also a :class:`SolverError`
    (the static solve cannot start)."""


class StudyError(CosseratError):
    """A sweep or calibration is malformed (an unknown field, an empty sweep, a sweep folder of
    another study) or cannot run (an unreachable scheduler)."""


class ContactError(CosseratError):
    """A contact setting or obstacle is malformed, or an obstacle overlaps the cloth."""


class RenderError(CosseratError):
    """A picture or video cannot be made as asked (a bad size, no encoder, no frames)."""
