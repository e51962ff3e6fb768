"""The statement's terms beyond states, controls and the final time.

`Terms` holds, for one `OCP`, what issue 12 added to the statement, as symbols and numbers
kept apart (a declaration changes the NLP; a number does not):

- ``t``: the time, 0 at the horizon's start (nodes, collocation points and integrator
  stages each see their own time; a free final time scales it);
- design variables ``v`` (static decision variables, ``ocp.variable``), with bounds and
  guesses as numbers;
- model parameters replaced by name, by an OCP parameter (a number set at solve time) or
  by a design variable (optimized);
- integrals ``E`` (``ocp.integral``): symbols whose values the transcription computes with
  its own quadrature, usable where final values are (terminal cost, final and boundary
  constraints);
- boundary relations between the initial state ``x0``, the final state and tf.

The transcriptions see them through the `ProblemSpec` functions, whose signatures are
``L(x, u, t, p, v)``, ``G(x, u, t, p, v)``, ``M(xf, tf, x0, E, p, v)`` and
``H(xf, tf, x0, E, p, v)``, and ``F(x, u, p, v)`` for the dynamics.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import OCPDefinitionError
from .horizon import ParametricTime
from .relations import Rows

__all__ = ["Terms", "DesignVariable", "scalar_expression"]


@dataclass
class DesignVariable:
    """A static decision variable: its symbol (n, 1) and its numbers (n,) each."""

    name: str
    sym: ca.SX
    guess: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


def _numbers(value: ArrayLike, n: int | None, what: str, *, allow_inf: bool) -> np.ndarray:
    if isinstance(value, (bool, np.bool_)):
        raise OCPDefinitionError(f"`{what}` must be numeric, got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise OCPDefinitionError(f"`{what}` must be numeric, got {value!r}") from None
    if arr.ndim > 2 or (arr.ndim == 2 and 1 not in arr.shape):
        raise OCPDefinitionError(f"`{what}` must be a scalar or a vector, got shape {arr.shape}")
    arr = np.atleast_1d(arr).ravel()
    if n is not None and arr.size == 1 and n > 1:
        arr = np.full(n, float(arr[0]))
    if n is not None and arr.size != n:
        raise OCPDefinitionError(f"`{what}` must have shape ({n},), got shape {arr.shape}")
    if np.any(np.isnan(arr)):
        raise OCPDefinitionError(f"`{what}` must not be NaN, got {arr.tolist()}")
    if not allow_inf and not np.all(np.isfinite(arr)):
        raise OCPDefinitionError(f"`{what}` must be finite, got {arr.tolist()}")
    return arr


def scalar_expression(out, what: str) -> ca.SX:
    """`out` as an SX scalar, or `OCPDefinitionError` naming `what`."""
    if isinstance(out, (int, float)) and not isinstance(out, bool):
        out = ca.SX(float(out))
    if not isinstance(out, (ca.SX, ca.DM)):
        raise OCPDefinitionError(
            f"`{what}` must return a scalar expression, got {type(out).__name__}")
    out = ca.SX(out)
    if out.numel() != 1:
        raise OCPDefinitionError(f"`{what}` must return a scalar, got shape {out.shape}")
    return out


class Terms:
    """Time, design variables, model-parameter replacements, integrals and boundary rows.

    Parameters
    ----------
    model : Model
    """

    def __init__(self, model) -> None:
        self.model = model
        self.t = ca.SX.sym("t")
        self.x0 = ca.SX.sym("x0", model.nx)
        self.variables: dict[str, DesignVariable] = {}
        #: model parameter name -> ("parameter" | "variable", declared name)
        self.replaced: dict[str, str] = {}
        self.integrals: list[tuple[ca.SX, ca.SX]] = []  # (symbol E_i, integrand)
        self.boundary: list[Rows] = []

    # -- declarations ---------------------------------------------------------------------
    def check_new_name(self, name: str, what: str, taken: dict) -> None:
        """Raise if `name` is no identifier, or names a state, control or another term."""
        if not isinstance(name, str) or not name.isidentifier():
            raise OCPDefinitionError(f"{what} `name` must be an identifier, got {name!r}")
        m = self.model
        for kind, names in (("state", m.state_names), ("control", m.control_names)):
            if name in names:
                raise OCPDefinitionError(
                    f"{what} `name` {name!r} clashes with the model's {kind} {name!r}: "
                    f"give it another name")
        if name in taken or name in self.variables:
            raise OCPDefinitionError(f"{what} `name` {name!r} is already declared")

    def add_variable(self, name: str, guess: ArrayLike, lower: ArrayLike, upper: ArrayLike,
                     taken: dict) -> ca.SX:
        """Declare a design variable (see `OCP.variable`); `taken`: the OCP's parameters.

        Returns
        -------
        casadi.SX, shape (n, 1)
        """
        self.check_new_name(name, "variable", taken)
        sizes = {np.size(a) for a in (guess, lower, upper) if np.size(a) != 1}
        if len(sizes) > 1:
            raise OCPDefinitionError(
                f"variable {name!r}: `guess`, `lower` and `upper` have different sizes "
                f"{sorted(sizes)}")
        n = sizes.pop() if sizes else 1
        lo = _numbers(lower, n, f"variable {name!r} lower", allow_inf=True)
        hi = _numbers(upper, n, f"variable {name!r} upper", allow_inf=True)
        bad = np.nonzero(lo > hi)[0]
        if bad.size:
            i = int(bad[0])
            raise OCPDefinitionError(
                f"variable {name!r}: `lower` {lo[i]} > `upper` {hi[i]} (entry {i})")
        empty = np.nonzero((lo == np.inf) | (hi == -np.inf))[0]
        if empty.size:
            i = int(empty[0])
            raise OCPDefinitionError(
                f"variable {name!r}: `lower` {lo[i]}, `upper` {hi[i]} admit no finite value "
                f"(entry {i})")
        g = _numbers(guess, n, f"variable {name!r} guess", allow_inf=False)
        sym = ca.SX.sym(name, n)
        self.variables[name] = DesignVariable(name, sym, np.clip(g, lo, hi), lo, hi)
        if name in self.model.param_names:
            self._replace(name, "variable", n)
        return sym

    def replace_parameter(self, name: str, n: int) -> None:
        """An OCP parameter named like a model parameter: it replaces it in the dynamics."""
        self._replace(name, "parameter", n)

    def _replace(self, name: str, kind: str, n: int) -> None:
        if n != 1:
            raise OCPDefinitionError(
                f"{kind} {name!r} replaces the model's scalar parameter {name!r}: it must "
                f"have one entry, got {n}")
        self.replaced[name] = kind

    def add_integral(self, integrand: ca.SX) -> ca.SX:
        """A new integral symbol E_i, shape (1, 1), for the SX scalar `integrand`."""
        sym = ca.SX.sym(f"E{len(self.integrals)}")
        self.integrals.append((sym, integrand))
        return sym

    # -- symbols --------------------------------------------------------------------------
    @property
    def v(self) -> ca.SX:
        """All design variables stacked, shape (nv, 1)."""
        syms = [d.sym for d in self.variables.values()]
        return ca.vertcat(*syms) if syms else ca.SX(0, 1)

    @property
    def E(self) -> ca.SX:
        """All integral symbols stacked, shape (nE, 1)."""
        return ca.vertcat(*[s for s, _ in self.integrals]) if self.integrals else ca.SX(0, 1)

    def variable_numbers(self) -> tuple[NDArray[np.float64], ...]:
        """``(guess, lower, upper)`` of all design variables, shape (nv,) each."""
        ds = list(self.variables.values())
        if not ds:
            return np.zeros(0), np.zeros(0), np.zeros(0)
        return tuple(
            np.concatenate([getattr(d, k) for d in ds]) for k in ("guess", "lower", "upper"))

    def guess_values(self, given: dict, default: np.ndarray) -> np.ndarray:
        """`default` (nv,) with the entries named in `given` replaced (checked by name and size)."""
        unknown = [n for n in given if n not in self.variables]
        if unknown:
            raise OCPDefinitionError(
                f"`guess['variables']` names {unknown}, which are no design variables of this "
                f"OCP ({list(self.variables)})")
        out, i = default.copy(), 0
        for name, d in self.variables.items():
            n = int(d.sym.numel())
            if name in given:
                out[i:i + n] = _numbers(given[name], n, f"guess['variables'][{name!r}]",
                                        allow_inf=False)
            i += n
        return out

    def variable_layout(self) -> tuple[tuple[str, int], ...]:
        """Names and sizes of the design variables, in the order of ``v``."""
        return tuple((d.name, int(d.sym.numel())) for d in self.variables.values())

    def model_parameters(self, params: dict[str, ca.SX]) -> ca.SX | ca.DM:
        """The model's parameter vector with the replaced entries as symbols, shape (np, 1)."""
        m = self.model
        if not self.replaced:
            return ca.DM(m.param_values)
        out = []
        for name, value in zip(m.param_names, m.param_values):
            kind = self.replaced.get(name)
            if kind == "parameter":
                out.append(params[name])
            elif kind == "variable":
                out.append(self.variables[name].sym)
            else:
                out.append(ca.SX(float(value)))
        return ca.vertcat(*out)

    # -- checks ---------------------------------------------------------------------------
    def check(self, what: str, expr: ca.SX | None, *, node: bool) -> None:
        """Raise if `expr` uses a term where it has no meaning.

        At a node (running cost, path constraints, integrands) the integrals and ``x0``
        have no value; at the end (terminal cost, final and boundary constraints) the time
        ``t`` has none (it is ``tf``).
        """
        if expr is None or expr.numel() == 0:
            return
        if node:
            if self.integrals and ca.depends_on(expr, self.E):
                raise OCPDefinitionError(
                    f"the {what} uses an integral: integrals have a value at the end only "
                    f"(use them in the terminal cost, final or boundary constraints)")
        elif ca.depends_on(expr, self.t):
            raise OCPDefinitionError(
                f"the {what} uses `ocp.t`: at the end the time is the final time; use the "
                f"`tf` argument instead")


def build_spec(ocp, measured_initial: bool = False):
    """The `ProblemSpec` of `ocp`'s statement: its functions, with the new terms' symbols.

    Parameters
    ----------
    ocp : OCP
        The statement to turn into a spec.
    measured_initial : bool, optional
        Every state fixed at node 0 (a measured state, `ocpkit.controllers.MPC`), where
        path constraints hold only in their rows that involve the control.

    Returns
    -------
    ProblemSpec
    """
    from .relations import check_symbols, stack_rows
    from .spec import ProblemSpec

    terms: Terms = ocp._terms
    model = ocp.model
    p = ocp._p_sym()
    v, t, x0, E = terms.v, terms.t, terms.x0, terms.E
    x, u, xf, tf = ocp._x_sym, ocp._u_sym, ocp._xf_sym, ocp._tf_sym
    pg, plb, pub, peq = stack_rows(ocp._path)
    sizes = np.cumsum([0] + [r.size for r in ocp._path])
    substeps = tuple(int(i) for r, at, a in zip(ocp._path, ocp._path_at, sizes)
                     if at == "substeps" for i in range(a, a + r.size))
    fg, flb, fub, feq = stack_rows(ocp._final_cons + terms.boundary)
    integrand = ca.vertcat(*[e for _, e in terms.integrals]) if terms.integrals else None
    node_in, end_in = [x, u, t, p, v], [xf, tf, x0, E, p, v]
    for what, expr in (("running cost", ocp._running), ("path constraint", pg),
                       ("integrand", integrand)):
        terms.check(what, expr, node=True)
        check_symbols(what, expr, node_in)
    for what, expr in (("terminal cost", ocp._terminal), ("final constraint", fg)):
        terms.check(what, expr, node=False)
        check_symbols(what, expr, end_in)
    pm = terms.model_parameters(ocp._params)
    d0 = ca.DM.zeros(model.nd)
    dynamics = dynamics_z = alg = None
    if model.nz:  # a DAE: the transcriptions place the algebraic states themselves
        z = ca.SX.sym("z", model.nz)
        dynamics_z = ca.Function("Fz", [x, z, u, p, v], [model.f_z(x, z, u, pm, d0)],
                                 ["x", "z", "u", "p", "v"], ["xdot"])
        alg = ca.Function("A", [x, z, u, p, v], [model.g(x, z, u, pm, d0)],
                          ["x", "z", "u", "p", "v"], ["residual"])
    elif model.is_mx:  # assembled without expansion: the dynamics as an MX function
        PM = ca.Function("p_model", [p, v], [pm])
        xm, um = ca.MX.sym("x", model.nx), ca.MX.sym("u", model.nu)
        pmx, vmx = ca.MX.sym("p", p.numel()), ca.MX.sym("v", v.numel())
        dynamics = ca.Function("F", [xm, um, pmx, vmx], [model.f(xm, um, PM(pmx, vmx), d0)],
                               ["x", "u", "p", "v"], ["xdot"])
    else:
        dynamics = ca.Function("F", [x, u, p, v], [model.f(x, u, pm, d0)],
                               ["x", "u", "p", "v"], ["xdot"])
    uses_time = any(e is not None and ca.depends_on(e, t)
                    for e in (ocp._running, pg, integrand))
    uses_x0 = any(e is not None and e.numel() and ca.depends_on(e, x0)
                  for e in (ocp._terminal, fg))

    tf_param = None
    if isinstance(ocp.horizon, ParametricTime):  # its entry of p
        names = list(ocp._params)
        before = names[:names.index(ocp.horizon.name)]
        tf_param = sum(int(ocp._params[k].numel()) for k in before)

    def fun(name, ins, expr):
        return ca.Function(name, ins, [expr]) if expr is not None else None

    return ProblemSpec(
        model=model, p=p, p_model=pm,
        running=fun("L", node_in, ocp._running), terminal=fun("M", end_in, ocp._terminal),
        path=fun("G", node_in, pg), path_lb=plb, path_ub=pub, path_eq=peq,
        final=fun("H", end_in, fg), final_lb=flb, final_ub=fub, final_eq=feq,
        initial_idx=(tuple(range(model.nx)) if measured_initial
                     else tuple(sorted(ocp._initial))),
        final_idx=tuple(sorted(ocp._final)), path_at_initial=not measured_initial,
        bounded_idx=ocp._bounded_states(), free_time=ocp.horizon.free,
        tf_fixed=None if ocp.horizon.free or tf_param is not None else float(ocp.horizon.tf),
        tf_param=tf_param, path_substeps=substeps,
        v=v, dynamics=dynamics, integrand=fun("Q", node_in, integrand),
        uses_time=uses_time, uses_x0=uses_x0, variable_layout=terms.variable_layout(),
        n_boundary=sum(r.size for r in terms.boundary), dynamics_z=dynamics_z, alg=alg,
    )
