"""Phases: a `Trajectory` of several OCPs joined in time.

Each phase is an `OCP` with its own model, horizon, transcription, bounds and path
constraints. At each junction the states of the same name are continuous and time is
continuous (unless ``continuity=False``); `Trajectory.link` adds relations between the end
of phase i and the start of phase j. Inside a phase ``tf`` is its duration and ``ocp.t``
physical time. Design variables and parameters of the same name in several phases are one.

All phases form one NLP (`ocpkit.ocp.phases.assembly`), built once and solved often: a
trajectory of one phase builds exactly the plain OCP's NLP.

Examples
--------
>>> from ocpkit.dynamics import Model
>>> from ocpkit.ocp import OCP, FreeTime, MultipleShooting, Trajectory
>>> def phase():
...     di = Model(states=["x", "v"], controls=["u"], ode=lambda x, u, p: [x["v"], u["u"]],
...                control_bounds={"u": (-1.0, 1.0)})
...     ocp = OCP(di, horizon=FreeTime(guess=1.0))
...     ocp.minimize(terminal=lambda xf, tf: tf)
...     return ocp
>>> speed_up, brake = phase(), phase()
>>> speed_up.initial_state([0.0, 0.0]); speed_up.final_state(x=0.5)
>>> brake.final_state([1.0, 0.0])
>>> tsol = Trajectory([speed_up, brake]).solve(MultipleShooting(N=10, integrator="rk4"))
>>> print(f"{tsol.tf:.4f} {tsol.start_times[1]:.4f}")
2.0000 1.0000
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from ..._casadi.background import auto_enabled
from ..._validation import call_user, check_jit
from ...dynamics.model import Named
from ...errors import OCPDefinitionError
from ..nlp.autojit import attach_jit
from ..problem import OCP
from ..session.auto import CANNOT, phases_structure, with_fallback
from ..session.core import call_solver, default_start_key
from ..session.diagnostics import VIOLATION_TOL, make_solution
from ..solution.sampling import attach_sampling
from ..solution.solution import Solution, Violation
from ..solvers.auto import AUTO, Choice, choose, is_auto
from ..solvers.base import Solver
from ..solvers.sanitize import restore_nonfinite
from ..statement.horizon import horizon_key
from ..statement.relations import Rows, parse_relations
from ..transcriptions.base import Transcription
from .assembly import BuiltTrajectory, assemble
from .guess import linked_guesses
from .solution import TrajectorySolution, TrajectoryStats, join_phases

__all__ = ["Trajectory", "TrajectorySolution"]


@dataclass
class _Link:
    i: int
    j: int
    index: int
    rows: Rows
    xf: ca.SX  # phase i's final-state symbol, (nx_i, 1)
    x0: ca.SX  # phase j's initial-state symbol, (nx_j, 1)


class Trajectory:
    """Several OCPs in time order, solved as one NLP.

    Parameters
    ----------
    phases : sequence of OCP
        The phases in time order (at least one).
    continuity : bool, optional
        Same-named states continuous at each junction (default). Time is always continuous.
    names : sequence of str, optional
        A name per phase, used in row labels ("phase 1 (glide): ...").
    """

    def __init__(self, phases: Sequence[OCP], continuity: bool = True,
                 names: Sequence[str] | None = None) -> None:
        if isinstance(phases, OCP) or not isinstance(phases, Sequence) or isinstance(phases, str):
            raise OCPDefinitionError(
                f"`phases` must be a list of OCP objects, got {type(phases).__name__}")
        if len(phases) == 0:
            raise OCPDefinitionError("`phases` must hold at least one OCP, got an empty list")
        for k, o in enumerate(phases):
            if not isinstance(o, OCP):
                raise OCPDefinitionError(
                    f"`phases[{k}]` must be an OCP, got {type(o).__name__}")
        if len({id(o) for o in phases}) != len(phases):
            raise OCPDefinitionError("`phases` lists the same OCP twice: each phase needs its own")
        if not isinstance(continuity, (bool, np.bool_)):
            raise OCPDefinitionError(f"`continuity` must be True or False, got {continuity!r}")
        if names is not None:
            names = [names] if isinstance(names, str) else list(names)
            if len(names) != len(phases) or not all(isinstance(n, str) for n in names):
                raise OCPDefinitionError(
                    f"`names` must be {len(phases)} strings (one per phase), got {names!r}")
        self.phases: list[OCP] = list(phases)
        self.continuity = bool(continuity)
        self.names = names
        self._links: list[_Link] = []
        self._cache: dict[tuple, BuiltTrajectory] = {}
        self.n_builds = 0

    def unbuilt_copy(self) -> Trajectory:
        """A shallow copy without the NLPs built, its phases' included (`OCP.unbuilt_copy`)."""
        clone = copy.copy(self)
        clone.phases = [o.unbuilt_copy() for o in self.phases]
        clone._cache, clone.n_builds = {}, 0
        return clone

    def _prefixes(self) -> list[str]:
        if self.names is None:
            return [f"phase {k}: " for k in range(len(self.phases))]
        return [f"phase {k} ({n}): " for k, n in enumerate(self.names)]

    # -- statement ------------------------------------------------------------------------
    def link(self, i: int, j: int, relation: Callable) -> None:
        """Add ``relation(xf, x0)`` between the final state of phase `i` and the initial
        state of phase `j` (``i < j``), e.g. ``lambda xf, x0: xf["v"] == x0["v"]``.
        """
        n = len(self.phases)
        for what, k in (("i", i), ("j", j)):
            if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k < n:
                raise OCPDefinitionError(
                    f"`{what}` must be a phase index in 0 ... {n - 1}, got {k!r}")
        if not i < j:
            raise OCPDefinitionError(
                f"`i` must be less than `j` (a link runs forward in time), got i={i}, j={j}")
        if not callable(relation):
            raise OCPDefinitionError(
                f"`relation` must be a function of (xf, x0), got {type(relation).__name__}")
        mi, mj = self.phases[i].model, self.phases[j].model
        xf, x0 = ca.SX.sym("xf", mi.nx), ca.SX.sym("x0", mj.nx)
        out = call_user(relation, (Named(xf, mi.state_names, "state"),
                                   Named(x0, mj.state_names, "state")), "relation", "(xf, x0)")
        rows = parse_relations(out, f"`relation` of link {len(self._links)}")
        self._links.append(_Link(int(i), int(j), len(self._links), rows, xf, x0))

    def set_parameter(self, name: str, value: ArrayLike) -> None:
        """Set a parameter in every phase that has it (nothing is rebuilt)."""
        owners = [o for o in self.phases if name in o.statement.parameter_symbols]
        if not owners:
            known = sorted({n for o in self.phases for n in o.statement.parameter_symbols})
            raise OCPDefinitionError(
                f"`name` {name!r} is no parameter of any phase; parameters: {known or 'none'}")
        for o in owners:
            o.set_parameter(name, value)

    # -- building -------------------------------------------------------------------------
    def phase_transcriptions(self, transcription: Any) -> list[Transcription]:
        """One transcription per phase from `transcription` (one for all, or a list of one
        per phase), checked.
        """
        return self._transcriptions(transcription)

    def _transcriptions(self, transcription) -> list[Transcription]:
        n = len(self.phases)
        if isinstance(transcription, Transcription):
            return [transcription] * n
        if not isinstance(transcription, (list, tuple)):
            raise OCPDefinitionError(
                f"`transcription` must be a Transcription or a list of {n} (one per phase), "
                f"got {type(transcription).__name__}")
        if len(transcription) != n:
            raise OCPDefinitionError(
                f"`transcription` must list {n} transcriptions (one per phase), got "
                f"{len(transcription)}")
        for k, tr in enumerate(transcription):
            if not isinstance(tr, Transcription):
                raise OCPDefinitionError(
                    f"`transcription[{k}]` must be a Transcription, got {type(tr).__name__}")
        return list(transcription)

    def build(self, transcription: Transcription | Sequence[Transcription],
              solver: str | Solver = AUTO,
              solver_options: Mapping[str, Any] | None = None, *,
              jit: bool | str = "auto") -> BuiltTrajectory:
        """Build (or fetch the cached) NLP of all phases (``"auto"``: see `solve`); `jit` as
        for `OCP.build`.
        """
        trs = self._transcriptions(transcription)
        jit = check_jit(jit, "jit")
        if jit == "auto" and not auto_enabled():  # $OCPKIT_JIT=off
            jit = False
        if is_auto(solver):
            choice = self._auto(trs, solver_options)
            try:
                return self.build(transcription, choice.solver, solver_options, jit=jit)
            except CANNOT:
                if choice.fallback is None:
                    raise
                solver = choice.fallback
        key = (tuple((id(o), o.statement.version, o.statement.bounded_states,
                      horizon_key(o.horizon)) for o in self.phases),
               tuple(tr.key() for tr in trs), solver, repr(solver_options),
               len(self._links), self.continuity, jit)
        built = self._cache.get(key)
        if built is None:
            built = assemble(self, trs, solver, solver_options)
            attach_jit(built.nlp, jit)
            built.key = key
            self._cache[key] = built
            self.n_builds += 1
        return built

    # -- solving --------------------------------------------------------------------------
    def solve(self, transcription: Transcription | Sequence[Transcription],
              solver: str | Solver = AUTO, solver_options: Mapping[str, Any] | None = None,
              guess: TrajectorySolution | Sequence[Any] | None = None, *,
              jit: bool | str = "auto") -> TrajectorySolution:
        """Transcribe (once) and solve all phases as one NLP.

        Parameters
        ----------
        transcription : Transcription or list of Transcription
            One for every phase, or one per phase.
        solver : {"auto", "ipopt", "fatrop", "sqpmethod"} or Solver
            ``"auto"``: picked for the phases' structure (`ocpkit.ocp.solvers.auto`), IPOPT
            again from the same start if it fails (``sol.stats.solver_choice`` says why);
            or a registered name (`ocpkit.ocp.SOLVERS`) or a `Solver` object.
        solver_options : dict, optional
            Options of the solver, as for `OCP.solve`.
        guess : TrajectorySolution or list, optional
            A previous solution of this trajectory (primal and dual values: a warm start)
            or one guess per phase (each a `Solution`, a dict as `OCP.solve` takes, or None).
        jit : bool or "auto", optional
            As for `OCP.solve`: ``"auto"`` (default) compiles in the background and switches
            once ready, ``True`` compiles first, ``False`` never.

        Returns
        -------
        TrajectorySolution
            Also when the solver fails (``success=False``).
        """
        if is_auto(solver):
            choice = self._auto(self._transcriptions(transcription), solver_options)
            return with_fallback(
                lambda s: self.solve(transcription, s, solver_options, guess, jit=jit), choice)
        n_before = self.n_builds
        built = self.build(transcription, solver, solver_options, jit=jit)
        build_time = built.nlp.build_time if self.n_builds > n_before else 0.0
        return _solve_built(self, built, guess, build_time)

    def _auto(self, trs: list[Transcription],
              solver_options: Mapping[str, Any] | None) -> Choice:
        """The automatic solver choice for the phases under `trs`."""
        return choose(phases_structure([o.statement for o in self.phases], trs), solver_options)


def _parameter_values(traj: Trajectory, built: BuiltTrajectory) -> np.ndarray:
    vals = []
    for name in built.param_names:
        have = [(k, o.statement.parameters[name]) for k, o in enumerate(traj.phases)
                if name in o.statement.parameter_symbols]
        ref = have[0][1]
        for k, v in have[1:]:
            if v.shape != ref.shape or not np.array_equal(v, ref):
                raise OCPDefinitionError(
                    f"parameter {name!r} is shared by phases {have[0][0]} and {k} but set to "
                    f"{ref.tolist()} and {v.tolist()}: set it with `Trajectory.set_parameter`")
        vals.append(ref)
    return np.concatenate(vals) if vals else np.zeros(0)


def _phase_guesses(traj: Trajectory, guess) -> list:
    n = len(traj.phases)
    if guess is None or isinstance(guess, TrajectorySolution):
        phases = guess.phases if guess is not None else [None] * n
        if len(phases) != n:
            raise OCPDefinitionError(
                f"`guess` has {len(phases)} phases, the trajectory {n}")
        return linked_guesses(traj.phases, list(phases))
    if not isinstance(guess, (list, tuple)) or len(guess) != n:
        raise OCPDefinitionError(
            f"`guess` must be a TrajectorySolution or a list of {n} guesses (one per phase), "
            f"got {type(guess).__name__}"
            + (f" of length {len(guess)}" if isinstance(guess, (list, tuple)) else ""))
    return linked_guesses(traj.phases, list(guess))


def _start_key(traj: Trajectory) -> tuple:
    """The numbers a default start depends on (as `session.start_point` keys one OCP's)."""
    return tuple(default_start_key(o.statement) for o in traj.phases)


def _solve_built(traj: Trajectory, built: BuiltTrajectory, guess,
                 build_time: float) -> TrajectorySolution:
    nlp = built.nlp
    nw, ng = nlp.maps.nw, nlp.maps.ng
    pv = _parameter_values(traj, built)
    start_key = _start_key(traj) if guess is None else None
    cached = built.default_start if guess is None else None
    reuse = cached is not None and cached[0] == start_key
    guesses = [None] * len(traj.phases) if reuse else _phase_guesses(traj, guess)
    lbx, ubx = np.full(nw, -np.inf), np.full(nw, np.inf)
    lbg, ubg = np.zeros(ng), np.zeros(ng)
    w0 = cached[1].copy() if reuse and cached is not None else np.zeros(nw)
    local = []
    for o, P, sl, rmap, gs in zip(traj.phases, built.phases, built.var_slices, built.row_maps,
                                  guesses):
        bounds = o.statement.bounds(P.view)
        lbx[sl], ubx[sl] = bounds[0], bounds[1]
        lbg[rmap], ubg[rmap] = bounds[2], bounds[3]
        if not reuse:
            w0[sl], _ = o.statement.start(P.view, gs)
        local.append(bounds)
    lbg[built.junction_rows], ubg[built.junction_rows] = built.junction_lb, built.junction_ub
    w0[built.jc_idx] = w0[built.jc_from]
    if guess is None:  # the default start depends on numbers only: keep it per build
        built.default_start = (start_key, w0.copy())
    duals = {}
    if (isinstance(guess, TrajectorySolution) and guess._key == built.key
            and guess._w is not None and guess._lam_g is not None):
        w0, duals = guess._w.copy(), {"lam_x0": guess._lam_x, "lam_g0": guess._lam_g}
    res, stats, error, solve_time = call_solver(nlp, w0, pv, (lbx, ubx, lbg, ubg), duals)
    return _make(traj, built, res, stats, error, w0, local, (lbx, ubx, lbg, ubg),
                 solve_time, build_time)


def _make(traj, built, res, stats, error, w0, local, bounds, solve_time,
          build_time) -> TrajectorySolution:
    """Assemble the phases' `Solution` objects and the trajectory's verdict."""
    w = np.asarray(res["x"]).ravel() if res is not None else w0
    g = np.asarray(res["g"]).ravel() if res is not None else np.full(built.nlp.maps.ng, np.nan)
    lam_x = np.asarray(res["lam_x"]).ravel() if res is not None else None
    lam_g = np.asarray(res["lam_g"]).ravel() if res is not None else None
    phases: list[Solution] = []
    start, starts = 0.0, []
    prefixes = traj._prefixes()
    for k, (o, P, sl, rmap) in enumerate(zip(traj.phases, built.phases, built.var_slices,
                                             built.row_maps)):
        pv_k = o.statement.parameter_values
        sub = None
        if res is not None:
            outs, _ = P.cost({"w": w[sl], "p": pv_k, "t0": np.array([start])})
            cost_k = float(outs["f"][0])
            assert lam_x is not None and lam_g is not None  # read from `res` with `w`
            sub = {"x": w[sl], "g": g[rmap], "f": np.array([cost_k]),
                   "lam_x": lam_x[sl], "lam_g": lam_g[rmap]}
        sol = make_solution(o.statement, P.view, sub, stats, error, w0[sl], local[k], pv_k,
                            solve_time, build_time)
        sol.violations = [v if v.name.startswith(prefixes[k])
                          else Violation(prefixes[k] + v.name, v.amount) for v in sol.violations]
        sol.t = sol.t + start
        attach_sampling(sol, P.view)  # x_at: collocation polynomials, shooting integrators
        starts.append(start)
        start = start + sol.tf
        phases.append(sol)
    found = [v for s in phases for v in s.violations]
    junction_found: list[Violation] = []
    if res is not None:
        jr = built.junction_rows
        lbg, ubg = bounds[2][jr], bounds[3][jr]
        with np.errstate(invalid="ignore"):
            amount = np.maximum(lbg - g[jr], g[jr] - ubg)
        amount = np.where(np.isfinite(g[jr]), amount, np.inf)  # a NaN row is never satisfied
        for r in np.nonzero(amount > VIOLATION_TOL)[0]:
            junction_found.append(Violation(built.junction_labels[int(r)], float(amount[r])))
    found += junction_found
    found.sort(key=lambda v: -v.amount)
    worst = max([s.stats.max_violation for s in phases] + [v.amount for v in found] + [0.0])
    cost = (float(restore_nonfinite(np.asarray(res["f"], dtype=float).reshape(-1))[0])
            if res is not None else float("nan"))
    # As for one OCP (`make_solution`): a NaN or inf anywhere, a junction row or the summed
    # cost included, is never success, whatever the solver said.
    finite = bool(np.isfinite(cost)) and all(np.isfinite(v.amount) for v in junction_found)
    success = all(s.success for s in phases) and finite
    status = phases[0].status if finite else "Invalid_Number_Detected"
    name = built.nlp.preset.name
    if error is not None:
        message = phases[0].message
    elif success:
        message = f"{name} converged ({status}) in {stats.get('iter_count', 0)} iterations"
    else:
        shown = "; ".join(str(v) for v in found[:8])
        message = (f"{name} did not converge: {status} after {stats.get('iter_count', 0)} "
                   f"iterations" + (f"; violated: {shown}" if found else ""))
    t, x, names = join_phases(phases, traj.continuity)
    sizes = built.nlp.sizes()
    st = TrajectoryStats(iterations=int(stats.get("iter_count", 0)), solve_time=solve_time,
                         build_time=build_time, max_violation=worst, solver=name, **sizes,
                         objective_scale=float(stats.get("objective_scale", 1.0)))
    return TrajectorySolution(
        phases=phases, success=success, status=status, message=message, cost=cost, t=t, x=x,
        state_names=names, start_times=np.array(starts), violations=found, stats=st,
        _w=w, _lam_x=lam_x, _lam_g=lam_g, _key=built.key)
