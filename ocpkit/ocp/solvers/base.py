"""`Solver`: one CasADi NLP solver described as data, everything ocpkit needs to know about it.

A solver is an ``nlpsol`` plugin plus its quirks: the options ocpkit sets by default, how
its options are named, what a warm start or an MPC re-plan changes, which option bounds
its iterations or its time, which return statuses mean success or a spent budget, and
what ocpkit adds around it (objective scaling, a NaN-safe cost, a fresh instance per
solve, a filtered banner). The rest of ocpkit asks these fields; it never compares a
solver's name. Each solver ocpkit ships is one module of this package defining one
instance (`ocpkit.ocp.solvers.ipopt`, ...), listed once in `ocpkit.ocp.solvers.registry`.

A user's own solver is a `Solver` too, passed as ``solve(..., solver=my_solver)``, with no
registration (the registry is read-only)::

    from dataclasses import replace
    from ocpkit.ocp import SOLVERS
    quiet_ipopt = replace(SOLVERS["ipopt"], name="quiet_ipopt")

A `Solver` is equal only to itself: the build cache keeps one NLP per object, so make it
once and pass the same object to every solve.

Option paths (``iteration_option``, ``time_option``) are dotted: ``"max_iter"`` is a
top-level ``nlpsol`` option, ``"ipopt.max_iter"`` one inside the plugin's own dict.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import Any

import casadi as ca

from .option_names import NLPSOL_COMMON, NLPSOL_OPTIONS

__all__ = ["Solver", "frozen", "thawed", "derivative_options", "UNIFIED_LIMITED"]

#: CasADi's unified return status of a solve stopped by an iteration or time budget.
UNIFIED_LIMITED = "SOLVER_RET_LIMITED"


def frozen(value: Any) -> Any:
    """`value` with every (nested) mapping made read-only (`types.MappingProxyType`)."""
    if isinstance(value, Mapping):
        return MappingProxyType({k: frozen(v) for k, v in value.items()})
    return value


def thawed(value: Any) -> Any:
    """A plain, mutable copy of a (nested) mapping made by `frozen` (other values as they are)."""
    if isinstance(value, Mapping):
        return {k: thawed(v) for k, v in value.items()}
    return value


def derivative_options(solver: ca.Function, names: Mapping[str, str]) -> dict[str, ca.Function]:
    """The derivative functions `solver` generated, as options for a second instance.

    Parameters
    ----------
    solver : casadi.Function
        A built ``nlpsol``.
    names : mapping of str to str
        Function name inside the solver (``"nlp_jac_g"``) to the option that takes it
        (``"jac_g"``), `Solver.warm_derivatives` say.

    Returns
    -------
    dict
        The functions found; one not generated (a quasi-Newton Hessian has no
        ``nlp_hess_l``) is left out. A second instance given them does not differentiate
        and build them again (IPOPT, P1 at N = 50: 5 ms against 12 ms).
    """
    out = {}
    for name, option in names.items():
        try:
            out[option] = solver.get_function(name)
        except RuntimeError:  # not generated
            continue
    return out


def _no_extra(options: dict[str, Any]) -> dict[str, Any]:
    return options



def merge_options(base: dict, extra: Mapping) -> dict:
    """`base` updated by `extra`, nested mappings merged key by key (deep copies: neither
    argument is changed).
    """
    out = copy.deepcopy(base)
    for k, v in extra.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), dict):
            out[k] = merge_options(out[k], v)
        else:
            out[k] = copy.deepcopy(v) if isinstance(v, Mapping) else v
    return out

@dataclass(frozen=True, eq=False)
class Solver:
    """One NLP solver as data (see the module docstring). Immutable; equal only to itself.

    Attributes
    ----------
    name : str
        What users pass (``solver="ipopt"``) and what `SolveStats.solver` reports.
    plugin : str
        The CasADi ``nlpsol`` plugin (``casadi.has_nlpsol(plugin)``).
    defaults : mapping
        ``nlpsol`` options set unless the user overrides them; the plugin's own options
        under the key `plugin`.
    plugin_options : frozenset of str or None
        Valid names inside the plugin's own option dict, so that a bare name (``"tol"``)
        is found there and a misspelt one is rejected before a build; None: not known
        (CasADi checks them).
    description : str
        One line, for listings.
    stagewise : bool
        Needs the NLP laid out stage by stage (structure detection), with a free final
        time carried as a state.
    equality_flags : bool
        Needs the ``equality`` flag of every constraint row.
    scale_objective : bool
        Scales no objective of its own: ocpkit scales it by IPOPT's gradient rule
        (`ocpkit.ocp.solvers.scaling`).
    nan_sentinel : bool
        Accepts a NaN cost at a trial point: ocpkit builds every cost term NaN-safe with a
        huge finite sentinel (`ocpkit.ocp.solvers.sanitize`) and turns it back into NaN.
    guard_hessian : bool
        The start-point guard also evaluates the Hessian of the Lagrangian (a NaN there
        hangs the solver) and checks fixed variables too (the solver steps in them).
    quasi_newton : mapping
        Options that select a quasi-Newton (limited-memory) Hessian, which transcriptions
        with expensive second derivatives (CVODES) suggest; empty: the solver has none.
    warm_options : mapping
        Plugin options of the warm-start instance (a restart from a nearby solution);
        empty: warm starts use the solver itself.
    warm_derivatives : mapping of str to str
        Derivative functions a second instance (warm start, MPC re-plans) takes from the
        first: function name to option name (`derivative_options`).
    mpc_warm_options : mapping
        Plugin options of MPC re-plans over `warm_options`.
    mpc_mu_per_tol : float or None
        MPC re-plans start with the barrier parameter ``mu_init`` at this multiple of the
        plugin's ``tol`` (they end at it); None: `mpc_warm_options` as they are.
    active_set : bool
        Solves active-set QPs: multipliers of inactive constraints must be exactly zero in
        a warm start (an interior point's tiny ones are zeroed first).
    real_time : bool
        Can run MPC real-time iterations (single SQP steps, `ocpkit.controllers.rti`),
        which read its QP solver from sqpmethod's option names (``qpsol``,
        ``qpsol_options``, ``convexify_strategy``, ``convexify_margin``).
    iteration_option, time_option : str or None
        Dotted paths of the options that bound the iterations and the wall time of a
        solve; None: no such budget.
    success_statuses, limit_statuses : frozenset of str
        Return statuses (`status`) of a converged solve and of one stopped by a budget.
    banner : bool
        Prints qpOASES's banner when built or first called: ocpkit filters it out
        (`ocpkit.ocp.solvers.quiet`).
    fresh_instance_when : callable or None
        ``f(options) -> bool``: whether a solver built with these options keeps state
        between calls, so that a repeatable solve needs a new instance each time
        (`ocpkit.ocp.solvers.repeatable`); None: never.
    fresh_derivatives : mapping of str to str
        Derivative functions a fresh instance takes from the first (as `warm_derivatives`).
    finish_options : callable
        ``f(options) -> options``: checks and completes the merged options (sqpmethod's QP
        solver and its options); raises `OptionError`.
    check_values : callable or None
        ``f(plugin_options) -> str | None``: why the solver rejects one of the user's
        plugin options (None: accepted); IPOPT's own reason, say.
    codegen_options : mapping or None
        Options under which CasADi generates self-contained C for this solver
        (`ocpkit.ocp.export.generate_c`); None: no code generation.
    structure_options : callable or None
        ``f(structure) -> options``: what the solver needs from a stage-wise NLP's stage
        structure (a `StageStructure` of `ocpkit.ocp.nlp.stages`: ``N, nx, nu, ng``), merged
        into its options at build (a Riccati QP's block sizes, say); None: nothing. A layout
        that does not fit raises `OCPDefinitionError` before the solver is built.
    real_time_defaults : mapping
        Options of MPC real-time iterations unless the user sets them (their QP solver,
        their convexification); empty: the solver's own `defaults`.
    problem_options : callable or None
        ``f(problem, options) -> options``: completes the finished options from the problem
        that ``nlpsol`` gets (``{"x", "f", "g", "p"}``), at build (a Hessian function of
        ocpkit's, say); None: nothing.
    """

    name: str
    plugin: str
    defaults: Mapping[str, Any] = field(default_factory=dict)
    plugin_options: frozenset[str] | None = None
    description: str = ""
    stagewise: bool = False
    equality_flags: bool = False
    scale_objective: bool = False
    nan_sentinel: bool = False
    guard_hessian: bool = False
    quasi_newton: Mapping[str, Any] = field(default_factory=dict)
    warm_options: Mapping[str, Any] = field(default_factory=dict)
    warm_derivatives: Mapping[str, str] = field(default_factory=dict)
    mpc_warm_options: Mapping[str, Any] = field(default_factory=dict)
    mpc_mu_per_tol: float | None = None
    active_set: bool = False
    real_time: bool = False
    iteration_option: str | None = None
    time_option: str | None = None
    success_statuses: frozenset[str] = frozenset()
    limit_statuses: frozenset[str] = frozenset()
    banner: bool = False
    fresh_instance_when: Callable[[Mapping[str, Any]], bool] | None = None
    fresh_derivatives: Mapping[str, str] = field(default_factory=dict)
    finish_options: Callable[[dict[str, Any]], dict[str, Any]] = _no_extra
    check_values: Callable[[Mapping[str, Any]], str | None] | None = None
    codegen_options: Mapping[str, Any] | None = None
    structure_options: Callable[[Any], Mapping[str, Any]] | None = None
    real_time_defaults: Mapping[str, Any] = field(default_factory=dict)
    problem_options: Callable[[Mapping[str, Any], dict[str, Any]], dict[str, Any]] | None = None

    def __post_init__(self) -> None:
        for name in ("name", "plugin"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value.isidentifier():
                raise ValueError(f"`Solver.{name}` must be a non-empty identifier, got {value!r}")
        for name in ("defaults", "quasi_newton", "warm_options", "warm_derivatives",
                     "mpc_warm_options", "codegen_options", "real_time_defaults"):
            value = getattr(self, name)
            if value is None and name == "codegen_options":
                continue
            if not isinstance(value, Mapping):
                raise TypeError(f"`Solver.{name}` must be a mapping, got {type(value).__name__}")
            object.__setattr__(self, name, frozen(value))
        object.__setattr__(self, "fresh_derivatives", frozen(self.fresh_derivatives))
        for name in ("plugin_options", "success_statuses", "limit_statuses"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, frozenset(value))
        both = self.success_statuses & self.limit_statuses
        if both:
            raise ValueError(f"`Solver` {self.name!r}: a status cannot mean both success and "
                             f"a spent budget: {sorted(both)}")
        for name in ("iteration_option", "time_option"):
            value = getattr(self, name)
            if value is not None and (not isinstance(value, str) or not value
                                      or value.count(".") > 1):
                raise ValueError(f"`Solver.{name}` must be an option name or "
                                 f"'plugin.name', got {value!r}")

    # -- options ------------------------------------------------------------------------
    @property
    def top_options(self) -> frozenset[str]:
        """The top-level ``nlpsol`` option names of `plugin` (the table of
        `ocpkit.ocp.solvers.option_names`, else what this CasADi lists).
        """
        known = NLPSOL_OPTIONS.get(self.plugin)
        if known is not None:
            return known
        return NLPSOL_COMMON | frozenset(ca.nlpsol_options(self.plugin))

    def available(self) -> bool:
        """Whether this CasADi has the plugin."""
        return bool(ca.has_nlpsol(self.plugin))

    def option(self, path: str, value: Any) -> dict[str, Any]:
        """The nested option dict that sets the dotted `path` to `value`.

        ``option("ipopt.max_iter", 5)`` is ``{"ipopt": {"max_iter": 5}}``, ``option("max_iter",
        5)`` is ``{"max_iter": 5}``.
        """
        head, _, rest = path.partition(".")
        return {head: {rest: value}} if rest else {head: value}

    def option_value(self, options: Mapping[str, Any], path: str, default: Any = None) -> Any:
        """The value of the dotted `path` in the nested `options` (`default` if not set)."""
        head, _, rest = path.partition(".")
        if not rest:
            return options.get(head, default)
        inner = options.get(head, {})
        return inner.get(rest, default) if isinstance(inner, Mapping) else default

    def replan_options(self, options: Mapping[str, Any]) -> dict[str, Any]:
        """Plugin options of an MPC re-plan's instance for a solver built with `options`:
        `warm_options`, then `mpc_warm_options`, then ``mu_init = mpc_mu_per_tol * tol``
        (the plugin's ``tol`` in `options`, 1e-8 if not set).
        """
        out = {**thawed(self.warm_options), **thawed(self.mpc_warm_options)}
        if self.mpc_mu_per_tol is not None:
            tol = float(self.option_value(options, f"{self.plugin}.tol", 1e-8))
            out["mu_init"] = self.mpc_mu_per_tol * tol
        return out

    # -- statuses -----------------------------------------------------------------------
    def status(self, stats: Mapping[str, Any], default: str = "unknown") -> str:
        """The return status of a solve as a word (a solver that returns a number has its
        unified status used, ``"SOLVER_RET_SUCCESS"`` say).
        """
        status = stats.get("return_status", default)
        if not isinstance(status, str):
            status = str(stats.get("unified_return_status", status))
        return status

    def is_limited(self, stats: Mapping[str, Any]) -> bool:
        """Whether a solve with statistics `stats` stopped because a budget was spent."""
        return (self.status(stats) in self.limit_statuses
                or stats.get("unified_return_status") == UNIFIED_LIMITED)

    def needs_fresh_instance(self, options: Mapping[str, Any]) -> bool:
        """Whether a solver built with `options` keeps state between calls."""
        return self.fresh_instance_when is not None and bool(self.fresh_instance_when(options))

    def __reduce__(self) -> tuple:
        """Pickled (and deep-copied) through its fields as plain values (a read-only mapping
        pickles not).
        """
        values = {f.name: thawed(getattr(self, f.name)) for f in fields(self)}
        return (_rebuilt, (type(self), values))

    def __repr__(self) -> str:
        return f"Solver({self.name!r}, plugin={self.plugin!r})"


def _rebuilt(cls: type, values: dict[str, Any]) -> Solver:
    return cls(**values)
