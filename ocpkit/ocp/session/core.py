"""The session around an `OCP`'s statement: building (and caching) its NLPs, start points.

`OCP.build`, `OCP._start` and `OCP._repair_guess` delegate here, so that `OCP` stays the
statement's facade: one NLP per (statement version, transcription, solver, options), the
re-solve path first (the same request as before, nothing checked again); start points from
the default guess (cached per NLP), a user dict, or a previous solution (its primal and
dual values as they are on the same NLP, interpolated onto another mesh). ``ocp`` is an
`OCP` throughout (this module imports nothing of `problem`, which calls it).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

from ...errors import OCPDefinitionError
from ..solution.algebraic import algebraic_start
from ..transcriptions.globals import fill_start
from .guess import Guess, repair_guess, resolve_guess
from ..nlp.builder import NLP, NLPBuilder
from ..solution.solution import Solution
from ..solvers.registry import resolve_options, solver_preset
from ..statement.spec import ProblemSpec
from ..transcriptions.base import Transcription

__all__ = ["build", "start_point", "other_mesh_duals", "repaired_guess"]


def build(ocp: Any, transcription: Transcription, solver: str = "ipopt",
          solver_options: Mapping[str, Any] | None = None, *, jit: bool = False,
          measured_initial: bool = False, start_time: bool = False) -> NLP:
    """Build (or fetch the cached) NLP for `transcription` and `solver`.

    With ``jit=True`` the NLP's functions are compiled by the system C compiler and
    cached on disk (`ocpkit._casadi.jit`); without a compiler this warns and falls back.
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
    try:  # the re-solve path: the same request as before, nothing to check again
        quick = (ocp._version, transcription.key(), solver, repr(solver_options),
                 bool(jit), ocp._bounded_states(), bool(measured_initial), bool(start_time))
        nlp = ocp._quick.get(quick)
    except TypeError:  # unhashable options: take the full path
        quick, nlp = None, None
    if nlp is not None:
        return nlp
    preset = solver_preset(solver)
    options = resolve_options(preset, solver_options,
                              suggested=transcription.solver_defaults(preset.name))
    if preset.stagewise and not transcription.stagewise_capable:
        raise OCPDefinitionError(
            f"{preset.name} needs a stage-wise NLP (states as variables at every node); "
            f"{type(transcription).__name__} has none. Use MultipleShooting or "
            f"DirectCollocation with {preset.name}, or solver='ipopt'."
        )
    key = ocp._key(transcription, solver, options, bool(jit)) + (bool(measured_initial),)
    if start_time:
        key = key + ("start time",)
    nlp = ocp._cache.get(key)
    if nlp is not None:
        if quick is not None:
            ocp._quick[quick] = nlp
        return nlp
    t0 = time.perf_counter()
    spec = ocp._spec(bool(measured_initial))
    mx = transcription.needs_mx or spec.mx
    p = ca.MX.sym("p", spec.p.numel()) if mx else spec.p
    builder = NLPBuilder(p)
    if start_time:  # a symbol in the expressions, then the last parameter (`globals.t`)
        builder.t0 = (ca.MX if mx else ca.SX).sym("t0")
    X, U, tf = transcription.transcribe(spec, builder, stagewise=preset.stagewise)
    if start_time:
        builder.p = ca.vertcat(p, builder.t0)
    nlp = builder.finish(
        X, U, tf, plugin=preset.plugin, options=options, name=f"ocp_{transcription.name}",
        nx=ocp.model.nx, nu=ocp.model.nu, equality_flags=preset.equality_flags,
        jit=bool(jit),
    )
    nlp.key, nlp.spec, nlp.transcription, nlp.preset = key, spec, transcription, preset
    nlp.warm_solver()  # built now, so that a warm start builds nothing
    nlp.build_time = time.perf_counter() - t0
    ocp._cache[key] = nlp
    if quick is not None:
        ocp._quick[quick] = nlp
    ocp.n_builds += 1
    return nlp


def default_start_key(ocp: Any) -> tuple:
    """The numbers of `ocp`'s statement its default start point depends on (the cache key of
    ``nlp.default_start``): boundary values, bounds, parameters, the tf and variable guesses."""
    return (tuple(sorted(ocp._initial.items())), tuple(sorted(ocp._final.items())),
            ocp._x_lb.tobytes(), ocp._x_ub.tobytes(), ocp._u_lb.tobytes(),
            ocp._u_ub.tobytes(), ocp._p_value().tobytes(), ocp.horizon.guess,
            ocp._terms.variable_numbers()[0].tobytes())


def repaired_guess(ocp: Any, guess: Guess, spec: ProblemSpec, node_tau: np.ndarray) -> Guess:
    """The default guess moved off violated path constraints (see `repair_guess`)."""
    if spec.path is None:
        return guess
    s, v = ca.SX.sym("s"), ocp._terms.v  # s: the node's fraction of the horizon
    g = spec.path(ocp._x_sym, ocp._u_sym, s * guess.tf, spec.p, v)
    g = ca.substitute(g, v, ca.DM(ocp._terms.variable_numbers()[0]))
    return repair_guess(guess, g, (ocp._x_sym, ocp._u_sym, ca.vertcat(spec.p, s)),
                        ocp._p_value(), spec.path_lb, spec.path_ub, node_tau,
                        with_tau=True)


def other_mesh_duals(ocp: Any, nlp: NLP, guess) -> dict:
    """Multipliers of `guess` carried onto `nlp`'s mesh, if it solved this statement with
    the same transcription family and solver layout (else none: a primal-only start)."""
    if not (isinstance(guess, Solution) and guess._lam_g is not None
            and guess._lam_x is not None and guess._origin == ocp._origin
            and guess._nlp is not None):
        return {}
    old = guess._nlp()
    if old is None or old.preset.stagewise != nlp.preset.stagewise:
        return {}
    k_old, k_new = old.transcription.key(), nlp.transcription.key()
    if k_old[0] != k_new[0] or k_old[3:] != k_new[3:]:
        return {}
    from ..nlp.duals import transfer_duals

    lam_x, lam_g = transfer_duals(old.dual_layout(), guess._lam_x, guess._lam_g,
                                  nlp.dual_layout())
    return {"lam_x0": lam_x, "lam_g0": lam_g}

def start_point(ocp: Any, nlp: NLP, guess) -> tuple[np.ndarray, dict]:
    m = nlp.maps
    if (isinstance(guess, Solution) and guess._layout == nlp.layout
            and guess._w is not None and guess._lam_g is not None):
        return guess._w.copy(), {"lam_x0": guess._lam_x, "lam_g0": guess._lam_g}
    tau = nlp.node_tau
    if guess is None:
        # The default guess depends only on numbers of the statement: cache it per NLP.
        key = default_start_key(ocp)
        cached = nlp.default_start
        if cached is not None and cached[0] == key:
            return cached[1].copy(), {}
    g = resolve_guess(guess, ocp.default_guess(), tau, ocp.model.nx, ocp.model.nu)
    if guess is None:
        g = repaired_guess(ocp, g, nlp.spec, tau)
    w0 = np.zeros(m.nw)
    if m.x_idx.size:
        w0[m.x_idx] = g.X(m.x_tau)
    if m.u_idx.size:
        w0[m.u_idx] = g.U(m.u_tau)
    w0[m.tf_idx] = g.tf
    if m.var_labels and any(b[4] in ("v", "c") for b in m.var_labels):
        v0, layout = ocp._terms.variable_numbers()[0], ocp._terms.variable_layout()
        prev = guess.variables if isinstance(guess, Solution) else g.variables
        if layout and prev:
            v0 = ocp._terms.guess_values(prev, v0)
        fill_start(nlp, w0, v0, ocp._p_value())
    if m.z_blocks:  # a DAE: algebraic states consistent with the guess
        algebraic_start(nlp, w0, g, ocp._p_value(), ocp._terms.variable_numbers()[0])
    if guess is None:
        nlp.default_start = (key, w0.copy())
        return w0, {}
    return w0, other_mesh_duals(ocp, nlp, guess)


def call_solver(nlp: NLP, w0: np.ndarray, pv: np.ndarray, bounds: tuple,
                duals: dict) -> tuple[dict | None, dict, str | None, float]:
    """Run `nlp`'s solver from `w0`, unless the start point is not finite.

    Parameters
    ----------
    nlp : NLP
    w0 : ndarray, shape (nw,)
    pv : ndarray, shape (np,)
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
    from .guard import check_start
    from ..solvers.registry import is_option_error
    from ..solvers.watchdog import WATCHDOG_STATUS, SolverHang

    lbx, ubx, lbg, ubg = bounds
    error = None
    t0 = time.perf_counter()
    guarded = check_start(nlp, w0, pv, (lbx, ubx))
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
