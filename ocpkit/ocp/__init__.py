"""What we want and how it becomes an NLP: problems, transcriptions, solvers, solutions."""

from .collocation import DirectCollocation
from .horizon import FixedTime, FreeTime
from .problem import OCP
from .phases import Trajectory, TrajectorySolution
from .refine import Refinement
from .shooting import MultipleShooting, SingleShooting
from .solution import Solution, SolveStats, Violation
from .solvers import SOLVERS
from .transcription import Transcription

__all__ = [
    "OCP",
    "Trajectory",
    "TrajectorySolution",
    "FixedTime",
    "FreeTime",
    "Transcription",
    "MultipleShooting",
    "SingleShooting",
    "DirectCollocation",
    "Refinement",
    "Solution",
    "SolveStats",
    "Violation",
    "SOLVERS",
]
