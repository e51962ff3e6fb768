"""`NLP`: a built nonlinear program, the solver call and what a solution is read back with.

`NLPBuilder.finish` (`ocpkit.ocp.nlp.builder`) returns one: the CasADi ``nlpsol`` built once, its
warm-start instance (made on demand with `Solver.warm_options`), the trajectory map and the index
maps that turn an OCP's current numbers into the solver's inputs, so a re-solve with new
values builds nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, TypedDict

import casadi as ca
import numpy as np

from ..._casadi.fastcall import BufferedCall, PinnedCall
from ..solvers.base import derivative_options
from ..solvers.hazard import nan_hazards
from ..solvers.quiet import build_nlpsol, no_banner
from ..solvers.repeatable import fresh_instance, needs_fresh_instance
from ..solvers.scaling import wrap_call
from ..solvers.watchdog import guarded_call, needs_watchdog, watchdog_limit
from ..solvers.watched_worker import WatchedWorker
from .autojit import switch_when_ready

__all__ = ["NLP"]


class NLPSizes(TypedDict):
    """The sizes of an NLP (`NLP.sizes`), as `SolveStats` takes them."""

    n_variables: int
    n_constraints: int
    nnz_jacobian: int
    nnz_hessian: int


@dataclass
class NLP:
    """A built NLP: the solver, the trajectory map and the index maps. Built once, solved often."""

    solver: ca.Function
    traj: ca.Function
    maps: Any  # the index maps (`ocpkit.ocp.nlp.builder._IndexMaps`)
    w: ca.SX
    g: ca.SX
    f: ca.SX
    p: ca.SX
    build_time: float = 0.0
    n_solves: int = 0
    control_roots: np.ndarray | None = None
    # Set by `OCP.build`: the cache key, the problem, the transcription and solver preset.
    key: tuple | None = None
    spec: Any = field(default=None, repr=False)
    transcription: Any = None
    preset: Any = None
    default_start: tuple | None = field(default=None, repr=False)
    options: dict = field(default_factory=dict, repr=False)
    #: Indices of X, U and tf in the variables when they are plain variables (then
    #: unpacking a solution is indexing, not a function call).
    picks: np.ndarray | None = field(default=None, repr=False)
    #: ``(indices, Function(w, p))``: start values of carried copies from the others.
    carried: tuple | None = field(default=None, repr=False)
    #: What the solvers are built from: the symbolic problem, or a compiled library's path.
    source: Any = field(default=None, repr=False)
    #: The objective scaling the solver needs from its caller
    #: (`ocpkit.ocp.solvers.scaling`), or None.
    scaling: Any = field(default=None, repr=False)
    _warm: ca.Function | None = field(default=None, repr=False)
    _sizes: NLPSizes | None = field(default=None, repr=False)
    _calls: dict = field(default_factory=dict, repr=False)  # BufferedCall per instance
    #: The forked children that run a watched solver's calls (`WatchedWorker`), cold and warm.
    _workers: dict = field(default_factory=dict, repr=False)
    _node_tau: np.ndarray | None = field(default=None, repr=False)
    _duals: Any = field(default=None, repr=False)
    _hazard: tuple | None = field(default=None, repr=False)  # `nan_hazards`, once asked
    #: For `ocpkit.ocp.solution.sampling`: the transcription's `Interpolant` (asked once).
    sampling: Any = field(default=None, repr=False)
    #: ``jit="auto"``: the background compile to switch to (`ocpkit.ocp.nlp.autojit`),
    #: None once switched or when there is none.
    compiling: Any = field(default=None, repr=False)
    #: The stage structure of a stage-wise layout (`ocpkit.ocp.nlp.stages.StageStructure`),
    #: for solvers that take it; None: not laid out stage-wise (or not stage-wise).
    stages: Any = field(default=None, repr=False)

    def dual_layout(self) -> Any:
        """Where each multiplier sits (`ocpkit.ocp.nlp.duals.DualLayout`), computed once."""
        if self._duals is None:
            from .duals import dual_layout

            self._duals = dual_layout(self.maps, self.node_tau)
        return self._duals

    @property
    def node_tau(self) -> np.ndarray:
        """The transcription's node positions in [0, 1], shape (N+1,), computed once."""
        if self._node_tau is None:
            tau = np.array(self.transcription.tau, dtype=float)
            tau.setflags(write=False)
            self._node_tau = tau
        return self._node_tau

    @property
    def layout(self) -> tuple:
        """What a warm start must match: transcription and sizes (the variable order is the
        same for every solver of equal size, so IPOPT's multipliers can start SQP).
        """
        return (self.transcription.key(), self.preset.stagewise, self.maps.nw, self.maps.ng)

    def warm_solver(self) -> ca.Function:
        """The solver for warm starts from a nearby solution (built by the first one).

        An interior-point method restarted at a solution with its default initial barrier
        parameter first walks away from it; the warm instance starts with a small one
        (and, for IPOPT, from the given multipliers, which IPOPT ignores unless
        ``warm_start_init_point`` is set). These options are fixed when a solver is
        created, hence a second instance (`Solver.warm_options`; none: SQP takes the
        multipliers as they are).
        """
        spec = self.preset
        if not spec.warm_options:
            return self.solver
        if self._warm is None:
            plugin = spec.plugin
            opts = dict(self.options)
            inner = dict(spec.warm_options)
            inner.update(opts.get(plugin, {}))
            opts[plugin] = inner
            # reuse the derivative functions the main instance made
            opts.update(derivative_options(self.solver, spec.warm_derivatives))
            self._warm = build_nlpsol(self.solver.name() + "_warm", spec, self.source, opts)
        return self._warm

    def call(self, inputs: dict[str, np.ndarray], *, warm: bool = False) -> tuple[dict, dict]:
        """Run the solver (the warm instance if `warm`) on numpy inputs, without conversions.

        Parameters
        ----------
        inputs : dict of str to ndarray
            ``x0, p, lbx, ubx, lbg, ubg`` and optionally ``lam_x0, lam_g0``.
        warm : bool
            Use `warm_solver`.

        Returns
        -------
        outputs : dict of str to ndarray
            ``x (nw,), f (1,), g (ng,), lam_x (nw,), lam_g (ng,), lam_p (np,)``.
        stats : dict
            The solver's statistics of this call.
        """
        if self.compiling is not None:
            switch_when_ready(self)  # jit="auto": the compiled library once it is ready
        solver = self.warm_solver() if warm else self.solver
        caller = self._calls.get(warm)
        if self.preset is not None and needs_fresh_instance(self.preset, self.options):
            solver = fresh_instance(solver, self.source, self.options, self.preset)
            caller = None  # see repeatable.py
        if caller is None or caller.fn is not solver:
            with no_banner(self.preset is not None and self.preset.banner):
                # the buffer (made here) and the first call make the call memory
                caller = self._calls[warm] = wrap_call(PinnedCall(solver), self.scaling)
                return self._run(caller, inputs, warm)
        return self._run(caller, inputs, warm)

    def _run(self, caller: Any, inputs: dict[str, np.ndarray],
             warm: bool = False) -> tuple[dict, dict]:
        """``caller(inputs)``, under a watchdog when `watchdog_reason` says so: in a forked
        child kept for the solver instance (cold or `warm`), `WatchedWorker`, which raises
        `SolverHang` after `watchdog_limit` of this NLP's size.
        """
        if self.watchdog_reason() is None:
            return caller(inputs)
        worker = self._workers.get(warm)
        if worker is None or worker.call is not caller:  # one child per solver instance
            if worker is not None:
                worker.stop()
            worker = self._workers[warm] = WatchedWorker(caller, self.preset.name)
        return worker(inputs, watchdog_limit(self.maps.nw))

    def watchdog_reason(self) -> str | None:
        """Why this NLP's solves run under the watchdog (`ocpkit.ocp.solvers.watchdog`), or
        None when they do not: a solver that can spin forever on a NaN or inf
        (`needs_watchdog`) and an NLP where one can appear (`nan_hazard`: a ``sqrt``, a
        ``log`` or a division by a variable in a constraint, say). Found once per NLP.
        """
        plugin = None if self.preset is None else self.preset.plugin
        if not needs_watchdog(plugin):
            return None
        if self._hazard is None:
            self._hazard = nan_hazards(self.w, self.p, self.f, self.g)
        return self._hazard[0]

    def nonfinite_cost_reason(self) -> str | None:
        """Why the cost's value can be NaN or inf at finite variables (``"exp in the
        cost"``), from the pass that `watchdog_reason` makes; None when it cannot, or when
        no such pass is made for this NLP's solver (then nothing is proven either way:
        see `watchdog_reason`, which then says None too).
        """
        if self.watchdog_reason() is None and self._hazard is not None:
            return self._hazard[1]
        return None

    def watched(self, caller: Any) -> Any:
        """`caller` (``inputs -> (outputs, stats)``), run under the watchdog when
        `watchdog_reason` says so: a hang then raises `SolverHang` after
        `watchdog_limit` of this NLP's size.
        """
        if self.watchdog_reason() is None:
            return caller
        limit, name = watchdog_limit(self.maps.nw), self.preset.name

        def guarded(inputs: dict[str, np.ndarray]) -> tuple[dict, dict]:
            return guarded_call(lambda: caller(inputs), limit, name=name)

        return guarded

    def trajectory(self, w: np.ndarray, pv: np.ndarray) -> list[np.ndarray]:
        """`traj` evaluated at the variables `w` (nw,) and parameters `pv` (np,): ``X (nx, N+1),
        U (nu, N), tf (1, 1)`` and, for interpolated controls, their samples (nu, N*d).
        """
        caller: BufferedCall | Literal[False] | None = self._calls.get("traj")
        if caller is None:
            dense = all(self.traj.sparsity_out(i).is_dense() for i in range(self.traj.n_out()))
            caller = PinnedCall(self.traj, stats=False) if dense else False
            self._calls["traj"] = caller
        if caller is False:  # structural zeros: the plain call keeps the shapes right
            return [np.asarray(v, dtype=float) for v in self.traj(w, pv)]
        shapes = self._calls.get("traj_shapes")
        if shapes is None:
            shapes = self._calls["traj_shapes"] = (
                tuple(self.traj.name_in()),
                tuple((name, self.traj.size_out(i)) for i, name in enumerate(self.traj.name_out())))
        outs, _ = caller(dict(zip(shapes[0], (w, pv))))
        return [outs[name].reshape(size, order="F") for name, size in shapes[1]]

    def sizes(self) -> NLPSizes:
        """Numbers of variables, constraints and Jacobian / Hessian nonzeros (computed once)."""
        if self._sizes is None:
            jac = self._nnz("nlp_jac_g")
            hess = self._nnz("nlp_hess_l")
            if jac is None:
                jac = int(ca.jacobian(self.g, self.w).nnz())
            if hess is None:
                lam = type(self.g).sym("lam", self.g.numel())
                hess = int(ca.triu(ca.hessian(self.f + ca.dot(lam, self.g), self.w)[0]).nnz())
            self._sizes = {
                "n_variables": self.maps.nw, "n_constraints": self.maps.ng,
                "nnz_jacobian": jac, "nnz_hessian": hess,
            }
        return self._sizes

    def _nnz(self, fname: str) -> int | None:
        try:
            fun = self.solver.get_function(fname)
        except RuntimeError:  # not every plugin builds this function
            return None
        sp = fun.sparsity_out(fun.n_out() - 1)
        return int(ca.triu(ca.DM.ones(sp)).nnz()) if fname == "nlp_hess_l" else int(sp.nnz())

    def row_label(self, i: int) -> str:
        """What constraint row `i` of ``g`` is ("continuity of x at interval 3", ...)."""
        return self.maps.row_labels[i]

    def var_label(self, i: int, state_names, control_names) -> str:
        """What the bound on variable `i` of ``w`` is, naming the state or control by
        `state_names` and `control_names`.
        """
        for start, n, label, node, kind in self.maps.var_labels:
            if start <= i < start + n:
                j = i - start
                if kind == "x" and n == len(state_names):
                    return f"bound on {label} {state_names[j]} at node {node}"
                if kind == "u" and n == len(control_names):
                    return f"bound on control {control_names[j]} at node {node}"
                if kind == "tf":
                    return "bound on final time"
                return f"bound on {label} {j} at node {node}"
        return f"bound on variable {i}"
