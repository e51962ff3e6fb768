"""`MPC`: model predictive control, an OCP re-solved from the measured state at every sample.

The NLP is built once (`OCP.build` with ``measured_initial=True``: every state fixed at
node 0 to a value set per call, path constraints and state bounds not imposed there); a
call sets the measured state, shifts the last plan one sampling step (states, controls and
multipliers, `ocpkit.controllers.shift`) and runs a second solver instance made for warm
starts (small initial barrier parameter, the iteration budget), or with ``real_time=True``
one SQP step as one function (`ocpkit.controllers.rti`). A failed re-plan is data: the
controller applies the previous plan, shifted, and records the failure. The solver is
called through buffers bound once (`ocpkit._casadi.fastcall.PinnedCall`), and the bounds are
assembled again only when the OCP's numbers change (`mpc_setup.MeasuredBounds`).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._casadi.fastcall import PinnedCall
from .._validation import check_int
from ..errors import DimensionError, OptionError, SolveError
from ..ocp.problem import OCP
from ..ocp.session.auto import budget_needs
from ..ocp.solution.solution import Solution, SolveStats
from ..ocp.solvers.base import Solver
from ..ocp.solvers.quiet import no_banner
from ..ocp.solvers.registry import solver_choices, solver_preset
from ..ocp.solvers.scaling import wrap_call
from ..ocp.transcriptions.base import Transcription
from .base import as_states, check_time
from .first_solve import check_first_solve, first_search
from .mpc_fallback import ReplanFallback, build_replans, called, judge, replan_choice
from .mpc_setup import (
    ON_FAILURE,
    MeasuredBounds,
    MPCFailure,
    active_only,
    check_arguments,
    check_choices,
    check_time_parameter,
    check_unchanged,
    cold_start,
    failed_replan,
    real_time_options,
    sampling_time_of,
    switch_compiled,
    warm_caller,
)
from .shift import Shifter
from .window import RecentList

__all__ = ["MPC", "MPCFailure", "ON_FAILURE"]

class MPC:
    """Receding-horizon control: ``u = mpc(t, x)`` re-solves `ocp` from state `x` at time `t`.

    Parameters
    ----------
    ocp : OCP
        The problem over one horizon. Its own initial state, if any, is ignored: each call
        fixes the measured state, and path constraints and state bounds do not apply to it
        (a plant state a little inside a margin must not make the step infeasible). Design
        variables (`OCP.variable`) are optimized again at every re-plan, from the last
        plan's values.
    transcription : Transcription
        ``MultipleShooting(N=20, integrator="rk4")``, say.
    solver : {"auto", "ipopt", "fatrop", "sqpmethod"} or Solver
        A registered name or a `Solver` object (as for `OCP.solve`); ``"auto"`` (the
        default): the rule's pick among the solvers with what the settings need
        (`real_time`, `max_iter`, `max_time`), kept for every re-plan; `solver_choice` says why.
        A re-plan the pick fails is solved again by IPOPT from the same start within the
        step (`ocpkit.controllers.mpc_fallback`; that step's ``stats`` say so).
    solver_options : dict, optional
        As for `OCP.solve`; they apply to every call.
    sampling_time : float, optional
        Time between re-plans [s]. A call less than this after the last re-plan returns the
        control held from it (zero-order hold), so `simulate` may step the plant more
        finely; a call at an earlier time than the last re-plan re-plans. Default: the
        first interval of a fixed horizon, ``tf * mesh[0]``; required for a free horizon.
    max_iter : int, optional
        Iteration budget of each warm re-plan (the first call of a run, cold, keeps the
        solver's own limit). A re-plan that spends it without converging is applied (and
        warm-starts the next) if its iterate violates no constraint by more than
        `budget_tol`, and recorded in `limited`; otherwise it is a failure.
    max_time : float, optional
        Wall-time budget of each warm re-plan [s] (IPOPT only: ``max_wall_time``), with
        the same rule.
    budget_tol : float, optional
        See `max_iter` (default 1e-6; real-time iterations accept every iterate).
    real_time : bool, optional
        Real-time iterations: one SQP step per re-plan (`max_iter` steps if given), the full
        step accepted (needs ``solver="sqpmethod"``; an interior-point method cannot stop
        after one step at a useful point). The step is one CasADi function,
        `ocpkit.controllers.rti.RealTimeIteration` (QP solver ``solver_options["qpsol"]``,
        qrqp unless named: quiet, 0.75 ms a P3 step against qpOASES's 6.7 ms; compiled whole
        with `jit`), not sqpmethod's loop.
    on_failure : {"shift", "iterate", "raise"}
        ``"shift"`` (default): apply the previous plan, shifted to the current time, and
        record the failure in `failures`; ``"iterate"``: apply the solver's last iterate;
        ``"raise"``: raise `SolveError`. With no previous plan (a failed first call),
        ``"shift"`` applies the iterate if it is finite, else the initial guess.
    time_parameter : str, optional
        Name of a scalar OCP parameter set to the call's time `t` before each solve, for
        time-varying references (``ocp.parameter("t0", 0.0)``; then `ocp.t` is relative
        to the plan's start). Without it `ocp.t` is absolute time: each plan starts at
        the call's `t` (a number given at each solve, nothing rebuilt).
    warm_start : {"shift", "primal", "cold"}
        ``"shift"`` (default): start each re-plan from the last plan shifted by the elapsed
        time, states, controls and multipliers, on the warm-start solver instance (small
        initial barrier parameter, the budget); ``"primal"``: the shifted states and
        controls only, as a cold start on the first instance, without the budget (what a
        shifted guess passed as a dict to `OCP.solve` gives); ``"cold"``: every call from
        `guess` (for comparisons).
    guess : Solution or dict, optional
        Initial guess of the first (cold) solve of a run; default: the straight line from
        the measured state to the OCP's final state.
    cold_solver : {"ipopt", "sqpmethod"} or Solver, optional
        Solver of the cold solves (the first call of a run), when not `solver`: with
        ``real_time=True``, ``"ipopt"`` gives the single SQP steps a converged start.
        Needs the same NLP layout as `solver` (not fatrop with another).
    jit : bool or "auto", optional
        Compile the NLP's functions (`OCP.build`); ``"auto"`` (default): the first re-plans
        run interpreted while they compile in the background, later ones switch to them.
        Real-time iterations: the step function likewise (qrqp; `RealTimeIteration`).
    first_solve : {"cold", "multistart"}, optional
        ``"multistart"``: before the loop, search the OCP as stated (its own initial state)
        from `starts` starts (`ocpkit.ocp.multistart`, on local worker processes); the first
        re-plan of every run starts from the best plan (``mpc.first_search`` holds the
        search). Default ``"cold"``: from `guess` or the straight line.
    starts : int, optional
        Starts of the ``"multistart"`` search (default 16).
    stats_window : int or None, optional
        How many of the latest re-plans `stats`, `step_times`, `failures` and `limited`
        keep (default 10,000; None: all), so that memory stays flat over a long run.

    Attributes
    ----------
    plan : Solution or None
        The last re-plan's solution (times relative to its start, `plan_time`).
    plan_time : float or None
        Time at which `plan` starts [s].
    stats : list of SolveStats
        One per re-plan since the last `reset` (the latest `stats_window`).
    failures : list of MPCFailure
    limited : list of float
        Times of the re-plans stopped by the budget and applied.
    step_times : ndarray, shape (n_replans,)
        Wall time of each re-plan [s], from the measured state to the returned control.
    nlp : ocpkit.ocp.nlp.builder.NLP
        The NLP built once.
    fallback : Solver or None
        Under ``solver="auto"``: the solver that solves a failed re-plan again within its
        step (IPOPT); None for a named solver, real-time iterations, or when the pick is it.

    Notes
    -----
    An MPC keeps state between calls (the warm start, the held control), so it is a
    stateful `Controller`: `simulate` and `rollout` call `reset` before a run, and it takes
    one state at a time (``vectorized = False``).

    Examples
    --------
    >>> import numpy as np
    >>> from ocpkit.dynamics import DoubleIntegrator
    >>> from ocpkit.ocp import OCP, MultipleShooting
    >>> ocp = OCP(DoubleIntegrator(), horizon=2.0)      # no initial state: MPC measures it
    >>> ocp.minimize(running=lambda x, u: x["x"] ** 2 + x["y"] ** 2
    ...              + 0.1 * u["ax"] ** 2 + 0.1 * u["ay"] ** 2)
    >>> mpc = MPC(ocp, MultipleShooting(N=20, integrator="rk4"))
    >>> u = mpc(0.0, np.array([1.0, 0.0, 0.0, 0.0]))   # re-plan from x at t = 0
    >>> u.shape, mpc.plan.success, round(float(u[0]), 6)   # pushes back at the 0.5 m/s^2 bound
    ((2,), True, -0.5)
    """

    #: One state at a time: the controller's state belongs to one trajectory.
    vectorized = False

    def __init__(
        self,
        ocp: OCP,
        transcription: Transcription,
        solver: str | Solver = "auto",
        solver_options: Mapping[str, Any] | None = None,
        *,
        sampling_time: float | None = None,
        max_iter: int | None = None,
        max_time: float | None = None,
        real_time: bool = False,
        on_failure: str = "shift",
        time_parameter: str | None = None,
        warm_start: str = "shift",
        guess: Solution | Mapping[str, Any] | None = None,
        cold_solver: str | Solver | None = None,
        budget_tol: float = 1e-6,
        jit: bool | str = "auto",
        first_solve: str = "cold",
        starts: int = 16,
        stats_window: int | None = 10_000,
    ) -> None:
        check_arguments(ocp, sampling_time, max_iter, max_time, real_time, budget_tol, jit)
        self.stats_window = (None if stats_window is None
                             else check_int(stats_window, "stats_window", 1))
        check_choices(transcription, on_failure, warm_start)
        requested = solver  # the search of ``first_solve="multistart"`` picks for itself
        solver, self.solver_choice, fallback = replan_choice(
            ocp.statement, transcription, solver, solver_options,
            budget_needs(real_time, max_iter, max_time))
        spec = solver_preset(solver)
        cold_spec = solver_preset(cold_solver) if cold_solver is not None else spec
        if real_time:
            if not spec.real_time:
                raise OptionError(f"`real_time` needs {solver_choices('real_time')}, "
                                  f"got {spec.name!r}")
            if max_time is not None:
                raise OptionError(f"`max_time` needs {solver_choices('time_option')} (a "
                                  f"wall-time limit); real-time iterations take `max_iter` steps")
            max_iter = 1 if max_iter is None else max_iter
            solver_options = real_time_options(solver_options, spec)  # qrqp unless named
        check_time_parameter(ocp, time_parameter)
        check_first_solve(first_solve, starts)
        self.ocp, self.transcription, self.solver = ocp, transcription, solver
        self.on_failure, self.real_time = on_failure, bool(real_time)
        self.time_parameter, self.guess = time_parameter, guess
        self.max_iter, self.max_time = max_iter, max_time
        self.warm_start = warm_start
        self.budget_tol = float(budget_tol)
        n_before = ocp.n_builds
        # `ocp.t` is absolute time: the horizon starts at the call's t (a number per solve)
        self._start_time = time_parameter is None and ocp.statement.spec(True).uses_time
        nlp, self.solver_choice, fallback = build_replans(
            lambda pick: ocp.build(transcription, pick, solver_options, jit=jit,
                                   measured_initial=True, start_time=self._start_time),
            solver, self.solver_choice, fallback)  # "auto": the fallback if the pick cannot
        self.nlp = nlp
        if nlp.preset is not spec:  # the pick could not take it: the fallback throughout
            cold_spec = nlp.preset if cold_spec is spec else cold_spec
            solver = self.solver = spec = nlp.preset
        # "auto": a re-plan the pick fails is solved again by the fallback (`mpc_fallback`)
        self._fallback = (None if fallback is None or real_time else ReplanFallback(
            nlp, fallback, solver_options, max_iter, max_time, self.solver_choice))
        self.build_time = nlp.build_time if ocp.n_builds > n_before else 0.0
        self.sampling_time = sampling_time_of(sampling_time, ocp, transcription)
        self._ocp_version = ocp.statement.version  # the statement the NLP was built from
        maps = nlp.maps
        self._x0_cols = maps.x_idx[0]
        self._u0_cols = maps.u_idx[0]
        ((rows, idx),) = [(r, i) for kind, r, i in maps.sources if kind == "initial"]
        self._x0_rows, self._x0_idx = rows, idx
        self._nx, self._nu = ocp.model.nx, ocp.model.nu
        t0 = time.perf_counter()
        self._shifter = Shifter(nlp.dual_layout())
        self._warm, self._warm_call = warm_caller(nlp, self.real_time, max_iter, max_time,
                                                  jit)
        cold = nlp
        if cold_spec is not spec:
            cold = ocp.build(transcription, cold_spec, None, jit=jit,
                             measured_initial=True, start_time=self._start_time)
            if cold.layout[2:] != nlp.layout[2:] or cold.preset.stagewise != nlp.preset.stagewise:
                raise OptionError(f"`cold_solver` {cold_spec.name!r} lays the NLP out otherwise "
                                  f"than {spec.name!r}; pick one of the same kind")
        self._cold_nlp = cold
        with no_banner():  # qpOASES's licence, printed when a solver's memory is made
            self._cold_call = cold.watched(wrap_call(PinnedCall(cold.solver), cold.scaling))
        # An interior point's multipliers of inactive constraints are tiny, not zero; an SQP
        # active-set QP started from them takes every bound as active (the first warm step
        # of P3 with real-time iterations: 26 ms against 0.6 ms).
        self._sqp_after_ip = nlp.preset.active_set and not cold.preset.active_set
        self.build_time += time.perf_counter() - t0
        self._sizes = nlp.sizes()
        self._transcription_repr = repr(transcription)
        self._bounds = MeasuredBounds(ocp, maps.bounds, self._x0_cols, self._x0_rows,
                                      self._x0_idx)
        # ``first_solve="multistart"``: the first re-plan starts from the best of `starts`
        self.first_search = first_search(
            ocp, transcription, cold_solver or requested,
            solver_options if cold_solver in (None, requested) else None, guess, first_solve,
            starts)
        if self.first_search is not None and self.first_search.best is not None:
            self.guess = self.first_search.best
        self.reset()

    # -- set-up ---------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the warm start, the held control and the records of the last run."""
        self._last: tuple | None = None  # (w, lam_x, lam_g, t, tf) of the last good plan
        self._held: NDArray[np.float64] | None = None
        self._t_replan: float | None = None
        self._pending: tuple | None = None  # what `plan` is made from, lazily
        self._plan: Solution | None = None
        self.plan_time: float | None = None
        self.stats: RecentList[SolveStats] = RecentList(self.stats_window)
        self.failures: RecentList[MPCFailure] = RecentList(self.stats_window)
        self.limited: RecentList[float] = RecentList(self.stats_window)
        self._step_times: RecentList[float] = RecentList(self.stats_window)

    @property
    def fallback(self) -> Solver | None:
        """The solver that solves a re-plan the pick failed again, or None (see the class)."""
        return None if self._fallback is None else self._fallback.solver

    @property
    def step_times(self) -> NDArray[np.float64]:
        """Wall time [s] of each recent re-plan (the latest `stats_window`), oldest first."""
        return np.array(self._step_times)

    def set_parameter(self, name: str, value: ArrayLike) -> None:
        """Set an OCP parameter for the next re-plans (a wind estimate, say); builds nothing."""
        self.ocp.set_parameter(name, value)

    # -- the call -------------------------------------------------------------------------
    def __call__(self, t: float, x: ArrayLike) -> NDArray[np.float64]:
        """The control to apply at time `t` in state `x`.

        Parameters
        ----------
        t : float
            Time [s].
        x : array_like, shape (nx,) or (1, nx)
            The measured state, from which the plan starts.

        Returns
        -------
        u : ndarray, shape (nu,) (or (1, nu) for a (1, nx) state)

        Raises
        ------
        DimensionError
            For a stack of several states: an MPC follows one trajectory.
        """
        X, single = as_states(x, self._nx)  # numeric, finite, (nx,) or (R, nx)
        if X.shape[0] != 1:
            raise DimensionError(
                f"`x` must have shape ({self._nx},): an MPC is stateful and follows one "
                f"trajectory, got shape {np.shape(x)} (simulate each trajectory on its own)")
        X = X.reshape(self._nx)
        t = check_time(t)
        eps = 1e-9 * max(1.0, abs(t))
        due = (self._t_replan is None or t < self._t_replan - eps  # time went back: re-plan
               or t + eps >= self._t_replan + self.sampling_time)
        if due:
            u = self._replan(t, X)
        else:
            assert self._held is not None  # held since the first re-plan, which was due
            u = self._held.copy()
        return u if single else u[None, :]

    def _replan(self, t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
        t_start = time.perf_counter()
        check_unchanged(self.ocp, self._ocp_version)
        new = switch_compiled(self.nlp, self._cold_nlp, self._warm, self._warm_call,
                              self.max_iter, self.max_time)  # jit="auto"
        if new is not None:
            self._warm, self._warm_call, self._cold_call = new
        if self.time_parameter is not None:
            self.ocp.set_parameter(self.time_parameter, t)
        pv = self.ocp.statement.parameter_values
        if self._start_time:
            pv = np.append(pv, float(t))
        bounds = self._bounds(x)
        lbx, ubx, lbg, ubg = bounds
        shifted = None
        if self._last is not None:
            w, lam_x, lam_g, t_last, tf_last = self._last
            cmap, rmap = self._shifter.maps(max(t - t_last, 0.0) / tf_last)
            shifted = cmap(w)
        if shifted is not None and self.warm_start == "shift":
            w0, caller = shifted.copy(), self._warm_call
            duals = {"lam_x0": cmap(lam_x), "lam_g0": rmap(lam_g)}
        elif shifted is not None and self.warm_start == "primal":
            w0, duals, caller = shifted.copy(), {}, self._cold_call
        else:
            w0, duals = cold_start(self.ocp.statement, self.nlp, self.guess, x, pv,
                                      self._x0_cols)
            caller = self._cold_call
        w0[self._x0_cols] = x
        inputs = dict(x0=w0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, p=pv, **duals)
        res, stats, error, solve_time = called(caller, inputs)
        # A warm re-plan stopped by its budget: applied if its iterate is feasible (always
        # in real-time mode), else a failure.
        verdict = judge(self.nlp.preset, res, stats, error, bounds, caller is self._warm_call,
                        self.real_time, self.budget_tol, self.max_iter)
        preset, choice = self.nlp.preset, self.solver_choice
        if not verdict.ok and self._fallback is not None:  # "auto": solved again, same start
            res, stats, error, more, verdict, choice = self._fallback.retry(
                inputs, bounds, preset.name, verdict, error, self.budget_tol, self.max_iter)
            solve_time += more
            preset = self._fallback.solver
        status, finite, worst = verdict.status, verdict.finite, verdict.worst
        budget, ok = verdict.limited, verdict.ok
        if budget:
            self.limited.append(t)
        if ok:
            assert res is not None  # a converged or applied plan is a finite result
            w_new = res["x"]
            tf = (float(w_new[self.nlp.maps.tf_idx[-1]]) if self.ocp.horizon.free
                  else self.ocp.statement.tf_guess)  # a ParametricTime: its current value
            lam_x, lam_g = res["lam_x"], res["lam_g"]
            if self._sqp_after_ip and caller is self._cold_call:
                lam_x, lam_g = active_only(lam_x), active_only(lam_g)
            self._last = (w_new, lam_x, lam_g, t, tf)
            u = w_new[self._u0_cols].copy()
        else:
            message = error or f"{preset.name}: {status}"
            if self.on_failure == "raise":
                raise SolveError(f"MPC re-plan at t = {t:g} failed: {message}")
            u, failure = failed_replan(t, status, message, self.on_failure, shifted, res,
                                       finite, w0, self._u0_cols)
            self.failures.append(failure)
        u = np.clip(u, *self.ocp.statement.control_bounds)
        self._held, self._t_replan = u, t
        self._pending = (res, stats, error, w0, bounds, pv, solve_time, preset.name, choice)
        self._plan, self.plan_time = None, t
        wall = time.perf_counter() - t_start
        self._step_times.append(wall)
        self.stats.append(self._solve_stats(stats, solve_time, worst, preset.name, choice))
        return u.copy()

    def _solve_stats(self, stats: dict, solve_time: float, worst: float, solver: str,
                     choice: str) -> SolveStats:
        first = len(self.stats) == 0 and not self.stats.dropped
        return SolveStats(
            iterations=int(stats.get("iter_count", 0)), solve_time=solve_time,
            build_time=self.build_time if first else 0.0, max_violation=worst,
            solver=solver, transcription=self._transcription_repr, **self._sizes,
            objective_scale=float(stats.get("objective_scale", 1.0)), solver_choice=choice)

    @property
    def plan(self) -> Solution | None:
        """The last re-plan as a `Solution` (made on first access), None before any."""
        if self._plan is None and self._pending is not None:
            from ..ocp.session.diagnostics import make_solution

            res, stats, error, w0, bounds, pv, solve_time, solver, choice = self._pending
            self._plan = make_solution(self.ocp.statement, self.nlp, res, stats, error, w0,
                                       bounds, pv, solve_time, 0.0)
            self._plan.stats.solver, self._plan.stats.solver_choice = solver, choice
            if self._start_time:  # the statement's functions take the OCP's parameters
                self._plan._problem = (self.nlp.spec, pv[:-1])
        return self._plan

    def __repr__(self) -> str:
        return (f"MPC({self.transcription!r}, solver={self.nlp.preset.name!r}, "
                f"sampling_time={self.sampling_time:g})")

