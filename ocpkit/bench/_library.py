"""The built-in benchmark problems: P1 (three alphas) and the P3 plan of the spec, and four
problems with analytic or published optima (double-integrator minimum time, block move,
Bryson-Denham, brachistochrone, and the boundary layers of the hyper-sensitive problem),
and the peers' Hull problem (no controls) and a smooth-control problem.
Each builds its `OCP` through the public API only.

Builders and guesses are module-level functions (or partials of them), so problems pickle
into worker processes.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import partial
from typing import Any

import casadi as ca
import numpy as np

from ..dynamics import Model
from ._models import brachistochrone_model
from ._peer_problems import peer_problems
from ._phase_problems import phase_problems
from ._statement_problems import statement_problems
from .hypersensitive import HYPERSENSITIVE_SOURCE, hypersensitive_ocp, hypersensitive_optimum
from .problem import Problem, Reference
from .reference import p1_guess, p1_ocp, p3_guess, p3_ocp

__all__ = ["builtin_problems", "EULER_N50"]

#: The discretization of the spec's published P1 and P3 values.
EULER_N50 = {"method": "ms", "integrator": "euler", "substeps": 1, "N": 50}


# -- reference problems P1 and P3 of the spec (stated once, in `reference`) ---------------
def _build_p1(alpha: float) -> Any:
    return p1_ocp(alpha)


def _guess_p1(spec: Mapping[str, Any]) -> dict[str, Any]:
    # The straight line puts a node on the obstacle centre; this passes it south-east.
    return p1_guess("right")


def _build_p3() -> Any:
    return p3_ocp()


def _guess_p3(spec: Mapping[str, Any]) -> dict[str, Any]:
    return p3_guess()


# -- problems with analytic optima --------------------------------------------------------
def _double_integrator_1d(u_max: float | None = None) -> Model:
    bounds = {"u": (-u_max, u_max)} if u_max is not None else None
    return Model(
        states=["pos", "vel"],
        controls=["u"],
        ode=lambda x, u, p: ca.vertcat(x["vel"], u["u"]),
        control_bounds=bounds,
        name="double_integrator_1d",
    )


def _build_min_time() -> Any:
    from ..ocp import OCP, FreeTime

    ocp = OCP(_double_integrator_1d(1.0), horizon=FreeTime(guess=3.0, lower=0.0))
    ocp.initial_state([0.0, 0.0])
    ocp.final_state([1.0, 0.0])
    ocp.bound_control("u", -1.0, 1.0)
    ocp.minimize(terminal=lambda xf, tf: tf)
    return ocp


def _line_state(t: float, tf: float, start: tuple[float, ...],
                end: tuple[float, ...]) -> list[float]:
    s = min(max(t / tf, 0.0), 1.0)
    return [a + s * (b - a) for a, b in zip(start, end)]


def _guess_min_time(spec: Mapping[str, Any]) -> dict[str, Any]:
    return {
        "tf": 3.0, "x": partial(_line_state, tf=3.0, start=(0.0, 0.3), end=(1.0, 0.3)), "u": [0.0]}


def _build_block_move() -> Any:
    from ..ocp import OCP

    ocp = OCP(_double_integrator_1d(), horizon=1.0)
    ocp.initial_state([0.0, 0.0])
    ocp.final_state([1.0, 0.0])
    ocp.minimize(running=lambda x, u: u["u"] ** 2)
    return ocp


def _build_bryson_denham(limit: float) -> Any:
    from ..ocp import OCP

    ocp = OCP(_double_integrator_1d(), horizon=1.0)
    ocp.initial_state([0.0, 1.0])
    ocp.final_state([0.0, -1.0])
    ocp.bound_state("pos", -np.inf, limit)
    ocp.minimize(running=lambda x, u: 0.5 * u["u"] ** 2)
    return ocp


def _build_brachistochrone() -> Any:
    from ..ocp import OCP, FreeTime

    ocp = OCP(brachistochrone_model(), horizon=FreeTime(guess=2.0, lower=0.1, upper=10.0))
    ocp.initial_state([0.0, 10.0, 0.0])
    ocp.final_state(x=10.0, y=5.0)
    ocp.bound_control("theta", 0.01, np.pi - 0.01)
    ocp.minimize(terminal=lambda xf, tf: tf)
    return ocp


def _brach_control(t: float, tf: float) -> list[float]:
    s = min(max(t / tf, 0.0), 1.0)
    return [np.deg2rad(5.0 + s * (100.5 - 5.0))]


def _guess_brachistochrone(spec: Mapping[str, Any]) -> dict[str, Any]:
    tf = 2.0
    return {
        "tf": tf,
        "x": partial(_line_state, tf=tf, start=(0.0, 10.0, 0.0), end=(10.0, 5.0, 9.9)),
        "u": partial(_brach_control, tf=tf),
    }


# -- the library --------------------------------------------------------------------------
_P1_TABLE = {  # alpha: (right/SE tf, J, left/NW tf, J), spec P1, N = 50 Euler
    0.1: (25.0455, 5.00910, 24.9656, 4.99312),
    1.0: (14.6520, 19.07290, 14.5959, 18.96773),
    10.0: (14.4681, 149.59935, 14.4128, 148.99690),
}
_SPEC = "spec P1 (homework-problems.md), re-computed with IPOPT and SLSQP at 1e-8"
# Continuous optimum (both passages cost the same): ocpkit MultipleShooting RK4, N = 400
# and 800, IPOPT tol 1e-10; the two meshes agree to 3e-6 relative (J) and 2e-5 (tf), which
# bounds the accuracy of these values. The spec's "near 25.01 / 14.618 / 14.431" is coarser.
_P1_CONTINUOUS = {0.1: (5.00201, 25.0101), 1.0: (19.01152, 14.6138), 10.0: (149.1969, 14.4294)}
_P1_CONT_SOURCE = "ocpkit MS-RK4 N=400/800, tol 1e-10 (accurate to ~1e-5 relative)"


def _p1(alpha: float) -> Problem:
    tf_r, j_r, tf_l, j_l = _P1_TABLE[alpha]
    j_c, tf_c = _P1_CONTINUOUS[alpha]
    return Problem(
        name=f"p1-alpha{alpha:g}",
        description=(f"unicycle to (5, 5) around an obstacle, free tf, "
                     f"J = int(alpha + v^2 + om^2), alpha = {alpha:g}"),
        build=partial(_build_p1, alpha),
        references=(
            Reference(j_r, _SPEC, tf=tf_r, transcription=EULER_N50, label="right/SE passage"),
            Reference(j_l, _SPEC, tf=tf_l, transcription=EULER_N50, label="left/NW passage"),
            Reference(j_c, _P1_CONT_SOURCE, tf=tf_c, label="continuous optimum"),
        ),
        features=("free-time", "path-constraint", "control-bounds", "local-optima", "nonlinear"),
        guess=_guess_p1,
    )


def builtin_problems() -> list[Problem]:
    """The built-in problems, new objects each call."""
    limit = 0.1
    library = [
        _p1(0.1),
        _p1(1.0),
        _p1(10.0),
        Problem(
            name="p3-plan",
            description=("planar quadrotor hover to hover around an obstacle, free tf, "
                         "J = tf + int ||u - u_hover||^2"),
            build=_build_p3,
            references=(
                # The spec gives tf = 8.534734; at J = 11.1723330528 ocpkit finds tf = 8.5344903.
                Reference(11.172333, "spec P3 (homework-problems.md)", tf=8.534734,
                          transcription=EULER_N50),
            ),
            features=("free-time", "path-constraint", "control-bounds", "terminal-cost",
                      "local-optima", "nonlinear"),
            guess=_guess_p3,
        ),
        Problem(
            name="di-min-time",
            description="1-D double integrator from 0 to 1 at rest in minimum time, |u| <= 1",
            build=_build_min_time,
            references=(Reference(2.0, "analytic: bang-bang, switch at t = 1", tf=2.0),),
            features=("free-time", "minimum-time", "bang-bang", "control-bounds", "linear"),
            guess=_guess_min_time,
        ),
        Problem(
            name="block-move",
            description="1-D double integrator from 0 to 1 at rest in 1 s, J = int u^2",
            build=_build_block_move,
            references=(Reference(12.0, "analytic: u = 6 - 12 t", tf=1.0),),
            features=("fixed-time", "unconstrained-control", "linear", "quadratic-cost"),
        ),
        Problem(
            name="bryson-denham",
            description=(f"double integrator x: 0 -> 0, v: 1 -> -1 in 1 s, x <= {limit:g}, "
                         "J = int u^2 / 2"),
            build=partial(_build_bryson_denham, limit),
            references=(
                Reference(4.0 / (9.0 * limit),
                          "analytic (Bryson & Ho 1975): J* = 4 / (9 l) for l <= 1/6", tf=1.0),
            ),
            features=("fixed-time", "state-bound", "boundary-arc", "linear", "quadratic-cost"),
        ),
        Problem(
            name="brachistochrone",
            description=("bead on a wire from (0, 10) to (10, 5) from rest in minimum time "
                         "(dymos form)"),
            build=_build_brachistochrone,
            references=(
                Reference(1.8016031225, "dymos brachistochrone example, g = 9.80665",
                          tf=1.8016031225),
            ),
            features=("free-time", "minimum-time", "free-final-state", "nonlinear"),
            guess=_guess_brachistochrone,
        ),
        Problem(
            name="hypersensitive",
            description=("x' = -x + u from 1.5 to 1 in 1000 s, J = int (x^2 + u^2) / 2: "
                         "boundary layers at both ends"),
            build=partial(hypersensitive_ocp, 1000.0),
            references=(
                Reference(hypersensitive_optimum(1000.0), HYPERSENSITIVE_SOURCE, tf=1000.0),
            ),
            features=("fixed-time", "boundary-layer", "needs-refinement", "linear",
                      "quadratic-cost"),
        ),
    ]
    library.extend(statement_problems())  # an integral constraint and a DAE (issue 12)
    library.extend(phase_problems())  # a Trajectory of two phases (issue 13)
    library.extend(peer_problems())  # no controls; a smooth control (issue 23)
    return library
