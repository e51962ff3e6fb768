"""What we want and how it becomes an NLP: problems, transcriptions, solvers, solutions."""

from .horizon import FixedTime, FreeTime
from .problem import OCP
from .shooting import MultipleShooting
from .solution import Solution, SolveStats, Violation
from .solvers import SOLVERS
from .transcription import Transcription

__all__ = [
    "OCP",
    "FixedTime",
    "FreeTime",
    "Transcription",
    "MultipleShooting",
    "Solution",
    "SolveStats",
    "Violation",
    "SOLVERS",
]
