"""The session around an `OCP`'s statement: building (and caching) its NLPs, start points.

`OCP.build`, `OCP._start` and `OCP._repair_guess` delegate here, so that `OCP` stays the
statement's facade: one NLP per (statement version, transcription, solver, options), the
re-solve path first (the same request as before, nothing checked again); start points from
the default guess (cached per NLP), a user dict, or a previous solution (its primal and
dual values as they are on the same NLP, interpolated onto another mesh). The statement is
read through its read-only view (`ocpkit.ocp.statement.view.StatementView`, `OCP.statement`);
the NLPs built are kept in the OCP's `BuildCache`.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

from ..._casadi.background import auto_enabled
from ...errors import OCPDefinitionError
from ..nlp.autojit import pending_compile
from ..nlp.builder import NLP, NLPBuilder
from ..solution.algebraic import algebraic_start
from ..solution.solution import Solution
from ..solvers.base import Solver
from ..solvers.registry import resolve_options, solver_preset
from ..statement.spec import ProblemSpec
from ..statement.view import StatementView
from ..transcriptions.base import Transcription
from ..transcriptions.globals import fill_start
from .guess import Guess, repair_guess, resolve_guess
from .size_guard import check_nlp_size

__all__ = ["BuildCache", "build", "start_point", "other_mesh_duals", "repaired_guess",
           "default_start_key"]


class BuildCache:
    """The NLPs built for one statement: by full key, by the request as given (for
    re-solves), how many were built, and the automatic solver choices made
    (`ocpkit.ocp.session.auto.resolve`).
    """

    __slots__ = ("full", "quick", "n_builds", "choices")

    def __init__(self) -> None:
        self.full: dict[tuple, NLP] = {}
        self.quick: dict[tuple, NLP] = {}
        self.n_builds = 0
        self.choices: dict[tuple, Any] = {}


def build(statement: StatementView, cache: BuildCache, transcription: Transcription,
          solver: str | Solver = "ipopt", solver_options: Mapping[str, Any] | None = None, *,
          jit: bool | str = False, measured_initial: bool = False,
          start_time: bool = False) -> NLP:
    """Build (or fetch from `cache`) the NLP of `statement` for `transcription` and `solver`
    (a registered name or a `Solver`).

    With ``jit=True`` the NLP's functions are compiled by the system C compiler and
    cached on disk (`ocpkit._casadi.jit`); without a compiler this warns and falls back.
    With ``jit="auto"`` they are compiled in the background from the first solve on and
    used once ready (`ocpkit.ocp.nlp.autojit`).
    With ``measured_initial=True`` (`ocpkit.controllers.MPC`) every state is fixed at
    node 0 (values set at solve time) and state path constraints skip node 0.
    With ``start_time=True`` (`ocpkit.controllers.MPC`) `ocp.t` is ``t0 + time in the
    horizon``, ``t0`` a last entry of the NLP's parameters (a number at each solve).
    """
    if not isinstance(transcription, Transcription):
        raise TypeError(
            f"`transcription` must be a Transcription such as MultipleShooting(N=50), "
            f"got {type(transcription).__name__}"
        )
    if jit == "auto" and not auto_enabled():  # $OCPKIT_JIT=off: never compile
        jit = False
    try:  # the re-solve path: the same request as before, nothing to check again
        quick = (statement.version, transcription.key(), solver, repr(solver_options),
                 jit, statement.bounded_states, bool(measured_initial), bool(start_time))
        nlp = cache.quick.get(quick)
    except TypeError:  # unhashable options: take the full path
        quick, nlp = None, None
    if nlp is not None:
        return nlp
    preset = solver_preset(solver)
    options = resolve_options(preset, solver_options,
                              suggested=transcription.solver_defaults(preset))
    if preset.stagewise and not transcription.stagewise_capable:
        raise OCPDefinitionError(
            f"{preset.name} needs a stage-wise NLP (states as variables at every node); "
            f"{type(transcription).__name__} has none. Use MultipleShooting or "
            f"DirectCollocation with {preset.name}, or solver='ipopt'."
        )
    key = statement.build_key(transcription.key(), preset, options, jit) + (
        bool(measured_initial),)
    if start_time:
        key = key + ("start time",)
    nlp = cache.full.get(key)
    if nlp is not None:
        if quick is not None:
            cache.quick[quick] = nlp
        return nlp
    check_nlp_size(transcription, statement.model)  # memory and time, before any work
    t0 = time.perf_counter()
    spec = statement.spec(bool(measured_initial))
    mx = transcription.needs_mx or spec.mx
    p = ca.MX.sym("p", spec.p.numel()) if mx else spec.p
    builder = NLPBuilder(p)
    if start_time:  # a symbol in the expressions, then the last parameter (`globals.t`)
        builder.t0 = (ca.MX if mx else ca.SX).sym("t0")
    X, U, tf = transcription.transcribe(spec, builder, stagewise=preset.stagewise)
    if start_time:
        builder.p = ca.vertcat(p, builder.t0)
    nlp = builder.finish(
        X, U, tf, solver=preset, options=options, name=f"ocp_{transcription.name}",
        nx=statement.model.nx, nu=statement.model.nu, jit=jit is True,
    )
    if jit == "auto":
        nlp.compiling = pending_compile()
    nlp.key, nlp.spec, nlp.transcription, nlp.preset = key, spec, transcription, preset
    # The warm-start instance (`NLP.warm_solver`) is built by the first warm start that
    # needs it, not here: a first solve, a cold re-solve and an MPC (which builds its own
    # re-plan instance) never use it, and it costs about as much as the solver itself.
    nlp.build_time = time.perf_counter() - t0
    cache.full[key] = nlp
    if quick is not None:
        cache.quick[quick] = nlp
    cache.n_builds += 1
    return nlp


def default_start_key(statement: StatementView) -> tuple:
    """The numbers of a statement its default start point depends on (the cache key of
    ``nlp.default_start``): boundary values, bounds, parameters, the tf and variable guesses.
    """
    (x_lb, x_ub), (u_lb, u_ub) = statement.state_bounds, statement.control_bounds
    return (tuple(sorted(statement.initial.items())), tuple(sorted(statement.final.items())),
            x_lb.tobytes(), x_ub.tobytes(), u_lb.tobytes(), u_ub.tobytes(),
            statement.parameter_values.tobytes(), statement.horizon.guess,
            statement.variable_guess.tobytes())


def repaired_guess(statement: StatementView, guess: Guess, spec: ProblemSpec,
                   node_tau: np.ndarray) -> Guess:
    """The default guess moved off violated path constraints (see `repair_guess`)."""
    if spec.path is None:
        return guess
    s, v = ca.SX.sym("s"), statement.variable_symbol  # s: the node's fraction of the horizon
    x, u = statement.state_symbol, statement.control_symbol
    g = spec.path(x, u, s * guess.tf, spec.p, v)
    g = ca.substitute(g, v, ca.DM(statement.variable_guess))
    return repair_guess(guess, g, (x, u, ca.vertcat(spec.p, s)),
                        statement.parameter_values, spec.path_lb, spec.path_ub, node_tau,
                        with_tau=True)


def other_mesh_duals(statement: StatementView, nlp: NLP, guess) -> dict:
    """Multipliers of `guess` carried onto `nlp`'s mesh, if it solved this statement with
    the same transcription family and solver layout (else none: a primal-only start).
    """
    if not (isinstance(guess, Solution) and guess._lam_g is not None
            and guess._lam_x is not None and guess._origin == statement.origin
            and guess._nlp is not None):
        return {}
    old = guess._nlp()
    if old is None or old.preset.stagewise != nlp.preset.stagewise:
        return {}
    if old.transcription.method_key() != nlp.transcription.method_key():
        return {}
    from ..nlp.duals import transfer_duals

    lam_x, lam_g = transfer_duals(old.dual_layout(), guess._lam_x, guess._lam_g,
                                  nlp.dual_layout())
    return {"lam_x0": lam_x, "lam_g0": lam_g}

def start_point(statement: StatementView, nlp: NLP, guess) -> tuple[np.ndarray, dict]:
    """The start vector of `nlp` from `guess` and the multipliers that go with it (see the
    module's docstring).
    """
    m = nlp.maps
    if (isinstance(guess, Solution) and guess._layout == nlp.layout
            and guess._w is not None and guess._lam_g is not None):
        return guess._w.copy(), {"lam_x0": guess._lam_x, "lam_g0": guess._lam_g}
    tau = nlp.node_tau
    if guess is None:
        # The default guess depends only on numbers of the statement: cache it per NLP.
        key = default_start_key(statement)
        cached = nlp.default_start
        if cached is not None and cached[0] == key:
            return cached[1].copy(), {}
    model = statement.model
    g = resolve_guess(guess, statement.default_guess(), tau, model.nx, model.nu)
    if guess is None:
        g = repaired_guess(statement, g, nlp.spec, tau)
    w0 = np.zeros(m.nw)
    if m.x_idx.size:
        w0[m.x_idx] = g.X(m.x_tau)
    if m.u_idx.size:
        w0[m.u_idx] = g.U(m.u_tau)
    w0[m.tf_idx] = g.tf
    if m.var_labels and any(b[4] in ("v", "c") for b in m.var_labels):
        v0, layout = statement.variable_guess, statement.variable_layout
        prev = guess.variables if isinstance(guess, Solution) else g.variables
        if layout and prev:
            v0 = statement.variable_values(prev)
        fill_start(nlp, w0, v0, statement.parameter_values)
    if m.z_blocks:  # a DAE: algebraic states consistent with the guess
        algebraic_start(nlp, w0, g, statement.parameter_values, statement.variable_guess)
    if guess is None:
        nlp.default_start = (key, w0.copy())
        return w0, {}
    return w0, other_mesh_duals(statement, nlp, guess)


def call_solver(nlp: NLP, w0: np.ndarray, pv: np.ndarray, bounds: tuple,
                duals: dict) -> tuple[dict | None, dict, str | None, float]:
    """Run `nlp`'s solver from `w0`, unless the start point is not finite.

    Parameters
    ----------
    nlp : NLP
        The built NLP whose solver runs.
    w0 : ndarray, shape (nw,)
        The start point.
    pv : ndarray, shape (np,)
        The parameter values.
    bounds : tuple of ndarray
        ``lbx, ubx, lbg, ubg``.
    duals : dict
        ``lam_x0``, ``lam_g0`` for a warm start (then the warm instance runs), or empty.

    Returns
    -------
    res, stats, error, solve_time
        The solver's outputs (None when it raised), its statistics, the message of an
        error it raised (else None) and the wall time [s]. A NaN or inf at the start point
        (`ocpkit.ocp.session.guard.check_start`) starts no solver and returns its named result.
    """
    from ...errors import OptionError
    from ..solvers.registry import is_option_error
    from ..solvers.watchdog import WATCHDOG_STATUS, SolverHang
    from .guard import OVER_CONSTRAINED, check_start, over_constrained

    lbx, ubx, lbg, ubg = bounds
    error = None
    t0 = time.perf_counter()
    guarded: tuple[dict | None, dict] | None = check_start(nlp, w0, pv, (lbx, ubx))
    over = None if guarded is not None else over_constrained(nlp, bounds)
    if over is not None:  # more equalities than free variables: no solver is started
        guarded = None, {"return_status": OVER_CONSTRAINED, "not_started": over}
    try:
        if guarded is not None:  # NaN or inf at the start point: no solver is started
            res, stats = guarded
        else:
            res, stats = nlp.call(dict(x0=w0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, p=pv,
                                       **duals), warm=bool(duals))
    except SolverHang as exc:  # killed by the watchdog: a named failure, not a hang
        res, stats, error = None, {"return_status": WATCHDOG_STATUS}, str(exc)
    except RuntimeError as exc:
        msg = str(exc)
        if is_option_error(msg):
            raise OptionError(f"the solver rejected an option: {msg.splitlines()[-1]}") from None
        res, stats, error = None, {}, msg
    nlp.n_solves += 1
    return res, stats, error, time.perf_counter() - t0
