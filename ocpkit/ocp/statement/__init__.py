"""The statement as data: horizons, relations, terms, the `ProblemSpec` a transcription reads,
and the read-only `StatementView` the layers above read the statement through.

The lowest layer of `ocpkit.ocp`: it imports nothing else of the package's `ocp`.
"""

from .horizon import FixedTime, FreeTime, ParametricTime
from .spec import ProblemSpec
from .view import StatementOwner, StatementView

__all__ = ["FixedTime", "FreeTime", "ParametricTime", "ProblemSpec", "StatementOwner",
           "StatementView"]
