"""Bad inputs, table-driven (python-control's ``fun, args, exception, match`` style).

Every public argument that can be given a wrong value has a row here: the call must raise
the named exception type (an ocpkit error, which subclasses the builtin) before anything is
built, and the message must name the argument (``match`` is a regex on the message). Grow
the table with every new public argument.
"""

from __future__ import annotations

import re

import casadi as ca
import numpy as np
import pytest

from ocpkit.controllers import LQR, GainScheduledLQR, simulate
from ocpkit.dynamics import DoubleIntegrator, Model, PlanarQuadrotor, Unicycle, WindField, rollout
from ocpkit.errors import DimensionError, OCPDefinitionError, OptionError
from ocpkit.ocp import OCP, DirectCollocation, FreeTime, MultipleShooting, SingleShooting

NAN, INF = float("nan"), float("inf")


# -- small builders (each call a fresh object, so rows do not share state) -----------------
def _ode2(x, u, p):
    return ca.vertcat(x["pos"], u["force"])


def model(ode=_ode2, states=("pos", "vel"), controls=("force",), **kw):
    return Model(list(states), list(controls), ode, **kw)


def di():
    return DoubleIntegrator()


def ocp(horizon=2.0):
    o = OCP(model(lambda x, u, p: ca.vertcat(x["vel"], u["force"])), horizon)
    o.initial_state([0.0, 0.0])
    o.final_state([1.0, 0.0])
    o.minimize(running=lambda x, u: u["force"] ** 2)
    return o


def field():
    return WindField([0, 1], [0, 1], [[0, 0], [1, 1]], [[0, 0], [0, 0]])


def quad_lqr(**kw):
    m = PlanarQuadrotor()
    args = dict(x_ref=np.zeros(6), u_ref=np.full(2, m.hover_thrust), Q=np.eye(6), R=np.eye(2))
    args.update(kw)
    return LQR(m, **args)


def _di_plan():
    """A feasible plan of the double integrator (solved once, for the TVLQR rows)."""
    o = OCP(DoubleIntegrator(), 1.0)
    o.initial_state([0.0, 0.0, 0.0, 0.0])
    o.final_state([0.1, 0.0, 0.0, 0.0])
    o.minimize(running=lambda x, u: u["ax"] ** 2 + u["ay"] ** 2)
    return o.solve(MultipleShooting(N=4))


def call(obj_factory, method, *args, **kw):
    """A row's `fun`: build a fresh object, then call `method` on it."""
    return getattr(obj_factory(), method)(*args, **kw)


def solve(*args, **kw):
    return ocp().solve(*args, **kw)


def ms(**kw):
    return MultipleShooting(**kw)


U2 = np.zeros((10, 2))
CASES = []


def case(fun, args, exception, match, kwargs=None, id=None):
    CASES.append(pytest.param(fun, args, kwargs or {}, exception, match, id=id))


# -- Model ------------------------------------------------------------------------------
case(Model, ("pos", ["f"], _ode2), OCPDefinitionError, r"`states`")
case(Model, ([1], ["f"], _ode2), OCPDefinitionError, r"`states`")
case(Model, (["a b"], ["f"], _ode2), OCPDefinitionError, r"`states`")
case(Model, (["a", "a"], ["f"], _ode2), OCPDefinitionError, r"`states`")
case(Model, ([], [], lambda x, u, p: ca.SX(0, 1)), OCPDefinitionError, r"`states`")
case(Model, (["p"], "f", _ode2), OCPDefinitionError, r"`controls`")
case(Model, (["p"], [None], _ode2), OCPDefinitionError, r"`controls`")
case(Model, (["p"], ["p"], lambda x, u, p: u["p"]), OCPDefinitionError, r"`controls`")
case(Model, (["p", "v"], ["f"], "ode"), OCPDefinitionError, r"`ode`")
case(Model, (["p", "v"], ["f"], None), OCPDefinitionError, r"`ode`")
case(Model, (["pos", "vel"], ["force"], lambda x, u, p: None), OCPDefinitionError, r"`ode`")
case(Model, (["pos", "vel"], ["force"], lambda x, u, p: "x"), OCPDefinitionError, r"`ode`")
case(Model, (["pos", "vel"], ["force"], lambda x, u, p: [x["vel"]]), DimensionError, r"`ode`")
case(Model, (["pos", "vel"], ["force"], lambda x, u, p: [x["vel"], [u["force"]], 1]),
     (DimensionError, OCPDefinitionError), r"`ode`")
case(Model, (["pos", "vel"], ["force"], lambda x, u, p: ca.vertcat(x["vel"], ca.SX.sym("k"))),
     OCPDefinitionError, r"`ode`.*k")
case(Model, (["pos", "vel"], ["force"], lambda x, u, p: ca.vertcat(x["vel"], ca.MX.sym("k"))),
     OCPDefinitionError, r"`ode`")
case(Model, (["pos", "vel"], ["force"], lambda x, u, p: ca.vertcat(x["vel"], x["nope"])),
     OCPDefinitionError, r"nope")
case(Model, (["pos", "vel"], ["force"], lambda x, u, p: ca.vertcat(x["vel"], u["force"] > 0)),
     OCPDefinitionError, r"`ode`")
case(Model, (["pos", "vel"], ["force"], lambda x, u, p: ca.vertcat(x["vel"], NAN)),
     OCPDefinitionError, r"`ode`")
case(Model, (["pos", "vel"], ["force"], lambda x, u, p: [1.0, INF]), OCPDefinitionError, r"`ode`")
case(Model, (["pos", "vel"], ["force"], lambda x: x), OCPDefinitionError, r"`ode`")
case(Model, (["pos", "vel"], ["force"], _ode2), DimensionError, r"`params\['m'\]`",
     dict(params={"m": "heavy"}))
case(Model, (["pos", "vel"], ["force"], _ode2), DimensionError, r"`params\['m'\]`",
     dict(params={"m": NAN}))
case(Model, (["pos", "vel"], ["force"], _ode2), DimensionError, r"`params\['m'\]`",
     dict(params={"m": [1.0, 2.0]}))
case(Model, (["pos", "vel"], ["force"], _ode2), OCPDefinitionError, r"`params`",
     dict(params={"1m": 1.0}))
case(Model, (["pos", "vel"], ["force"], _ode2), OCPDefinitionError, r"`params`",
     dict(params=[("m", 1.0), 3]))
case(Model, (["pos", "vel"], ["force"], _ode2), OCPDefinitionError, r"`control_bounds",
     dict(control_bounds={"force": (1, -1)}))
case(Model, (["pos", "vel"], ["force"], _ode2), OCPDefinitionError, r"`control_bounds",
     dict(control_bounds={"force": (NAN, 1)}))
case(Model, (["pos", "vel"], ["force"], _ode2), OCPDefinitionError, r"`control_bounds",
     dict(control_bounds={"force": (INF, INF)}))
case(Model, (["pos", "vel"], ["force"], _ode2), OCPDefinitionError, r"`control_bounds",
     dict(control_bounds={"force": (-INF, -INF)}))
case(Model, (["pos", "vel"], ["force"], _ode2), OCPDefinitionError, r"`control_bounds",
     dict(control_bounds={"force": 1.0}))
case(Model, (["pos", "vel"], ["force"], _ode2), OCPDefinitionError, r"`control_bounds",
     dict(control_bounds={"force": ("a", "b")}))
case(Model, (["pos", "vel"], ["force"], _ode2), OCPDefinitionError, r"`control_bounds",
     dict(control_bounds={"force": (1, 2, 3)}))
case(Model, (["pos", "vel"], ["force"], _ode2), OCPDefinitionError, r"control.*thrust",
     dict(control_bounds={"thrust": (0, 1)}))
case(Model, (["pos", "vel"], ["force"], _ode2), OCPDefinitionError, r"`control_bounds",
     dict(control_bounds=[("force", (0, 1))]))
case(Model, (["pos", "vel"], ["force"], _ode2), OCPDefinitionError, r"`state_bounds",
     dict(state_bounds={"pos": (2, 1)}))
case(Model, (["pos", "vel"], ["force"], _ode2), OCPDefinitionError, r"`state_bounds",
     dict(state_bounds={"pos": (NAN, NAN)}))
case(Model, (["pos", "vel"], ["force"], _ode2), OCPDefinitionError, r"`state_bounds",
     dict(state_bounds={"pos": (INF, INF)}))
case(Model, (["pos", "vel"], ["force"], _ode2), OCPDefinitionError, r"state.*acc",
     dict(state_bounds={"acc": (0, 1)}))
case(Model, (["pos", "vel"], ["force"], _ode2), OCPDefinitionError, r"`name`",
     dict(name="my model"))
case(Model, (["pos", "vel"], ["force"], _ode2), OCPDefinitionError, r"`name`", dict(name=""))
case(Model, (["pos", "vel"], ["force"], _ode2), OCPDefinitionError, r"`disturbances`",
     dict(disturbances="wind"))
case(Model, (["pos", "vel"], ["force"], _ode2), OCPDefinitionError, r"`disturbances`",
     dict(disturbances=["w", "w"]))
case(Model, (["pos", "vel"], ["force"], _ode2), TypeError, r"colour", dict(colour="red"))
# Model methods
X4, U2_ = [0, 0, 0, 0], [0, 0]
case(call, (di, "ode", [0, 0], U2_), DimensionError, r"`x`")
case(call, (di, "ode", [0, 0, 0, "a"], U2_), DimensionError, r"`x`")
case(call, (di, "ode", X4, [0]), DimensionError, r"`u`")
case(call, (di, "ode", [0, 0, 0, NAN], U2_), DimensionError, r"`x`")
case(call, (di, "ode", X4, [INF, 0]), DimensionError, r"`u`")
case(call, (di, "linearize", X4, [0, 0, 0]), DimensionError, r"`u")
case(call, (di, "linearize", [NAN, 0, 0, 0], U2_), DimensionError, r"`x")
case(call, (di, "discretize", 0.0), ValueError, r"`dt`")
case(call, (di, "discretize", -1.0), ValueError, r"`dt`")
case(call, (di, "discretize", NAN), ValueError, r"`dt`")
case(call, (di, "discretize", "0.1"), ValueError, r"`dt`")
case(call, (di, "discretize", 0.1, "heun"), OCPDefinitionError, r"`method`")
case(call, (di, "discretize", 0.1, "euler", 0), ValueError, r"`substeps`")
case(call, (di, "discretize", 0.1, "euler", 1.5), TypeError, r"`substeps`")
case(call, (di, "step_function", ""), OCPDefinitionError, r"`method`")
case(call, (di, "step_function", None), OCPDefinitionError, r"`method`")
case(call, (di, "with_params",), OCPDefinitionError, r"mass", dict(mass=2.0))
case(call, (PlanarQuadrotor, "with_params",), DimensionError, r"`m`", dict(m="heavy"))
case(call, (PlanarQuadrotor, "with_params",), DimensionError, r"`m`", dict(m=NAN))
case(call, (di, "state_index", "speed"), OCPDefinitionError, r"speed")
case(call, (di, "control_index", 3), OCPDefinitionError, r"control")

# -- OCP --------------------------------------------------------------------------------
case(OCP, ("model", 1.0), TypeError, r"`model`")
case(OCP, (None, 1.0), TypeError, r"`model`")
case(OCP, (Unicycle(), "10"), OCPDefinitionError, r"`horizon`")
case(OCP, (Unicycle(), None), OCPDefinitionError, r"`horizon`")
case(OCP, (Unicycle(), True), OCPDefinitionError, r"`horizon`")
case(OCP, (Unicycle(), -1.0), OCPDefinitionError, r"`tf`")
case(OCP, (Unicycle(), 0.0), OCPDefinitionError, r"`tf`")
case(OCP, (Unicycle(), NAN), OCPDefinitionError, r"`tf`")
case(OCP, (Unicycle(), INF), OCPDefinitionError, r"`tf`")
case(OCP, (Unicycle(), [1.0]), OCPDefinitionError, r"`horizon`")
case(FreeTime, ("20",), OCPDefinitionError, r"`guess`")
case(FreeTime, (None,), OCPDefinitionError, r"`guess`")
case(FreeTime, (NAN,), OCPDefinitionError, r"`guess`")
case(FreeTime, (-1.0,), OCPDefinitionError, r"`guess`")
case(FreeTime, (1.0, -1.0), OCPDefinitionError, r"`lower`")
case(FreeTime, (1.0, "0"), OCPDefinitionError, r"`lower`")
case(FreeTime, (1.0, NAN), OCPDefinitionError, r"`lower`")
case(FreeTime, (1.0, 0.0, 0.5), OCPDefinitionError, r"`guess`")
case(FreeTime, (1.0, 2.0, 1.0), OCPDefinitionError, r"`upper`")
case(FreeTime, (1.0, 0.0, NAN), OCPDefinitionError, r"`upper`")
case(FreeTime, (1.0, 0.0, "5"), OCPDefinitionError, r"`upper`")
case(FreeTime, (True,), OCPDefinitionError, r"`guess`")
case(call, (ocp, "initial_state", [0.0]), DimensionError, r"`initial_state`")
case(call, (ocp, "initial_state", [0.0, NAN]), DimensionError, r"`initial_state`")
case(call, (ocp, "initial_state", [0.0, INF]), DimensionError, r"`initial_state`")
case(call, (ocp, "initial_state", ["a", "b"]), DimensionError, r"`initial_state`")
case(call, (ocp, "initial_state", [[0.0, 0.0], [1.0, 1.0]]), DimensionError, r"`initial_state`")
case(call, (ocp, "initial_state",), OCPDefinitionError, r"state.*speed", dict(speed=1.0))
case(call, (ocp, "initial_state",), DimensionError, r"`initial_state\['pos'\]`", dict(pos=NAN))
case(call, (ocp, "initial_state",), DimensionError, r"`initial_state\['pos'\]`", dict(pos="a"))
case(call, (ocp, "initial_state",), DimensionError, r"`initial_state\['pos'\]`",
     dict(pos=[1.0, 2.0]))
case(call, (ocp, "initial_state", [0.0, 0.0]), OCPDefinitionError, r"`initial_state`",
     dict(pos=1.0))
case(call, (ocp, "initial_state",), OCPDefinitionError, r"`initial_state`")
case(call, (ocp, "final_state", [1.0, 2.0, 3.0]), DimensionError, r"`final_state`")
case(call, (ocp, "final_state", NAN), DimensionError, r"`final_state`")
case(call, (ocp, "final_state",), DimensionError, r"`final_state\['vel'\]`", dict(vel=INF))
case(call, (ocp, "final_state",), OCPDefinitionError, r"`final_state`")
case(call, (ocp, "bound_state", "pos", 1.0, 0.0), OCPDefinitionError, r"`bound_state")
case(call, (ocp, "bound_state", "pos", NAN, 1.0), OCPDefinitionError, r"`bound_state")
case(call, (ocp, "bound_state", "pos", INF, INF), OCPDefinitionError, r"`bound_state")
case(call, (ocp, "bound_state", "pos", -INF, -INF), OCPDefinitionError, r"`bound_state")
case(call, (ocp, "bound_state", "pos", "a", 1.0), OCPDefinitionError, r"`bound_state")
case(call, (ocp, "bound_state", "pos", [0, 1], 1.0), OCPDefinitionError, r"`bound_state")
case(call, (ocp, "bound_state", "acc", 0.0, 1.0), OCPDefinitionError, r"state.*acc")
case(call, (ocp, "bound_state", 0, 0.0, 1.0), OCPDefinitionError, r"state")
case(call, (ocp, "bound_control", "force", 2.0, 1.0), OCPDefinitionError, r"`bound_control")
case(call, (ocp, "bound_control", "force", NAN, NAN), OCPDefinitionError, r"`bound_control")
case(call, (ocp, "bound_control", "force", INF, INF), OCPDefinitionError, r"`bound_control")
case(call, (ocp, "bound_control", "force", None, 1.0), OCPDefinitionError, r"`bound_control")
case(call, (ocp, "bound_control", "thrust", 0.0, 1.0), OCPDefinitionError, r"control.*thrust")
case(call, (ocp, "parameter", "a", "one"), OCPDefinitionError, r"`value`.*'a'")
case(call, (ocp, "parameter", "a", NAN), DimensionError, r"`value`.*'a'")
case(call, (ocp, "parameter", "a", [1.0, INF]), DimensionError, r"`value`.*'a'")
case(call, (ocp, "parameter", "a", [[1.0, 2.0], [3.0, 4.0]]), DimensionError, r"`value`.*'a'")
case(call, (ocp, "parameter", "a", []), DimensionError, r"`value`.*'a'")
case(call, (ocp, "parameter", "a", None), OCPDefinitionError, r"`value`.*'a'")
case(call, (ocp, "parameter", "1a", 1.0), OCPDefinitionError, r"`name`")
case(call, (ocp, "parameter", 3, 1.0), OCPDefinitionError, r"`name`")
case(call, (ocp, "set_parameter", "b", 1.0), OCPDefinitionError, r"parameter.*'b'")
case(call, (ocp, "minimize",), OCPDefinitionError, r"`minimize`")
case(call, (ocp, "minimize", "u**2"), OCPDefinitionError, r"`running`")
case(call, (ocp, "minimize", lambda x, u: [u["force"], u["force"]]), OCPDefinitionError,
     r"`running`")
case(call, (ocp, "minimize", lambda x, u: ca.vertcat(u["force"], u["force"])),
     OCPDefinitionError, r"`running`")
case(call, (ocp, "minimize", lambda x, u: None), OCPDefinitionError, r"`running`")
case(call, (ocp, "minimize", lambda x, u: NAN), OCPDefinitionError, r"`running`")
case(call, (ocp, "minimize", lambda x, u: INF * u["force"]), OCPDefinitionError, r"`running`")
case(call, (ocp, "minimize", lambda x, u: u["force"] >= 0), OCPDefinitionError, r"`running`")
case(call, (ocp, "minimize", lambda x, u: u["thrust"]), OCPDefinitionError, r"thrust")
case(call, (ocp, "minimize", lambda x, u: ca.SX.sym("k") * u["force"]), OCPDefinitionError,
     r"`running`.*k")
case(call, (ocp, "minimize", None, "xf"), OCPDefinitionError, r"`terminal`")
case(call, (ocp, "minimize", None, lambda xf, tf: xf.vector), OCPDefinitionError, r"`terminal`")
case(call, (ocp, "minimize", None, lambda xf, tf: NAN * tf), OCPDefinitionError, r"`terminal`")
case(call, (ocp, "minimize", lambda x: x["pos"]), OCPDefinitionError, r"`running`")
case(call, (ocp, "subject_to_path", "x <= 1"), OCPDefinitionError, r"`constraint`")
case(call, (ocp, "subject_to_path", lambda x, u: -1 <= x["vel"] <= 1), OCPDefinitionError,
     r"two relations")
case(call, (ocp, "subject_to_path", lambda x, u: True), OCPDefinitionError, r"path constraint")
case(call, (ocp, "subject_to_path", lambda x, u: x["vel"]), OCPDefinitionError,
     r"path constraint")
case(call, (ocp, "subject_to_path", lambda x, u: x["vel"] <= NAN), OCPDefinitionError,
     r"path constraint")
case(call, (ocp, "subject_to_path", lambda x, u: x["vel"] == INF), OCPDefinitionError,
     r"path constraint")
case(call, (ocp, "subject_to_path", lambda x, u: 1 >= 2 * x["vel"] * 0 + 2), OCPDefinitionError,
     r"path constraint")
case(call, (ocp, "subject_to_path", lambda x, u: x["vel"] * ca.SX.sym("k") <= 1),
     OCPDefinitionError, r"path constraint.*k")
case(call, (ocp, "subject_to_path", lambda x, u: None), OCPDefinitionError, r"path constraint")
case(call, (ocp, "subject_to_path", lambda x, u: [x["vel"] <= 1, "x"]), OCPDefinitionError,
     r"path constraint")
case(call, (ocp, "subject_to_final", 1.0), OCPDefinitionError, r"`constraint`")
case(call, (ocp, "subject_to_final", lambda xf, tf: 0 <= xf["pos"] <= 1), OCPDefinitionError,
     r"two relations")
case(call, (ocp, "subject_to_final", lambda xf, tf: xf["pos"] >= NAN), OCPDefinitionError,
     r"final constraint")
case(call, (ocp, "subject_to_final", lambda xf, tf: xf["pos"] * 0 >= 1), OCPDefinitionError,
     r"final constraint")

# -- transcriptions ---------------------------------------------------------------------
for cls in (MultipleShooting, SingleShooting, DirectCollocation):
    case(cls, (0,), ValueError, r"`N`")
    case(cls, (-3,), ValueError, r"`N`")
    case(cls, (2.5,), TypeError, r"`N`")
    case(cls, ("10",), TypeError, r"`N`")
    case(cls, (True,), TypeError, r"`N`")
    case(cls, (None,), TypeError, r"`N`")
    case(cls, (3,), OCPDefinitionError, r"`mesh`", dict(mesh=["a", "b", "c"]))
    case(cls, (3,), OCPDefinitionError, r"`mesh`", dict(mesh=[0.5, 0.5]))
    case(cls, (3,), OCPDefinitionError, r"`mesh`", dict(mesh=[0.5, 0.5, 0.5]))
    case(cls, (3,), OCPDefinitionError, r"`mesh`", dict(mesh=[1.0, 0.0, 0.0]))
    case(cls, (3,), OCPDefinitionError, r"`mesh`", dict(mesh=[NAN, 0.5, 0.5]))
    case(cls, (3,), OCPDefinitionError, r"`mesh`", dict(mesh=[-0.5, 1.0, 0.5]))
    case(cls, (3,), OCPDefinitionError, r"`mesh`", dict(mesh="uniform"))
    case(cls, (2,), OCPDefinitionError, r"`mesh`", dict(mesh=[[0.5], [0.5]]))
    case(cls, (3,), TypeError, r"intergrator", dict(intergrator="rk4"))
for cls in (MultipleShooting, SingleShooting):
    case(cls, (3,), OCPDefinitionError, r"`integrator`", dict(integrator=""))
    case(cls, (3,), OCPDefinitionError, r"`integrator`", dict(integrator="RK45"))
    case(cls, (3,), OCPDefinitionError, r"`integrator`", dict(integrator=4))
    case(cls, (3,), OCPDefinitionError, r"`integrator`", dict(integrator=False))
    case(cls, (3,), ValueError, r"`substeps`", dict(substeps=0))
    case(cls, (3,), TypeError, r"`substeps`", dict(substeps=2.0))
    case(cls, (3,), TypeError, r"`substeps`", dict(substeps="2"))
case(DirectCollocation, (3,), ValueError, r"`degree`", dict(degree=0))
case(DirectCollocation, (3,), OCPDefinitionError, r"`degree`", dict(degree=99))
case(DirectCollocation, (3,), TypeError, r"`degree`", dict(degree=2.5))
case(DirectCollocation, (3,), OCPDefinitionError, r"`scheme`", dict(scheme="gauss"))
case(DirectCollocation, (3,), OCPDefinitionError, r"`scheme`", dict(scheme=3))
case(DirectCollocation, (3,), TypeError, r"`path_at_collocation`",
     dict(path_at_collocation="yes"))

# -- solve and solver options -----------------------------------------------------------
case(solve, ("ms",), TypeError, r"`transcription`")
case(solve, (MultipleShooting,), TypeError, r"`transcription`")
case(solve, (None,), TypeError, r"`transcription`")
case(solve, (ms(N=3), "snopt"), OptionError, r"`solver`")
case(solve, (ms(N=3), "IPOPT"), OptionError, r"`solver`.*ipopt")
case(solve, (ms(N=3), None), OptionError, r"`solver`")
case(solve, (ms(N=3), 3), OptionError, r"`solver`")
case(solve, (SingleShooting(N=3), "fatrop"), OCPDefinitionError, r"stage-wise")
case(solve, (ms(N=3), "ipopt", "tol=1e-3"), OptionError, r"`solver_options`")
case(solve, (ms(N=3), "ipopt", [("tol", 1e-3)]), OptionError, r"`solver_options`")
case(solve, (ms(N=3), "ipopt", {"tolerance": 1e-3}), OptionError, r"tolerance")
case(solve, (ms(N=3), "ipopt", {"ipopt.tolerance": 1e-3}), OptionError, r"tolerance")
case(solve, (ms(N=3), "ipopt", {"fatrop.tol": 1e-3}), OptionError, r"fatrop")
case(solve, (ms(N=3), "ipopt", {1: 2}), OptionError, r"`solver_options`")
case(solve, (ms(N=3), "ipopt", {"ipopt": 3}), OptionError, r"ipopt")
case(solve, (ms(N=3), "ipopt", {"tol": "tiny"}), OptionError, r"`tol`")
case(solve, (ms(N=3), "ipopt", {"tol": -1.0}), OptionError, r"`tol`")
case(solve, (ms(N=3), "ipopt", {"tol": NAN}), OptionError, r"`tol`")
case(solve, (ms(N=3), "ipopt", {"tol": 0.0}), OptionError, r"`tol`")
case(solve, (ms(N=3), "ipopt", {"max_iter": -5}), OptionError, r"`max_iter`")
case(solve, (ms(N=3), "ipopt", {"max_iter": 2.5}), OptionError, r"`max_iter`")
case(solve, (ms(N=3), "ipopt", {"max_iter": "10"}), OptionError, r"`max_iter`")
case(solve, (ms(N=3), "ipopt", {"max_iter": True}), OptionError, r"`max_iter`")
case(solve, (ms(N=3), "ipopt", {"mu_strategy": "fast"}), OptionError, r"`mu_strategy`")
case(solve, (ms(N=3), "ipopt", {"mu_strategy": 1}), OptionError, r"`mu_strategy`")
case(solve, (ms(N=3), "ipopt", {"linear_solver": "pardiso_mkl_x"}), OptionError,
     r"`linear_solver`")
case(solve, (ms(N=3), "ipopt", {"hessian_approximation": "bfgs"}), OptionError,
     r"`hessian_approximation`")
case(solve, (ms(N=3), "ipopt", {"print_level": 99}), OptionError, r"`print_level`")
case(solve, (ms(N=3), "ipopt", {"print_time": "maybe"}), OptionError, r"`print_time`")
case(solve, (ms(N=3), "ipopt", {"print_time": 2}), OptionError, r"`print_time`")
case(solve, (ms(N=3), "ipopt", {"error_on_fail": "no"}), OptionError, r"`error_on_fail`")
case(solve, (ms(N=3), "ipopt", {"ipopt.acceptable_iter": -1}), OptionError, r"`acceptable_iter`")
case(solve, (ms(N=3), "ipopt", {"ipopt": {"bound_push": 0.0}}), OptionError, r"`bound_push`")
case(solve, (ms(N=3), "ipopt", {"ipopt": {"warm_start_init_point": "maybe"}}), OptionError,
     r"`warm_start_init_point`")
case(solve, (ms(N=3), "fatrop", {"fatrop.max_iter": -1}), OptionError, r"`max_iter`")
case(solve, (ms(N=3), "fatrop", {"max_iter": 10}), OptionError, r"max_iter")
case(solve, (ms(N=3), "fatrop", {"fatrop.tol": "small"}), OptionError, r"`tol`")
case(solve, (ms(N=3), "fatrop", {"fatrop.print_level": "quiet"}), OptionError, r"`print_level`")
case(solve, (ms(N=3), "fatrop", {"structure_detection": "magic"}), OptionError,
     r"`structure_detection`")
case(solve, (ms(N=3), "fatrop", {"print_time": "yes"}), OptionError, r"`print_time`")
case(solve, (ms(N=3), "sqpmethod", {"qpsol": "gurobi_x"}), OptionError, r"`qpsol`")
case(solve, (ms(N=3), "sqpmethod", {"qpsol": 3}), OptionError, r"`qpsol`")
case(solve, (ms(N=3), "sqpmethod", {"max_iter": -1}), OptionError, r"`max_iter`")
case(solve, (ms(N=3), "sqpmethod", {"max_iter": "many"}), OptionError, r"`max_iter`")
case(solve, (ms(N=3), "sqpmethod", {"tol_pr": "tiny"}), OptionError, r"`tol_pr`")
case(solve, (ms(N=3), "sqpmethod", {"tol_du": -1.0}), OptionError, r"`tol_du`")
case(solve, (ms(N=3), "sqpmethod", {"hessian_approximation": "bfgs"}), OptionError,
     r"`hessian_approximation`")
case(solve, (ms(N=3), "sqpmethod", {"convexify_strategy": "hope"}), OptionError,
     r"`convexify_strategy`")
case(solve, (ms(N=3), "sqpmethod", {"print_iteration": "no"}), OptionError,
     r"`print_iteration`")
case(solve, (ms(N=3), "sqpmethod", {"qpsol_options": {"printlevel": "none"}}), OptionError,
     r"printlevel")
case(solve, (ms(N=3), "sqpmethod", {"qpsol_options": "none"}), OptionError, r"`qpsol_options`")
case(solve, (ms(N=3), "sqpmethod", {"tol": 1e-3}), OptionError, r"tol")
case(solve, (ms(N=3),), TypeError, r"`jit`", dict(jit="no"))
case(solve, (ms(N=3),), TypeError, r"`jit`", dict(jit=1))
case(solve, (ms(N=3),), TypeError, r"`jit`", dict(jit=None))
case(solve, (ms(N=3),), TypeError, r"`guess`", dict(guess="previous"))
case(solve, (ms(N=3),), TypeError, r"`guess`", dict(guess=[1.0, 2.0]))
case(solve, (ms(N=3),), OptionError, r"`guess`", dict(guess={"y": 1.0}))
case(solve, (ms(N=3),), DimensionError, r"`guess", dict(guess={"x": [1.0, 2.0, 3.0]}))
case(solve, (ms(N=3),), DimensionError, r"`guess", dict(guess={"x": [[NAN, 0.0]] * 4}))
case(solve, (ms(N=3),), DimensionError, r"`guess", dict(guess={"u": "zeros"}))
case(solve, (ms(N=3),), DimensionError, r"`guess", dict(guess={"tf": NAN}))
case(solve, (ms(N=3),), ValueError, r"`guess", dict(guess={"tf": -1.0}))
case(solve, (ms(N=3),), TypeError, r"colour", dict(colour="red"))


def _solve_without_initial():
    o = OCP(di(), 1.0)
    o.minimize(running=lambda x, u: u[di().control_names[0]] ** 2)
    return o.solve(ms(N=3))


def _solve_after_bad_set_parameter():
    o = ocp()
    o.parameter("a", 1.0)
    o.set_parameter("a", [1.0, 2.0])


def _guess_from_another_model():
    other = OCP(Unicycle(), 2.0)
    other.initial_state([0.0, 0.0, 0.0])
    other.final_state([1.0, 1.0, 0.0])
    other.minimize(running=lambda x, u: u["v"] ** 2 + u["om"] ** 2)
    sol = other.solve(ms(N=3))
    return ocp().solve(ms(N=3), guess=sol)


case(_solve_after_bad_set_parameter, (), DimensionError, r"parameter 'a'")
case(_guess_from_another_model, (), DimensionError, r"`guess`")

# -- Solution (x_at, save and load belong to another table) -----------------------------
_SOL = {}


def sol():
    if "s" not in _SOL:
        _SOL["s"] = ocp().solve(ms(N=3))
    return _SOL["s"]


case(call, (sol, "state", "speed"), OCPDefinitionError, r"state.*speed")
case(call, (sol, "state", 0), OCPDefinitionError, r"state")
case(call, (sol, "control", "thrust"), OCPDefinitionError, r"control.*thrust")
case(call, (sol, "resimulate", "heun"), OCPDefinitionError, r"`method`")
case(call, (sol, "resimulate", "cvodes", 0), ValueError, r"`refine`")
case(call, (sol, "resimulate", "cvodes", 2.5), TypeError, r"`refine`")

# -- controllers ------------------------------------------------------------------------
case(LQR, ("quad", np.zeros(6), np.zeros(2), np.eye(6), np.eye(2)), TypeError, r"`model`")
case(quad_lqr, (), DimensionError, r"`x_ref`", dict(x_ref=np.zeros(5)))
case(quad_lqr, (), DimensionError, r"`x_ref`", dict(x_ref=np.full(6, NAN)))
case(quad_lqr, (), DimensionError, r"`u_ref`", dict(u_ref=np.zeros(3)))
case(quad_lqr, (), DimensionError, r"`u_ref`", dict(u_ref=["a", "b"]))
case(quad_lqr, (), DimensionError, r"`Q`", dict(Q=np.eye(5)))
case(quad_lqr, (), DimensionError, r"`Q`", dict(Q=np.full((6, 6), NAN)))
case(quad_lqr, (), ValueError, r"`Q`", dict(Q=-np.eye(6)))
case(quad_lqr, (), ValueError, r"`Q`", dict(Q=np.triu(np.ones((6, 6)))))
case(quad_lqr, (), DimensionError, r"`R`", dict(R=np.ones(2)))
case(quad_lqr, (), ValueError, r"`R`", dict(R=np.zeros((2, 2))))
case(quad_lqr, (), DimensionError, r"`R`", dict(R="identity"))
case(quad_lqr, (), TypeError, r"`saturate`", dict(saturate="yes"))
case(quad_lqr, (), OCPDefinitionError, r"param.*mass", dict(params={"mass": 1.0}))
case(quad_lqr, (), DimensionError, r"`params`", dict(params=[1.0]))
case(quad_lqr, (), DimensionError, r"`params\['m'\]`.*numeric", dict(params={"m": "heavy"}))
case(quad_lqr, (), DimensionError, r"`params\['m'\]`.*finite", dict(params={"m": NAN}))
case(quad_lqr, (), DimensionError, r"`params\['m'\]`.*shape", dict(params={"m": [1.0, 2.0]}))
case(call, (quad_lqr, "__call__", 0.0, np.zeros(5)), DimensionError, r"`x`")
case(call, (quad_lqr, "__call__", 0.0, np.full(6, NAN)), DimensionError, r"`x`")
case(call, (quad_lqr, "__call__", 0.0, np.full(6, INF)), DimensionError, r"`x`")
case(call, (quad_lqr, "__call__", 0.0, "state"), DimensionError, r"`x`")
case(call, (quad_lqr, "__call__", NAN, np.zeros(6)), ValueError, r"`t`")
case(call, (quad_lqr, "cost_to_go", np.zeros(4)), DimensionError, r"`x`")
case(call, (quad_lqr, "cost_to_go", np.full(6, NAN)), DimensionError, r"`x`")


class _Plan:
    t = np.linspace(0.0, 1.0, 4)
    x = np.zeros((4, 6))
    u = np.tile([4.905, 4.905], (3, 1))


def sched(**kw):
    args = dict(Q=np.eye(6), R=np.eye(2))
    args.update(kw)
    return GainScheduledLQR(PlanarQuadrotor(), args.pop("plan", _Plan()), **args)


case(GainScheduledLQR, (None, _Plan(), np.eye(6), np.eye(2)), TypeError, r"`model`")
case(sched, (), TypeError, r"`plan`", dict(plan="plan"))
case(sched, (), DimensionError, r"`Q`", dict(Q=np.eye(3)))
case(sched, (), ValueError, r"`R`", dict(R=-np.eye(2)))
case(sched, (), ValueError, r"`schedule`", dict(schedule="closest"))
case(sched, (), ValueError, r"`schedule`", dict(schedule=None))
case(sched, (), TypeError, r"`saturate`", dict(saturate=1))
case(call, (sched, "__call__", 0.0, np.zeros(3)), DimensionError, r"`x`")
case(call, (sched, "__call__", 0.0, np.full(6, NAN)), DimensionError, r"`x`")
case(call, (sched, "__call__", NAN, np.zeros(6)), ValueError, r"`t`")
case(call, (sched, "node", 0.0, np.zeros(2)), DimensionError, r"`x`")


class _BadPlan:
    t = np.linspace(0.0, 1.0, 4)
    x = np.zeros((4, 5))
    u = np.zeros((3, 2))


class _NanPlan:
    t = np.linspace(0.0, 1.0, 4)
    x = np.full((4, 6), NAN)
    u = np.zeros((3, 2))


case(sched, (), DimensionError, r"`plan\.x`", dict(plan=_BadPlan()))
case(sched, (), ValueError, r"`plan\.x`", dict(plan=_NanPlan()))


def _zero(t, x):
    return np.zeros(2)


def sim(**kw):
    args = dict(model=PlanarQuadrotor(), controller=_zero, x0=np.zeros(6), dt=0.1, steps=3)
    args.update(kw)
    return simulate(**args)


case(sim, (), TypeError, r"`model`", dict(model="quad"))
case(sim, (), DimensionError, r"`x0`", dict(x0=np.zeros(4)))
case(sim, (), DimensionError, r"`x0`", dict(x0=np.full(6, NAN)))
case(sim, (), ValueError, r"`dt`", dict(dt=0.0))
case(sim, (), ValueError, r"`dt`", dict(dt=NAN))
case(sim, (), ValueError, r"`steps`", dict(steps=0))
case(sim, (), TypeError, r"`steps`", dict(steps=2.5))
case(sim, (), TypeError, r"`controller`", dict(controller="lqr"))
case(sim, (), DimensionError, r"`controller`", dict(controller=np.zeros((3, 5))))
case(sim, (), OCPDefinitionError, r"`method`", dict(method="heun"))
case(sim, (), ValueError, r"`substeps`", dict(substeps=0))
case(sim, (), TypeError, r"`clip`", dict(clip="yes"))
case(sim, (), ValueError, r"`seed`", dict(seed=-1, noise_std=0.1))
case(sim, (), TypeError, r"`seed`", dict(seed="abc", noise_std=0.1))
case(sim, (), DimensionError, r"`noise_std`", dict(noise_std=[0.1, 0.1]))
case(sim, (), ValueError, r"`noise_std`", dict(noise_std=-0.1))
case(sim, (), OCPDefinitionError, r"`disturbance_mode`", dict(disturbance_mode="before"))
case(sim, (), TypeError, r"colour", dict(colour="red"))
case(sim, (), DimensionError, r"`controller\(t, x\)`", dict(controller=lambda t, x: np.zeros(3)))
case(sim, (), DimensionError, r"`controller\(t, x\)`",
     dict(controller=lambda t, x: np.full(2, NAN)))
case(sim, (), DimensionError, r"`x0`", dict(x0="hover"))

# -- rollout ----------------------------------------------------------------------------
def ro(**kw):
    args = dict(model=Unicycle(), x0=[0.0, 0.0, 0.0], controls=U2, dt=0.1)
    args.update(kw)
    return rollout(**args)


case(ro, (), TypeError, r"`model`", dict(model=None))
case(ro, (), DimensionError, r"`x0`", dict(x0=[0.0, 0.0]))
case(ro, (), DimensionError, r"`x0`", dict(x0=[0.0, NAN, 0.0]))
case(ro, (), DimensionError, r"`x0`", dict(x0="origin"))
case(ro, (), DimensionError, r"`x0`", dict(x0=np.zeros((2, 3)), n_rollouts=3))
case(ro, (), ValueError, r"`dt`", dict(dt=0.0))
case(ro, (), ValueError, r"`dt`", dict(dt=-0.1))
case(ro, (), ValueError, r"`dt`", dict(dt=NAN))
case(ro, (), ValueError, r"`dt`", dict(dt=INF))
case(ro, (), ValueError, r"`dt`", dict(dt="0.1"))
case(ro, (), DimensionError, r"`controls`", dict(controls=np.zeros((10, 3))))
case(ro, (), DimensionError, r"`controls`", dict(controls=np.full((10, 2), NAN)))
case(ro, (), DimensionError, r"`controls`", dict(controls="zeros"))
case(ro, (), DimensionError, r"`controls`", dict(controls=np.zeros((10, 2)), steps=5))
case(ro, (), ValueError, r"`steps`", dict(controls=_zero))
case(ro, (), ValueError, r"`steps`", dict(steps=0))
case(ro, (), TypeError, r"`steps`", dict(steps=1.5))
case(ro, (), ValueError, r"`n_rollouts`", dict(n_rollouts=0))
case(ro, (), TypeError, r"`n_rollouts`", dict(n_rollouts=2.0))
case(ro, (), TypeError, r"`seed`", dict(seed="abc", noise_std=0.1))
case(ro, (), ValueError, r"`seed`", dict(seed=-1, noise_std=0.1))
case(ro, (), TypeError, r"`seed`", dict(seed=1.5, noise_std=0.1))
case(ro, (), TypeError, r"`rng`", dict(rng=42, noise_std=0.1))
case(ro, (), DimensionError, r"`noise_std`", dict(noise_std=[0.1, 0.1]))
case(ro, (), ValueError, r"`noise_std`", dict(noise_std=-1.0))
case(ro, (), ValueError, r"`noise_std`", dict(noise_std=NAN))
case(ro, (), DimensionError, r"`noise`", dict(noise=np.zeros((1, 10, 2))))
case(ro, (), DimensionError, r"`noise`", dict(noise=np.full((1, 10, 3), NAN)))
case(ro, (), ValueError, r"`noise`", dict(noise=np.zeros((1, 10, 3)), noise_std=0.1))
case(ro, (), OCPDefinitionError, r"`method`", dict(method="heun"))
case(ro, (), OCPDefinitionError, r"`method`", dict(method=""))
case(ro, (), ValueError, r"`substeps`", dict(substeps=0))
case(ro, (), OCPDefinitionError, r"`disturbance_mode`", dict(disturbance_mode="later"))
case(ro, (), TypeError, r"`clip`", dict(clip="yes"))
case(ro, (), OCPDefinitionError, r"param.*mass", dict(params={"mass": 1.0}))
case(ro, (), DimensionError, r"`params`", dict(params=[1.0, 2.0]))
case(ro, (), ValueError, r"`vectorized`", dict(vectorized=True))
case(ro, (), TypeError, r"colour", dict(colour="red"))
case(ro, (), OCPDefinitionError, r"`disturbance`", dict(disturbance="wind"))
case(ro, (), DimensionError, r"`controls\(t, X\)`",
     dict(controls=lambda t, X: np.full(2, NAN), steps=3))

# -- WindField --------------------------------------------------------------------------
case(WindField, ([0, 1], [0, 1], [[0, 0]], [[0, 0], [0, 0]]), DimensionError, r"`wx`")
case(WindField, ([0, 1], [0, 1], [[0, 0], [0, 0]], [[0, 0, 0]]), DimensionError, r"`wy`")
case(WindField, ([0, 1], [0, 1], [[NAN, 0], [0, 0]], [[0, 0], [0, 0]]), DimensionError, r"`wx`")
case(WindField, ([0, 1], [0, 1], [[0, 0], [0, 0]], [[INF, 0], [0, 0]]), DimensionError, r"`wy`")
case(WindField, ([1, 0], [0, 1], [[0, 0], [0, 0]], [[0, 0], [0, 0]]), DimensionError, r"`xs`")
case(WindField, ([0, 0], [0, 1], [[0, 0], [0, 0]], [[0, 0], [0, 0]]), DimensionError, r"`xs`")
case(WindField, ([0, NAN], [0, 1], [[0, 0], [0, 0]], [[0, 0], [0, 0]]), DimensionError, r"`xs`")
case(WindField, ([0, 1], "ys", [[0, 0], [0, 0]], [[0, 0], [0, 0]]), DimensionError, r"`ys`")
case(WindField, ([0, 1], [[0, 1]], [[0, 0], [0, 0]], [[0, 0], [0, 0]]), DimensionError, r"`ys`")
case(WindField, ([0], [0, 1], [[0, 0]], [[0, 0]]), DimensionError, r"`xs`")
case(WindField, ([0, 1], [0, 1], "wx", [[0, 0], [0, 0]]), DimensionError, r"`wx`")
case(WindField, ([0, 1], [0, 1], [[0, 0], [0, 0]], [[0, 0], [0, 0]]), DimensionError,
     r"`position`", dict(position="xy"))
case(WindField, ([0, 1], [0, 1], [[0, 0], [0, 0]], [[0, 0], [0, 0]]), DimensionError,
     r"`position`", dict(position=("x", "y", "z")))
case(WindField, ([0, 1], [0, 1], [[0, 0], [0, 0]], [[0, 0], [0, 0]]), DimensionError,
     r"`velocity`", dict(velocity=(1, 2)))
case(call, (field, "wind", NAN, 0.5), ValueError, r"`px`")
case(call, (field, "wind", 0.5, NAN), ValueError, r"`py`")
case(call, (field, "wind", "a", 0.5), ValueError, r"`px`")
case(call, (field, "wind", [0.5, 0.5], [0.5, 0.5, 0.5]), DimensionError, r"`px`")
case(call, (field, "wind", 0.5, INF), ValueError, r"`py`")
case(call, (field, "as_disturbance", Unicycle()), OCPDefinitionError, r"state")
case(call, (field, "as_disturbance", "model"), TypeError, r"`model`")
case(WindField.gaussian_process, ([0, 1], [0, 1]), TypeError, r"`seed`", dict(seed="abc"))
case(WindField.gaussian_process, ([0, 1], [0, 1]), ValueError, r"`seed`", dict(seed=-1))
case(WindField.gaussian_process, ([0, 1], [0, 1]), ValueError, r"`length_scale`",
     dict(length_scale=0.0))
case(WindField.gaussian_process, ([0, 1], [0, 1]), ValueError, r"`variance`",
     dict(variance=NAN))


# -- option values, sizes and model parameters that used to hang or pass silently (issue 22)
case(solve, (ms(N=3), "ipopt", {"max_iter": 2 ** 40}), OptionError, r"`max_iter`.*2\*\*31")
case(solve, (ms(N=3), "sqpmethod", {"max_iter": 2 ** 40}), OptionError, r"`max_iter`.*32 bits")
case(solve, (ms(N=3), "fatrop", {"fatrop.max_iter": 2 ** 33}), OptionError,
     r"`max_iter`.*32 bits")
case(solve, (ms(N=3), "ipopt", {"ipopt.mu_init": NAN}), OptionError, r"`mu_init`.*finite")
case(solve, (ms(N=3), "ipopt", {"ipopt.bound_push": INF}), OptionError, r"`bound_push`.*finite")
case(solve, (ms(N=3), "fatrop", {"fatrop.mu_init": NAN}), OptionError,
     r"fatrop option `mu_init`.*finite")
case(solve, (ms(N=3), "sqpmethod", {"qpsol_options": {"nWSR": 2 ** 35}}), OptionError,
     r"`qpsol_options.nWSR`")
case(solve, (ms(N=3), "ipopt", {"linear_solver": "ma27"}), OptionError,
     r"`linear_solver` 'ma27' is not available")
case(solve, (ms(N=3), "ipopt", {"iteration_callback": lambda *a: 0}), OptionError,
     r"`iteration_callback` must be a casadi.Function")
case(solve, (ms(N=3), "ipopt", {"iteration_callback": "cb"}), OptionError,
     r"`iteration_callback` must be a casadi.Function")
case(MultipleShooting, (10 ** 9,), ValueError, r"`N` must be <= 1,000,000")
case(lambda **kw: __import__("ocpkit.controllers", fromlist=["TVLQR"]).TVLQR(
    DoubleIntegrator(), _di_plan(), np.eye(4), np.eye(2), **kw), (), ValueError,
    r"`grid` must be <= 10,000,000", dict(grid=10 ** 9))
case(lambda **kw: __import__("ocpkit.controllers", fromlist=["TVLQR"]).TVLQR(
    DoubleIntegrator(), _di_plan(), np.eye(4), np.eye(2), **kw), (), ValueError,
    r"`grid` x intervals x nx\*\*2", dict(grid=10 ** 6))
case(DirectCollocation, (10 ** 9,), ValueError, r"`N` must be <= 1,000,000")
case(MultipleShooting, (3,), ValueError, r"`substeps` must be <= 10,000,000",
     dict(substeps=10 ** 10))
case(MultipleShooting, (10 ** 5,), ValueError, r"`N` x `substeps`", dict(substeps=10 ** 3))
case(lambda: ocp().build(MultipleShooting(N=10 ** 6, substeps=10)), (), ValueError,
     r"^MultipleShooting\(`N` = 1,000,000, `substeps` = 10; nx = 2, nu = 1\) is too large: "
     r"it needs about .* of memory \(an NLP of about .* expression nodes .*\), more than the "
     r".* available")
case(lambda: ocp().solve(DirectCollocation(N=10 ** 6, degree=9)), (), ValueError,
     r"^DirectCollocation\(`N` = 1,000,000, `degree` = 9; .*\) is too large")


def _wide_model(n=2000):
    """A model of `n` states (x' = u): its rollout arrays are n times a scalar one's."""
    return Model([f"x{i}" for i in range(n)], ["u"], lambda x, u, p: ca.vertcat(
        *[u["u"]] * n))


case(lambda: rollout(_wide_model(), np.zeros(2000), np.zeros((1000, 1)), 0.1,
                     n_rollouts=10_000), (), ValueError,
     r"^`n_rollouts` = 10,000 x `steps` = 1,000 \(nx = 2000, nu = 1\) is too large: it needs "
     r"about .* GiB of memory \(states, noise and controls\), more than the .* available")
case(ro, (), ValueError, r"`steps` must be <=",
     dict(model=di(), x0=np.zeros(4), dt=0.1, controls=lambda t, x: np.zeros(2), steps=10 ** 9))
case(sim, (), ValueError, r"`steps` must be <=",
     dict(steps=10 ** 9, controller=lambda t, x: np.zeros(2)))
case(Model, ({"pos", "vel"}, ["f"], _ode2), OCPDefinitionError, r"`states` must be an ordered")
case(Model, (["pos", "vel"], {"f"}, _ode2), OCPDefinitionError, r"`controls` must be an ordered")
case(PlanarQuadrotor, (), OCPDefinitionError, r"`m` must be finite and > 0", dict(m=0))
case(PlanarQuadrotor, (), OCPDefinitionError, r"`Iyy` must be finite and > 0", dict(Iyy=-1.0))
case(PlanarQuadrotor, (), OCPDefinitionError, r"`l` must be finite", dict(l=NAN))
case(PlanarQuadrotor, (), OCPDefinitionError, r"`Cd_v` must be finite and >= 0",
     dict(Cd_v=-0.1))
case(call, (PlanarQuadrotor, "with_params"), OCPDefinitionError, r"`m` must be finite",
     dict(m=0.0))
case(Model, (["x"], ["u"], lambda x, u, p: [u["u"]]), OCPDefinitionError,
     r"`alg` must determine every algebraic state.*structural rank 1, expected 2.*z2",
     dict(algebraics=["z1", "z2"], alg=lambda x, u, p: [x["x"] - 1, x["x"] + x["z1"]]))


@pytest.mark.parametrize("fun, args, kwargs, exception, match", CASES)
def test_bad_input(fun, args, kwargs, exception, match):
    with pytest.raises(exception, match=match):
        fun(*args, **kwargs)


def test_the_table_is_large():
    assert len(CASES) >= 200


@pytest.mark.parametrize("run", [
    lambda: ro(model=di(), x0=np.zeros(4), dt=1e300, controls=np.ones((10, 2))),
    lambda: sim(dt=1e300, controller=lambda t, x: np.ones(2)),
], ids=["rollout", "simulate"])
def test_an_overflowing_simulation_warns(run):
    with np.errstate(over="ignore", invalid="ignore"), \
            pytest.warns(RuntimeWarning, match=r"not finite from step \d+.*`dt`"):
        out = run()
    assert not np.isfinite(out.x).all()


def test_wind_at_a_nan_position_is_nan_inside_a_rollout():
    f = field()
    disturbance = f.as_disturbance(Model(["x", "y", "vx", "vy"], [], lambda x, u, p: [
        x["vx"], x["vy"], 0, 0]))
    out = disturbance(0.0, np.array([[0.5, 0.5, 0, 0], [NAN, 0.5, 0, 0]]))
    np.testing.assert_allclose(out[0], [0.5, 0.0])
    assert np.isnan(out[1]).all()


# -- the command line (values the parser lets through; the parser's own checks are tested
#    with the CLI) ---------------------------------------------------------------------
@pytest.mark.parametrize("extra, match", [
    (["--alpha", "nan"], r"`--alpha` must be a finite number > 0"),
    (["--alpha", "inf"], r"`--alpha` must be a finite number > 0"),
    (["--N", "0"], r"`N` must be >= 1"),
    (["--N", "-3"], r"`N` must be >= 1"),
    (["--solver", "snopt"], r"unknown `solver` 'snopt'"),
    (["--method", "dc", "--degree", "0"], r"`degree` must be >= 1"),
    (["--method", "dc", "--degree", "99"], r"`degree` must be <= 9"),
    (["--method", "ss", "--solver", "fatrop"], r"fatrop needs a stage-wise NLP"),
])
def test_cli_bad_values_exit_2_naming_the_argument(extra, match, capsys):
    from ocpkit.cli import main

    assert main(["solve", "unicycle", "--no-resim", *extra]) == 2
    err = capsys.readouterr().err
    assert re.search(match, err), err
