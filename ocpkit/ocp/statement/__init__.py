"""The statement as data: horizons, relations, terms and the `ProblemSpec` a transcription reads.

The lowest layer of `ocpkit.ocp`: it imports nothing else of the package's `ocp`.
"""

from .horizon import FixedTime, FreeTime, ParametricTime
from .spec import ProblemSpec

__all__ = ["FixedTime", "FreeTime", "ParametricTime", "ProblemSpec"]
