"""What we want and how it becomes an NLP: problems, transcriptions, solvers, solutions."""

from .multistart import MultiStart, multistart
from .phases.trajectory import Trajectory, TrajectorySolution
from .problem import OCP
from .refine import Refinement
from .solution.solution import Solution, SolveStats, Violation
from .solvers.base import Solver
from .solvers.registry import SOLVERS
from .statement.horizon import FixedTime, FreeTime, ParametricTime
from .transcriptions.base import Transcription
from .transcriptions.collocation import DirectCollocation
from .transcriptions.shooting import MultipleShooting, SingleShooting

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
    "Solver",
    "multistart",
    "MultiStart",
]
