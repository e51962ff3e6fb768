"""The exceptions ocpkit raises.

Each subclasses the builtin that a caller would catch anyway (as python-control's
``ControlDimension(ValueError)`` does), so ``except ValueError`` keeps working.
"""

from __future__ import annotations

__all__ = ["DimensionError", "OCPDefinitionError", "SolveError", "OptionError"]


class DimensionError(ValueError):
    """An array has the wrong shape or length for the model it is used with."""


class OCPDefinitionError(ValueError):
    """A problem statement, a transcription or a name in it is invalid."""


class SolveError(RuntimeError):
    """A solver did not converge; raised by `Solution.raise_for_status`."""


class OptionError(TypeError):
    """An unknown keyword argument or solver option name."""
