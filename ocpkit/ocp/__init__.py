"""What we want and how it becomes an NLP: problems, transcriptions, solvers, solutions."""

from .transcriptions.collocation import DirectCollocation
from .statement.horizon import FixedTime, FreeTime, ParametricTime
from .problem import OCP
from .phases.trajectory import Trajectory, TrajectorySolution
from .refine import Refinement
from .transcriptions.shooting import MultipleShooting, SingleShooting
from .solution.solution import Solution, SolveStats, Violation
from .solvers.registry import SOLVERS
from .transcriptions.base import Transcription

__all__ = [
    "OCP",
    "Trajectory",
    "TrajectorySolution",
    "FixedTime",
    "FreeTime",
    "ParametricTime",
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
