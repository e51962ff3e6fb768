"""A benchmark problem with phases (issue 13): the brachistochrone in two phases.

``brachistochrone-2phase``: the library's brachistochrone split at a free junction (free in
time and in space): phase 0 leaves (0, 10) from rest, phase 1 reaches (10, 5); the cost is
the sum of the durations, so the optimum is the single-phase one, 1.8016031225 s (dymos).
`Problem.build` returns a `Trajectory`, which the harness solves like an OCP (the same
``solve(transcription, solver, solver_options, guess)``), one transcription for both phases.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .problem import Problem, Reference

__all__ = ["phase_problems"]


def _build_brachistochrone_2phase() -> Any:
    from ..ocp import OCP, FreeTime, Trajectory
    from ._models import brachistochrone_model

    phases = []
    for k in range(2):
        ocp = OCP(brachistochrone_model(), horizon=FreeTime(guess=1.0, lower=0.05, upper=10.0))
        ocp.bound_control("theta", 0.01, np.pi - 0.01)
        ocp.minimize(terminal=lambda xf, tf: tf)
        phases.append(ocp)
    phases[0].initial_state([0.0, 10.0, 0.0])
    phases[1].final_state(x=10.0, y=5.0)
    return Trajectory(phases, names=["upper", "lower"])


def phase_problems() -> list[Problem]:
    """The library's problems with phases, new objects each call."""
    return [
        Problem(
            name="brachistochrone-2phase",
            description="the brachistochrone in two phases joined at a free point and time",
            build=_build_brachistochrone_2phase,
            references=(Reference(1.8016031225, "dymos brachistochrone example, g = 9.80665 "
                                                 "(the single-phase optimum)", tf=1.8016031225),),
            features=("phases", "free-time", "minimum-time", "free-junction", "nonlinear"),
        ),
    ]
