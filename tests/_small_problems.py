"""Small problems and solver stand-ins that several test files share."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

import casadi as ca

from ocpkit.dynamics import Model
from ocpkit.ocp import OCP
from ocpkit.ocp.solvers import auto
from ocpkit.ocp.solvers.base import Solver
from ocpkit.ocp.solvers.registry import SOLVERS


def rest_to_rest(cost: Callable[[Any, Any], Any] = lambda x, u: u["force"] ** 2) -> OCP:
    """A double integrator from rest at 0 to rest at 1 in 2 s, minimizing `cost`'s integral
    (the default, the control energy: ``12 / T^3 = 1.5`` in continuous time).
    """
    m = Model(["pos", "vel"], ["force"], ode=lambda x, u, p: ca.vertcat(x["vel"], u["force"]))
    o = OCP(m, 2.0)
    o.initial_state([0, 0])
    o.final_state([1, 0])
    o.minimize(running=cost)
    return o


def design_variable_ocp() -> OCP:
    """``min int u^2 + (x(1) - k)^2 + (k - 2)^2`` with ``x' = u``, ``x(0) = 0``, a design
    variable ``k`` in [0, 5]: ``x(1) = k / 2``, ``k = 4/3``, cost 4/3.
    """
    m = Model(states=["x"], controls=["u"], ode=lambda x, u, p: [u["u"]])
    ocp = OCP(m, 1.0)
    k = ocp.variable("k", guess=1.0, lower=0.0, upper=5.0)
    ocp.initial_state([0.0])
    ocp.minimize(running=lambda x, u: u["u"] ** 2,
                 terminal=lambda xf, tf: (xf["x"] - k) ** 2 + (k - 2.0) ** 2)
    return ocp


def fatrop_limited(monkeypatch: Any, max_iter: int = 2) -> Solver:
    """fatrop held to `max_iter` iterations, put where ``solver="auto"`` looks it up and
    picked first for fixed-time stage-wise problems (then IPOPT): a pick that stops at its
    limit, for tests of the fallback. Returns the stand-in (named ``fatrop_<n>it``).
    """
    fatrop = SOLVERS["fatrop"]
    tiny = replace(fatrop, name=f"fatrop_{max_iter}it",
                   defaults={**fatrop.defaults,
                             "fatrop": {**fatrop.defaults["fatrop"], "max_iter": max_iter}})
    monkeypatch.setattr(auto, "SOLVERS", {**SOLVERS, "fatrop": tiny})
    monkeypatch.setattr(auto, "RULES", {**auto.RULES, "stage-wise": ("fatrop", "ipopt")})
    return tiny
