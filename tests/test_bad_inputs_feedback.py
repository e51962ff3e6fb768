"""Bad inputs of the feedback, phase, refinement, export and statement API, table-driven.

The second half of `tests/test_bad_inputs.py` (same ``fun, args, exception, match`` style):
`MPC`, `TVLQR`, discrete `LQR`, `Trajectory`, `Refinement` and ``refine``, ``x_at`` /
``u_at``, `OCP.to_function` and `generate_c`, and the statement's `OCP.t`, `OCP.variable`,
`OCP.parameter`, `OCP.integral` and `OCP.subject_to_boundary`. Every row must raise the
named exception type (an ocpkit error, or the builtin it subclasses) before a solver runs,
and the message must name the argument (``match`` is a regex on the message).
"""

from __future__ import annotations

import os
import tempfile

import casadi as ca
import numpy as np
import pytest

from ocpkit.controllers import LQR, MPC, TVLQR, simulate
from ocpkit.dynamics import Model, PlanarQuadrotor, rollout
from ocpkit.errors import DimensionError, OCPDefinitionError, OptionError
from ocpkit.ocp import (
    OCP,
    DirectCollocation,
    FreeTime,
    MultipleShooting,
    ParametricTime,
    SingleShooting,
    Trajectory,
)
from ocpkit.ocp.export import generate_c
from ocpkit.ocp.refine import Refinement

NAN, INF = float("nan"), float("inf")
CASES = []


def case(fun, args, exception, match, kwargs=None, id=None):
    CASES.append(pytest.param(fun, args, kwargs or {}, exception, match, id=id))


def call(obj_factory, method, *args, **kw):
    """A row's `fun`: build a fresh object, then call `method` on it."""
    return getattr(obj_factory(), method)(*args, **kw)


# -- small builders (each call a fresh object, so rows do not share state) -----------------
def cart():
    return Model(["pos", "vel"], ["force"], lambda x, u, p: ca.vertcat(x["vel"], u["force"]),
                 control_bounds={"force": (-1.0, 1.0)})


def regulator(horizon=1.0):
    """A regulator with no initial state of its own (MPC measures it)."""
    o = OCP(cart(), horizon)
    o.minimize(running=lambda x, u: x["pos"] ** 2 + x["vel"] ** 2 + 0.1 * u["force"] ** 2)
    return o


def fixed():
    o = regulator()
    o.initial_state([1.0, 0.0])
    return o


def ms(N=4, **kw):
    return MultipleShooting(N=N, **kw)


def mpc(**kw):
    args = dict(ocp=regulator(), transcription=ms(integrator="rk4"))
    args.update(kw)
    return MPC(**args)


def with_parameter(name="w", value=(0.0, 0.0)):
    o = regulator()
    o.parameter(name, list(value))
    return o


def parametric_horizon(value):
    """A regulator on a `ParametricTime` horizon of 1 s, set to `value` before the MPC."""
    o = OCP(cart(), ParametricTime("T", 1.0))
    o.minimize(running=lambda x, u: x["pos"] ** 2 + 0.1 * u["force"] ** 2)
    o.set_parameter("T", value)
    return o


X2 = [1.0, 0.0]

# -- MPC: constructor -------------------------------------------------------------------
case(mpc, (), TypeError, r"`ocp`", dict(ocp=None))
case(mpc, (), TypeError, r"`ocp`", dict(ocp=cart()))
case(mpc, (), TypeError, r"`transcription`", dict(transcription=None))
case(mpc, (), TypeError, r"`transcription`", dict(transcription="ms"))
case(mpc, (), OptionError, r"`solver`.*snopt", dict(solver="snopt"))
case(mpc, (), OptionError, r"`solver`", dict(solver=3))
case(mpc, (), OptionError, r"tol_x", dict(solver_options={"ipopt": {"tol_x": 1e-6}}))
case(mpc, (), OptionError, r"`solver_options`", dict(solver_options=[("tol", 1e-6)]))
case(mpc, (), ValueError, r"`sampling_time`", dict(sampling_time=0.0))
case(mpc, (), ValueError, r"`sampling_time`", dict(sampling_time=-0.1))
case(mpc, (), ValueError, r"`sampling_time`", dict(sampling_time=NAN))
case(mpc, (), ValueError, r"`sampling_time`", dict(sampling_time=INF))
case(mpc, (), ValueError, r"`sampling_time`", dict(sampling_time="0.1"))
case(mpc, (), ValueError, r"`sampling_time`", dict(sampling_time=True))
case(mpc, (), ValueError, r"`sampling_time`.*free horizon",
     dict(ocp=OCP(cart(), FreeTime(guess=1.0))))
case(mpc, (), ValueError, r"`sampling_time`.*guess 1 s.*got 5 s",
     dict(ocp=OCP(cart(), FreeTime(guess=1.0)), sampling_time=5.0))
case(mpc, (), ValueError, r"`sampling_time`.*upper bound 2 s.*got 3 s",
     dict(ocp=OCP(cart(), FreeTime(guess=1.5, upper=2.0)), sampling_time=3.0))
case(mpc, (), ValueError, r"`sampling_time`.*tf = 1 s.*got 5 s", dict(sampling_time=5.0))
case(mpc, (), ValueError, r"`sampling_time`.*tf = 0.5 s.*got 0.8 s",
     dict(ocp=parametric_horizon(0.5), sampling_time=0.8))
case(mpc, (), ValueError, r"`max_iter`", dict(max_iter=0))
case(mpc, (), TypeError, r"`max_iter`", dict(max_iter=2.5))
case(mpc, (), TypeError, r"`max_iter`", dict(max_iter=True))
case(mpc, (), TypeError, r"`max_iter`", dict(max_iter="3"))
case(mpc, (), ValueError, r"`max_iter` must be <= 2\*\*31 - 1", dict(max_iter=2 ** 31))
case(mpc, (), ValueError, r"`max_time`", dict(max_time=0.0))
case(mpc, (), ValueError, r"`max_time`", dict(max_time=NAN))
case(mpc, (), ValueError, r"`max_time`", dict(max_time="1"))
case(mpc, (), OptionError, r"`max_time`.*ipopt", dict(max_time=1.0, solver="fatrop"))
case(mpc, (), OptionError, r"`max_time`.*ipopt", dict(max_time=1.0, solver="sqpmethod"))
case(mpc, (), OptionError, r"`real_time`.*sqpmethod", dict(real_time=True, solver="ipopt"))
case(mpc, (), TypeError, r"`real_time`", dict(real_time="yes", solver="sqpmethod"))
case(mpc, (), TypeError, r"`real_time`", dict(real_time=1))
case(mpc, (), ValueError, r"`on_failure`", dict(on_failure="ignore"))
case(mpc, (), ValueError, r"`on_failure`", dict(on_failure=None))
case(mpc, (), OptionError, r"`time_parameter`.*'t0'", dict(time_parameter="t0"))
case(mpc, (), OptionError, r"`time_parameter`", dict(time_parameter=3))
case(mpc, (), DimensionError, r"`time_parameter`.*scalar",
     dict(ocp=with_parameter("t0"), time_parameter="t0"))
case(mpc, (), ValueError, r"`warm_start`", dict(warm_start="dual"))
case(mpc, (), ValueError, r"`warm_start`", dict(warm_start=True))
case(mpc, (), OptionError, r"`solver`.*snopt", dict(cold_solver="snopt"))
case(mpc, (), OptionError, r"`solver`", dict(cold_solver=3))
case(mpc, (), OptionError, r"`cold_solver`", dict(solver="fatrop", cold_solver="sqpmethod"))
case(mpc, (), ValueError, r"`budget_tol`", dict(budget_tol=-1e-6))
case(mpc, (), ValueError, r"`budget_tol`", dict(budget_tol=NAN))
case(mpc, (), ValueError, r"`budget_tol`", dict(budget_tol="small"))
case(mpc, (), TypeError, r"`jit`", dict(jit="yes"))
case(mpc, (), TypeError, r"`jit`", dict(jit=None))

# -- MPC: the guess is used at the first call --------------------------------------------
case(call, (lambda: mpc(guess="straight"), "__call__", 0.0, X2), TypeError, r"`guess`")
case(call, (lambda: mpc(guess={"x": np.zeros((3, 7))}), "__call__", 0.0, X2), DimensionError,
     r"`guess\['x'\]`")
case(call, (lambda: mpc(guess={"xs": X2}), "__call__", 0.0, X2), OptionError, r"`guess`.*xs")
case(call, (lambda: mpc(guess={"u": [NAN]}), "__call__", 0.0, X2), DimensionError,
     r"`guess\['u'\]`")

# -- MPC: __call__(t, x) and set_parameter(name, value) ------------------------------------
case(call, (mpc, "__call__", NAN, X2), ValueError, r"`t`")
case(call, (mpc, "__call__", INF, X2), ValueError, r"`t`")
case(call, (mpc, "__call__", "now", X2), ValueError, r"`t`")
case(call, (mpc, "__call__", None, X2), ValueError, r"`t`")
case(call, (mpc, "__call__", 0.0, [1.0]), DimensionError, r"`x`.*\(2,\)")
case(call, (mpc, "__call__", 0.0, [1.0, 0.0, 0.0]), DimensionError, r"`x`")
case(call, (mpc, "__call__", 0.0, np.zeros((2, 2))), DimensionError, r"`x`.*stateful")
case(call, (mpc, "__call__", 0.0, [NAN, 0.0]), DimensionError, r"`x`.*finite")
case(call, (mpc, "__call__", 0.0, [INF, 0.0]), DimensionError, r"`x`.*finite")
case(call, (mpc, "__call__", 0.0, "ab"), DimensionError, r"`x`")
case(call, (mpc, "set_parameter", "wind", 1.0), OCPDefinitionError, r"parameter 'wind'")
case(call, (mpc, "set_parameter", 3, 1.0), OCPDefinitionError, r"parameter name")
case(call, (lambda: mpc(ocp=with_parameter()), "set_parameter", "w", 1.0), DimensionError,
     r"parameter 'w'.*\(2,\)")
case(call, (lambda: mpc(ocp=with_parameter()), "set_parameter", "w", [NAN, 0.0]),
     DimensionError, r"parameter 'w'.*finite")
case(call, (lambda: mpc(ocp=with_parameter()), "set_parameter", "w", "calm"), DimensionError,
     r"parameter 'w'")

# -- MPC as a stateful controller in rollout and simulate ---------------------------------
case(lambda: rollout(cart(), X2, mpc(), 0.1, steps=3, n_rollouts=2), (), ValueError,
     r"stateful.*`n_rollouts`")
case(lambda: rollout(cart(), np.zeros((2, 2)), mpc(), 0.1, steps=3), (), DimensionError, r"`x0`")
case(lambda: simulate(cart(), mpc(), [1.0, 0.0, 0.0], 0.1, 3), (), DimensionError, r"`x0`")
case(lambda: simulate(PlanarQuadrotor(), mpc(), np.zeros(6), 0.1, 3), (), DimensionError,
     r"`x`.*\(2,\)")
case(mpc, (), OCPDefinitionError, r"fatrop.*stage-wise",
     dict(transcription=SingleShooting(N=4), solver="fatrop"))

# -- TVLQR --------------------------------------------------------------------------------


class _Plan:
    t = np.linspace(0.0, 1.0, 4)
    x = np.zeros((4, 6))
    u = np.tile([4.905, 4.905], (3, 1))


class _NoU:
    t = np.linspace(0.0, 1.0, 4)
    x = np.zeros((4, 6))


class _Backwards(_Plan):
    t = np.array([0.0, 0.5, 0.4, 1.0])


def tv(**kw):
    args = dict(model=PlanarQuadrotor(), plan=_Plan(), Q=np.eye(6), R=np.eye(2))
    args.update(kw)
    return TVLQR(**args)


case(tv, (), TypeError, r"`model`", dict(model="quadrotor"))
case(tv, (), TypeError, r"`plan`", dict(plan=None))
case(tv, (), TypeError, r"`plan`.*u", dict(plan=_NoU()))
case(tv, (), ValueError, r"`plan.t`", dict(plan=_Backwards()))
case(tv, (), DimensionError, r"`Q`", dict(Q=np.eye(5)))
case(tv, (), ValueError, r"`Q`.*semidefinite", dict(Q=-np.eye(6)))
case(tv, (), ValueError, r"`R`.*definite", dict(R=-np.eye(2)))
case(tv, (), DimensionError, r"`R`", dict(R=[1.0, 1.0]))
case(tv, (), DimensionError, r"`Qf`", dict(Qf=np.eye(5)))
case(tv, (), DimensionError, r"`Qf`", dict(Qf=np.full((6, 6), NAN)))
case(tv, (), DimensionError, r"`Qf`", dict(Qf="identity"))
case(tv, (), ValueError, r"`Qf`.*symmetric", dict(Qf=np.triu(np.ones((6, 6)))))
case(tv, (), ValueError, r"`Qf`.*semidefinite", dict(Qf=-np.eye(6)))
case(tv, (), ValueError, r"`grid`", dict(grid=0))
case(tv, (), TypeError, r"`grid`", dict(grid=2.5))
case(tv, (), TypeError, r"`saturate`", dict(saturate="yes"))
case(tv, (), OCPDefinitionError, r"parameter.*mass2", dict(params={"mass2": 1.0}))
case(tv, (), DimensionError, r"`params`", dict(params=[1.0] * 17))
case(tv, (), ValueError, r"`rtol`", dict(rtol=0.0))
case(tv, (), ValueError, r"`rtol`", dict(rtol=NAN))
case(tv, (), ValueError, r"`rtol`", dict(rtol="tight"))
case(tv, (), ValueError, r"`atol`", dict(atol=-1.0))
case(tv, (), ValueError, r"`atol`", dict(atol=INF))
case(call, (tv, "__call__", NAN, np.zeros(6)), ValueError, r"`t`")
case(call, (tv, "__call__", 0.0, np.zeros(5)), DimensionError, r"`x`")
case(call, (tv, "__call__", 0.0, np.full(6, NAN)), DimensionError, r"`x`.*finite")
case(call, (tv, "gain", NAN), ValueError, r"`t`")
case(call, (tv, "gain", "start"), ValueError, r"`t`")
case(call, (tv, "nominal", NAN), ValueError, r"`t`")

# -- discrete LQR ---------------------------------------------------------------------


def dlqr(**kw):
    m = PlanarQuadrotor()
    args = dict(model=m, x_ref=np.zeros(6), u_ref=np.full(2, m.hover_thrust), Q=np.eye(6),
                R=np.eye(2), discrete=True, dt=0.1)
    args.update(kw)
    return LQR(**args)


case(dlqr, (), ValueError, r"`dt`.*required", dict(dt=None))
case(dlqr, (), ValueError, r"`dt`", dict(dt=0.0))
case(dlqr, (), ValueError, r"`dt`", dict(dt=-0.1))
case(dlqr, (), ValueError, r"`dt`", dict(dt=NAN))
case(dlqr, (), ValueError, r"`dt`", dict(dt=INF))
case(dlqr, (), ValueError, r"`dt`", dict(dt="0.1"))
case(dlqr, (), ValueError, r"`dt`", dict(dt=True))
case(dlqr, (), ValueError, r"`dt`.*only applies", dict(discrete=False))
case(dlqr, (), TypeError, r"`discrete`", dict(discrete="yes"))
case(dlqr, (), TypeError, r"`discrete`", dict(discrete=1))
case(dlqr, (), DimensionError, r"`Q`", dict(Q=np.eye(5)))
case(call, (dlqr, "__call__", NAN, np.zeros(6)), ValueError, r"`t`")

# -- Trajectory: phases, links, solve ------------------------------------------------------


def phase():
    o = OCP(cart(), FreeTime(guess=1.0))
    o.minimize(terminal=lambda xf, tf: tf)
    return o


def traj(**kw):
    a, b = phase(), phase()
    a.initial_state([0.0, 0.0])
    b.final_state([1.0, 0.0])
    return Trajectory([a, b], **kw)


def _same_phase_twice():
    p = phase()
    return Trajectory([p, p])


def _link(*args):
    return traj().link(*args)


def _vel(xf, x0):
    return xf["vel"] == x0["vel"]


case(Trajectory, (phase(),), OCPDefinitionError, r"`phases`")
case(Trajectory, ([],), OCPDefinitionError, r"`phases`")
case(Trajectory, ("ab",), OCPDefinitionError, r"`phases`")
case(Trajectory, ([phase(), 1],), OCPDefinitionError, r"`phases\[1\]`")
case(_same_phase_twice, (), OCPDefinitionError, r"`phases`.*twice")
case(traj, (), OCPDefinitionError, r"`continuity`", dict(continuity="yes"))
case(traj, (), OCPDefinitionError, r"`continuity`", dict(continuity=1))
case(traj, (), OCPDefinitionError, r"`names`", dict(names=["climb"]))
case(traj, (), OCPDefinitionError, r"`names`", dict(names="ab"))
case(traj, (), OCPDefinitionError, r"`names`", dict(names=["a", 2]))
case(_link, (-1, 1, _vel), OCPDefinitionError, r"`i`")
case(_link, (0, 2, _vel), OCPDefinitionError, r"`j`")
case(_link, (1, 1, _vel), OCPDefinitionError, r"`i`.*less than `j`")
case(_link, (1, 0, _vel), OCPDefinitionError, r"`i`.*less than `j`")
case(_link, (True, 1, _vel), OCPDefinitionError, r"`i`")
case(_link, (0.0, 1, _vel), OCPDefinitionError, r"`i`")
case(_link, (0, 1, "xf == x0"), OCPDefinitionError, r"`relation`")
case(_link, (0, 1, lambda xf: xf["vel"] == 0), OCPDefinitionError, r"`relation`.*2 arguments")
case(_link, (0, 1, lambda xf, x0: -1 <= xf["vel"] <= 1), OCPDefinitionError,
     r"`relation`.*chained")
case(_link, (0, 1, lambda xf, x0: xf["nope"] == x0["vel"]), OCPDefinitionError, r"nope")
case(_link, (0, 1, lambda xf, x0: xf["vel"] + x0["vel"]), OCPDefinitionError,
     r"`relation`.*relation")
case(_link, (0, 1, lambda xf, x0: None), OCPDefinitionError, r"`relation`")
case(_link, (0, 1, lambda xf, x0: xf["vel"] == NAN), OCPDefinitionError, r"`relation`.*NaN")
case(call, (traj, "set_parameter", "w", 1.0), OCPDefinitionError, r"`name`.*'w'")
case(call, (traj, "solve", "ms"), OCPDefinitionError, r"`transcription`")
case(call, (traj, "solve", [ms(3)]), OCPDefinitionError, r"`transcription`.*2")
case(call, (traj, "solve", [ms(3), "ms"]), OCPDefinitionError, r"`transcription\[1\]`")
case(call, (traj, "solve", ms(3)), OptionError, r"`solver`", dict(solver="snopt"))
case(call, (traj, "solve", ms(3)), OptionError, r"tol_x",
     dict(solver_options={"ipopt": {"tol_x": 1e-6}}))
case(call, (traj, "solve", ms(3)), OptionError, r"`solver_options`", dict(solver_options=[1]))
case(call, (traj, "solve", ms(3)), OCPDefinitionError, r"`guess`", dict(guess="previous"))
case(call, (traj, "solve", ms(3)), OCPDefinitionError, r"`guess`.*length 1", dict(guess=[None]))
case(call, (traj, "solve", ms(3)), DimensionError, r"`guess\['x'\]`",
     dict(guess=[{"x": np.zeros((9, 9))}, None]))
case(call, (traj, "solve", ms(3)), OptionError, r"`guess`.*xs", dict(guess=[{"xs": 1}, None]))
case(call, (traj, "build", ms(3)), OptionError, r"`solver`", dict(solver="snopt"))


def _guess_of_one_phase():
    one = phase()
    one.initial_state([0.0, 0.0])
    one.final_state([1.0, 0.0])
    return traj().solve(ms(3), guess=Trajectory([one]).solve(ms(3)))


case(_guess_of_one_phase, (), OCPDefinitionError, r"`guess` has 1 phases.*2")


def three(declare=None):
    """Three free-time phases; `declare(k, ocp)` adds to phase k."""
    ps = [phase() for _ in range(3)]
    ps[0].initial_state([0.0, 0.0])
    ps[2].final_state([1.0, 0.0])
    for k, o in enumerate(ps):
        if declare is not None:
            declare(k, o)
    return Trajectory(ps)


def _solve_three(declare=None, link=None, solver="fatrop", transcription=None):
    t = three(declare)
    if link is not None:
        t.link(*link)
    return t.solve(transcription or ms(3), solver=solver)


def _parameter_sizes(k, o):
    o.parameter("w", [0.0] * (k + 1))


def _parameter_values(k, o):
    o.parameter("w", float(k))


def _variable_in_0_and_2(k, o):
    if k != 1:
        o.variable("k", guess=1.0)


def _time_in_phase_1(k, o):
    if k == 1:
        o.subject_to_path(lambda x, u: o.t <= 10.0)


case(_solve_three, (), OCPDefinitionError, r"phase 0: .*fatrop needs a stage-wise NLP",
     dict(transcription=SingleShooting(N=3)))
case(_solve_three, (None, (0, 2, lambda xf, x0: xf["pos"] <= x0["pos"])), OCPDefinitionError,
     r"`link` relation.*stage-wise")
case(_solve_three, (_parameter_sizes,), OCPDefinitionError, r"parameter 'w'.*one size",
     dict(solver="ipopt"))
case(_solve_three, (_parameter_values,), OCPDefinitionError,
     r"parameter 'w'.*`Trajectory.set_parameter`", dict(solver="ipopt"))
case(_solve_three, (_variable_in_0_and_2,), OCPDefinitionError,
     r"design variable 'k'.*stage-wise")
case(_solve_three, (_time_in_phase_1,), OCPDefinitionError, r"phase 1: uses `ocp.t`.*stage-wise")

# -- Refinement and OCP.solve(refine=...) --------------------------------------------------
case(Refinement, (0.0,), OCPDefinitionError, r"`tol`")
case(Refinement, (-1e-6,), OCPDefinitionError, r"`tol`")
case(Refinement, (NAN,), OCPDefinitionError, r"`tol`")
case(Refinement, (INF,), OCPDefinitionError, r"`tol`")
case(Refinement, ("1e-6",), OCPDefinitionError, r"`tol`")
case(Refinement, (True,), OCPDefinitionError, r"`tol`")
case(Refinement, (1e-6,), ValueError, r"`max_rounds`", dict(max_rounds=0))
case(Refinement, (1e-6,), TypeError, r"`max_rounds`", dict(max_rounds=2.0))
case(Refinement, (1e-6,), TypeError, r"`max_intervals`", dict(max_intervals=2.5))
case(Refinement, (1e-6,), ValueError, r"`max_split`", dict(max_split=1))
case(Refinement, (1e-6,), ValueError, r"`points`", dict(points=0))
case(Refinement, (1e-6,), OCPDefinitionError, r"`strategy`", dict(strategy="h"))
case(Refinement, (1e-6,), OCPDefinitionError, r"`strategy`", dict(strategy=["split"]))
case(Refinement, (1e-6,), OCPDefinitionError, r"`max_degree`", dict(max_degree=10))
case(Refinement, (1e-6,), ValueError, r"`max_degree`", dict(max_degree=0))
for bad in ("1e-6", True, [1e-6]):
    case(call, (fixed, "solve", DirectCollocation(N=3)), OCPDefinitionError, r"`refine`",
         dict(refine=bad))
for bad in (0.0, -1e-6, NAN):
    case(call, (fixed, "solve", DirectCollocation(N=3)), OCPDefinitionError, r"`tol`",
         dict(refine=bad))

# -- x_at / u_at: times outside the horizon ------------------------------------------------
_SOL = {}


def sol():
    if "s" not in _SOL:
        _SOL["s"] = fixed().solve(ms(4))
    return _SOL["s"]


for method in ("x_at", "u_at"):
    case(call, (sol, method, NAN), DimensionError, r"`t`.*NaN")
    case(call, (sol, method, [0.5, NAN]), DimensionError, r"`t`.*NaN")
    case(call, (sol, method, None), DimensionError, r"`t`")
    case(call, (sol, method, 1.5), DimensionError, r"`t`.*horizon \[0, 1\]")
    case(call, (sol, method, -0.1), DimensionError, r"`t`.*horizon")
    case(call, (sol, method, INF), DimensionError, r"`t`.*horizon")
    case(call, (sol, method, [0.0, 2.0, 3.0]), DimensionError, r"`t`.*2 of 3 outside")
    case(call, (sol, method, np.zeros((2, 2))), DimensionError, r"`t`.*1-dimensional")
    case(call, (sol, method, "end"), DimensionError, r"`t`.*number")

# -- OCP.to_function and generate_c -------------------------------------------------------
case(call, (regulator, "to_function", "ms"), TypeError, r"`transcription`")
case(call, (regulator, "to_function", ms(3)), OptionError, r"`solver`", dict(solver="snopt"))
case(call, (regulator, "to_function", ms(3)), OptionError, r"tol_x",
     dict(solver_options={"tol_x": 1e-6}))
case(call, (regulator, "to_function", ms(3)), OptionError, r"`solver_options`",
     dict(solver_options=[1]))
case(call, (regulator, "to_function", ms(3)), TypeError, r"nme", dict(nme="f"))
case(call, (regulator, "to_function", ms(3)), ValueError, r"`name`", dict(name="ocp plan"))
case(call, (regulator, "to_function", ms(3)), ValueError, r"`name`", dict(name="1plan"))
case(call, (regulator, "to_function", ms(3)), ValueError, r"`name`", dict(name=3))
case(call, (regulator, "to_function", ms(3)), TypeError, r"`with_guess`",
     dict(with_guess="yes"))
case(call, (regulator, "to_function", ms(3)), TypeError, r"`measured_initial`",
     dict(measured_initial="no"))


_NEVER_WRITTEN = os.path.join(tempfile.gettempdir(), "ocpkit-bad-inputs-never-written")


def gen(ocp=regulator, transcription=None, directory=_NEVER_WRITTEN, **kw):
    """`generate_c`; every row raises before the folder is made."""
    return generate_c(ocp() if callable(ocp) else ocp, transcription or ms(3), directory, **kw)


case(gen, (), TypeError, r"`ocp`", dict(ocp="ocp"))
case(gen, (), TypeError, r"`transcription`", dict(transcription="ms"))
case(gen, (), TypeError, r"`directory`", dict(directory=None))
case(gen, (), TypeError, r"`directory`", dict(directory=3))
case(gen, (), ValueError, r"`directory`.*not a folder", dict(directory=__file__))
case(gen, (), OptionError, r"qrqp.*qpoases", dict(solver_options={"qpsol": "qpoases"}))
case(gen, (), OptionError, r"max_itr", dict(solver_options={"max_itr": 3}))
case(gen, (), OptionError, r"`solver_options`", dict(solver_options=[("max_iter", 3)]))
case(gen, (), ValueError, r"`name`", dict(name="my-plan"))
case(gen, (), ValueError, r"`name`", dict(name="../plan"))
case(gen, (), TypeError, r"`with_header`", dict(with_header="no"))
case(gen, (), TypeError, r"`with_guess`", dict(with_guess=None))

# -- the statement: OCP.t, variable, parameter, integral, subject_to_boundary --------------


def _uses_t(where):
    o = fixed()
    if where == "final":
        o.subject_to_final(lambda xf, tf: o.t <= 1.0)
    elif where == "terminal":
        o.minimize(terminal=lambda xf, tf: o.t)
    else:
        o.subject_to_boundary(lambda x0, xf, tf: o.t <= 1.0)


def _variable(*args, **kw):
    return regulator().variable(*args, **kw)


def _twice(first, second):
    o = regulator()
    getattr(o, first)("k", 1.0)
    getattr(o, second)("k", 1.0)


def _integral(integrand):
    return regulator().integral(integrand)


def _integral_in(where):
    o = regulator()
    E = o.integral(lambda x, u: u["force"] ** 2)
    if where == "integrand":
        o.integral(lambda x, u: E)
    elif where == "running":
        o.minimize(running=lambda x, u: E)
    else:
        o.subject_to_path(lambda x, u: E <= 1.0)


def _boundary(constraint):
    return regulator().subject_to_boundary(constraint)


def _set_t():
    regulator().t = ca.SX.sym("t")


case(_set_t, (), AttributeError, r"'t'")
for where in ("final", "terminal", "boundary"):
    case(_uses_t, (where,), OCPDefinitionError, rf"{where}.*`ocp.t`.*`tf`")
case(_variable, ("1k",), OCPDefinitionError, r"variable `name`")
case(_variable, (3,), OCPDefinitionError, r"variable `name`")
case(_variable, ("pos",), OCPDefinitionError, r"variable `name`.*state 'pos'")
case(_variable, ("force",), OCPDefinitionError, r"variable `name`.*control 'force'")
case(_twice, ("variable", "variable"), OCPDefinitionError, r"`name` 'k'.*already")
case(_twice, ("parameter", "variable"), OCPDefinitionError, r"`name` 'k'.*already")
case(_twice, ("variable", "parameter"), OCPDefinitionError, r"`name` 'k'.*already")
case(_variable, ("k",), OCPDefinitionError, r"'k' guess", dict(guess="one"))
case(_variable, ("k",), OCPDefinitionError, r"'k' guess.*NaN", dict(guess=NAN))
case(_variable, ("k",), OCPDefinitionError, r"'k' guess.*finite", dict(guess=INF))
case(_variable, ("k",), OCPDefinitionError, r"'k' lower.*NaN", dict(lower=NAN))
case(_variable, ("k",), OCPDefinitionError, r"'k' upper", dict(upper="big"))
case(_variable, ("k",), OCPDefinitionError, r"`lower` 2.0 > `upper` 1.0",
     dict(lower=2.0, upper=1.0))
case(_variable, ("k",), OCPDefinitionError, r"`lower`.*`upper`.*no finite value",
     dict(lower=INF, upper=INF))
case(_variable, ("k",), OCPDefinitionError, r"`lower`.*`upper`.*no finite value",
     dict(lower=-INF, upper=-INF))
case(_variable, ("k",), OCPDefinitionError, r"`guess`, `lower` and `upper`",
     dict(guess=[0.0, 0.0], lower=[0.0, 0.0, 0.0]))
case(_variable, ("k",), OCPDefinitionError, r"'k' lower", dict(guess=[]))
case(_variable, ("k",), OCPDefinitionError, r"'k' guess.*vector", dict(guess=np.zeros((2, 2))))
case(_variable, ("k",), OCPDefinitionError, r"'k' guess.*numeric", dict(guess=True))
case(_variable, ("k",), OCPDefinitionError, r"'k' lower.*numeric", dict(lower=False))


def _solve_with_variable_guess(value):
    o = fixed()
    o.variable("k", guess=1.0)
    return o.solve(ms(3), guess={"variables": value})


case(_solve_with_variable_guess, ({"kk": 1.0},), OCPDefinitionError,
     r"`guess\['variables'\]`.*kk")
case(_solve_with_variable_guess, ({"k": [1.0, 2.0]},), OCPDefinitionError,
     r"`guess\['variables'\]\['k'\]`.*\(1,\)")
case(_solve_with_variable_guess, ({"k": True},), OCPDefinitionError,
     r"`guess\['variables'\]\['k'\]`.*numeric")
case(_solve_with_variable_guess, ({"k": NAN},), OCPDefinitionError,
     r"`guess\['variables'\]\['k'\]`.*NaN")
case(_solve_with_variable_guess, (1.0,), TypeError, r"`guess\['variables'\]`.*dict")
case(call, (regulator, "parameter", "force", 1.0), OCPDefinitionError,
     r"parameter `name`.*control 'force'")
case(call, (regulator, "parameter", "pos", 1.0), OCPDefinitionError,
     r"parameter `name`.*state 'pos'")
case(call, (regulator, "parameter", "a", True), OCPDefinitionError, r"`value`.*'a'")
case(_twice, ("parameter", "parameter"), OCPDefinitionError, r"`name` 'k'.*already")
case(_integral, (3,), OCPDefinitionError, r"`integrand`")
case(_integral, (lambda x: x["pos"],), OCPDefinitionError, r"`integrand`.*2 arguments")
case(_integral, (lambda x, u: ca.vertcat(x["pos"], x["vel"]),), OCPDefinitionError,
     r"`integrand`.*scalar")
case(_integral, (lambda x, u: None,), OCPDefinitionError, r"`integrand`")
case(_integral, (lambda x, u: "pos",), OCPDefinitionError, r"`integrand`")
case(_integral, (lambda x, u: ca.MX.sym("q"),), OCPDefinitionError, r"`integrand`")
case(_integral, (lambda x, u: x["nope"],), OCPDefinitionError, r"nope")
case(_integral, (lambda x, u: x["pos"] >= 0,), OCPDefinitionError, r"`integrand`.*relation")
case(_integral, (lambda x, u: NAN,), OCPDefinitionError, r"`integrand`.*finite")
case(_integral, (lambda x, u: INF * x["pos"],), OCPDefinitionError, r"`integrand`.*inf")
case(_integral, (lambda x, u: ca.SX.sym("q") * x["pos"],), OCPDefinitionError,
     r"`integrand`.*\['q'\]")
case(_integral, (lambda x, u: -1 <= x["pos"] <= 1,), OCPDefinitionError, r"`integrand`.*chained")
for where in ("integrand", "running", "path"):
    case(_integral_in, (where,), OCPDefinitionError, rf"{where}.*uses an integral")
case(_boundary, (3,), OCPDefinitionError, r"`constraint`")
case(_boundary, (lambda x0, xf: x0["pos"] == xf["pos"],), OCPDefinitionError,
     r"`constraint`.*3 arguments")
case(_boundary, (lambda x0, xf, tf: x0["pos"] + xf["pos"],), OCPDefinitionError,
     r"boundary constraint 0.*relation")
case(_boundary, (lambda x0, xf, tf: None,), OCPDefinitionError, r"boundary constraint 0")
case(_boundary, (lambda x0, xf, tf: 1 == 0,), OCPDefinitionError, r"boundary constraint 0")
case(_boundary, (lambda x0, xf, tf: x0["nope"] == 0,), OCPDefinitionError, r"nope")
case(_boundary, (lambda x0, xf, tf: -1 <= x0["pos"] <= 1,), OCPDefinitionError,
     r"`constraint`.*chained")
case(_boundary, (lambda x0, xf, tf: x0["pos"] == NAN,), OCPDefinitionError,
     r"boundary constraint 0.*NaN")
case(_boundary, (lambda x0, xf, tf: ca.SX.sym("q") == xf["pos"],), OCPDefinitionError,
     r"boundary constraint 0.*\['q'\]")
case(_boundary, (lambda x0, xf, tf: ca.MX.sym("q") == 0,), OCPDefinitionError,
     r"boundary constraint 0")


@pytest.mark.parametrize("fun, args, kwargs, exception, match", CASES)
def test_bad_input(fun, args, kwargs, exception, match):
    with pytest.raises(exception, match=match):
        fun(*args, **kwargs)


def test_the_table_is_large():
    assert len(CASES) >= 240
