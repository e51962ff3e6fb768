"""`Solution`: the plan a solve returns, with statistics, sampling, diagnostics and I/O.

A failed solve is still a `Solution` (``success=False``) holding the solver's status and
message, the last iterate and the violated constraints by name; `raise_for_status` turns it
into a `SolveError`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..._validation import check_name
from ...errors import SolveError
from .sampling import lagrange_basis, sample_controls, sample_states
from .verdict import FINAL_TOL, PATH_TOL, Verdict, check_tolerances, verdict

__all__ = ["Solution", "SolveStats", "Violation", "lagrange_basis"]


@dataclass
class SolveStats:
    """Statistics of one solve.

    Attributes
    ----------
    iterations : int
        Solver iterations.
    solve_time : float
        Wall time of the solver call [s].
    build_time : float
        Time spent building the NLP and the solver for this solve [s]; 0 when reused.
    n_variables, n_constraints : int
        NLP size.
    nnz_jacobian, nnz_hessian : int
        Nonzeros of the constraint Jacobian and of the Lagrangian Hessian (upper triangle).
    max_violation : float
        Largest violation of a constraint or bound at the returned point.
    solver : str
    transcription : str
    resim : dict or None
        Re-simulation defect, filled by `Solution.resimulate`.
    mesh_history : list of dict or None
        With ``OCP.solve(..., refine=)``: one dict per round (``round, N, max_error,
        iterations, build_time, solve_time, estimate_time, success, cost, warm, degree``).
    objective_scale : float
        The factor the solver's objective was scaled by (fatrop: IPOPT's gradient-based
        rule, `ocpkit.ocp.solvers.scaling`; 1 when unscaled or scaled inside the solver).
    solver_choice : str
        Why `solver` ran: ``"requested"`` when the user named it, else the reason of
        ``solver="auto"`` (`ocpkit.ocp.solvers.auto`), a fallback included.
    """

    iterations: int = 0
    solve_time: float = 0.0
    build_time: float = 0.0
    n_variables: int = 0
    n_constraints: int = 0
    nnz_jacobian: int = 0
    nnz_hessian: int = 0
    max_violation: float = 0.0
    solver: str = ""
    transcription: str = ""
    resim: dict | None = None
    mesh_history: list | None = None
    objective_scale: float = 1.0
    solver_choice: str = "requested"


@dataclass(frozen=True)
class Violation:
    """A constraint or bound that does not hold at the returned point."""

    name: str
    amount: float

    def __str__(self) -> str:
        return f"{self.name} (violated by {self.amount:.3g})"


@dataclass
class Solution:
    """The result of `OCP.solve`.

    Attributes
    ----------
    t : ndarray, shape (N+1,)
        Node times.
    x : ndarray, shape (N+1, nx)
        States at the nodes.
    u : ndarray, shape (N, nu)
        Controls of the intervals (piecewise constant).
    tf : float
    cost : float
        Objective value.
    success : bool
    status : str
        The solver's return status (IPOPT's ``Solve_Succeeded``, ...).
    message : str
        A sentence saying what happened; names violated constraints on failure.
    stats : SolveStats
    violations : list of Violation
        Constraints and bounds violated at the returned point (by more than 1e-6).
    state_names, control_names : tuple of str
    params : dict
        The OCP parameter values used.
    u_points : (ndarray (d,), ndarray (N, d, nu)) or None
        For transcriptions whose controls are polynomials on each interval (collocation):
        the roots in [0, 1] and the control values there. `u_at` and `resimulate` use them;
        ``u`` then holds interval averages.
    variables : dict of str to ndarray
        The design variables' optimal values by name (`OCP.variable`), shape (n,) each.
    verdict : Verdict
        Whether the plan is accurate (computed on first access, then kept): `check`.
    """

    t: NDArray[np.float64]
    x: NDArray[np.float64]
    u: NDArray[np.float64]
    tf: float
    cost: float
    success: bool
    status: str
    message: str
    stats: SolveStats
    state_names: tuple[str, ...]
    control_names: tuple[str, ...]
    violations: list[Violation] = field(default_factory=list)
    params: dict[str, Any] = field(default_factory=dict)
    u_points: tuple | None = field(default=None, repr=False, compare=False)
    model: Any = field(default=None, repr=False, compare=False)
    #: Collocation states, ``(roots (d+1,), values (N, d+1, nx))``, read from the iterate
    #: by `ocpkit.ocp.solution.sampling.attach_sampling` (None for shooting).
    x_points: tuple | None = field(default=None, repr=False, compare=False)
    _sampler: Any = field(default=None, repr=False, compare=False)  # shooting: the interval map
    variables: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)
    # The raw iterate and multipliers, for warm starts of the same NLP.
    _w: NDArray[np.float64] | None = field(default=None, repr=False, compare=False)
    _lam_x: NDArray[np.float64] | None = field(default=None, repr=False, compare=False)
    _lam_g: NDArray[np.float64] | None = field(default=None, repr=False, compare=False)
    # What NLP layout `_w` belongs to: (transcription key, solver, n_variables, n_constraints).
    _layout: tuple | None = field(default=None, repr=False, compare=False)
    # (ProblemSpec, parameter values): the path constraints, for re-simulation.
    _problem: Any = field(default=None, repr=False, compare=False)
    # For warm starts on another mesh: the OCP statement it solved ((id, version) of the
    # OCP) and a weak reference to its NLP (whose labels place the multipliers).
    _origin: tuple | None = field(default=None, repr=False, compare=False)
    _nlp: Any = field(default=None, repr=False, compare=False)
    # What a loaded archive said of the model (`solution_io.model_spec`), for messages.
    _model_spec: dict | None = field(default=None, repr=False, compare=False)
    # The re-simulation verdict once computed (`verdict`, `check`), and its tolerances.
    _verdict: Verdict | None = field(default=None, repr=False, compare=False)
    _tolerances: tuple = field(default=(PATH_TOL, FINAL_TOL), repr=False, compare=False)

    # -- access ---------------------------------------------------------------------------
    @property
    def N(self) -> int:
        """Number of intervals."""
        return int(self.u.shape[0])

    def state(self, name: str) -> NDArray[np.float64]:
        """State `name` at the nodes, shape (N+1,)."""
        return self.x[:, check_name(name, self.state_names, "state")]

    def control(self, name: str) -> NDArray[np.float64]:
        """Control `name` on the intervals, shape (N,)."""
        return self.u[:, check_name(name, self.control_names, "control")]

    def algebraic(self, name: str) -> NDArray[np.float64]:
        """Algebraic state `name` of a DAE model at the nodes, shape (N+1,)."""
        from .algebraic import algebraic_at_nodes

        return algebraic_at_nodes(self, name)

    def x_at(self, t: ArrayLike) -> NDArray[np.float64]:
        """States at times `t`, on the transcription's own polynomial (`solution.sampling`).

        Collocation: the interval's collocation polynomial; shooting: the transcription's
        integrator run from the interval's first node.

        Parameters
        ----------
        t : float or array_like, shape (K,)
            Times in ``[0, tf]``.

        Returns
        -------
        ndarray
            Shape (nx,) for a scalar `t`, (K, nx) for an array (time-major, as ``x``).

        Raises
        ------
        DimensionError
            If a time is NaN or outside ``[0, tf]``.
        """
        return sample_states(self, t)

    def u_at(self, t: ArrayLike) -> NDArray[np.float64]:
        """Controls at times `t`: piecewise constant (right-continuous; the last at ``tf``),
        or the collocation polynomial of the interval when `u_points` is set.

        Returns shape (nu,) for a scalar `t`, (K, nu) for an array; raises `DimensionError`
        for NaN or times outside ``[0, tf]``.
        """
        return sample_controls(self, t)

    def resimulate(self, method: str = "cvodes", refine: int = 10):
        """Integrate the plan's controls accurately and report its defect.

        The defect (largest state error at the nodes, at the end, and the largest path
        constraint violation on the fine grid) is also stored in ``stats.resim``.

        Parameters
        ----------
        method : {"cvodes", "rk4"}
            CVODES (adaptive) or fixed-step RK4 on the fine grid.
        refine : int
            Fine-grid points per interval.

        Returns
        -------
        Resimulation
        """
        from .resimulate import resimulate

        res = resimulate(self, method, refine)
        self.stats.resim = res.as_dict()
        self._verdict = None  # judged again on this re-simulation
        return res

    # -- verdict --------------------------------------------------------------------------
    @property
    def verdict(self) -> Verdict:
        """The re-simulation verdict (`ocpkit.ocp.solution.verdict`): computed on first access
        (a CVODES re-simulation, unless `resimulate` ran), then kept.

        ``verdict.accurate`` says whether the accurately re-simulated plan keeps the path
        constraints and reaches its final state within the tolerances of `check` (1e-3
        each by default); ``verdict.warnings`` says what failed, by name.
        """
        if self._verdict is None:
            self._verdict = verdict(self, *self._tolerances)
        return self._verdict

    def check(self, path_tol: float | None = None, final_tol: float | None = None) -> Verdict:
        """Judge the plan with other tolerances, keep them and return the verdict.

        Parameters
        ----------
        path_tol : float, optional
            Largest path-constraint violation between the nodes, relative to
            ``1 + |bound|`` (default: the current one, 1e-3 at first).
        final_tol : float, optional
            Largest final-state miss, infinity norm (default: the current one, 1e-3).

        Returns
        -------
        Verdict

        Raises
        ------
        ValueError
            A tolerance that is not a positive finite number.
        """
        path = self._tolerances[0] if path_tol is None else path_tol
        final = self._tolerances[1] if final_tol is None else final_tol
        self._tolerances = check_tolerances(path, final)
        self._verdict = None
        return self.verdict

    def report(self) -> str:
        """A few lines for a person: status, message, cost, tf, NLP size, iterations, times,
        the worst violations by name and the verdict (computed if it is not yet).
        """
        from .report import solution_report

        return solution_report(self)

    # -- status ---------------------------------------------------------------------------
    def raise_for_status(self) -> "Solution":
        """Raise `SolveError` if the solve failed; return the solution otherwise."""
        if not self.success:
            raise SolveError(self.message)
        return self

    def summary(self) -> dict[str, Any]:
        """Key numbers as a JSON-ready dict."""
        out = {
            "success": bool(self.success), "status": self.status, "tf": float(self.tf),
            "cost": float(self.cost), "iterations": int(self.stats.iterations),
            "solve_time": float(self.stats.solve_time), "build_time": float(self.stats.build_time),
            "max_violation": float(self.stats.max_violation), "N": self.N,
            "n_variables": self.stats.n_variables, "n_constraints": self.stats.n_constraints,
            "solver": self.stats.solver, "transcription": self.stats.transcription,
            "violations": [str(v) for v in self.violations[:10]],
        }
        if self.stats.resim is not None:
            out["resim"] = dict(self.stats.resim)
        if self.stats.mesh_history is not None:
            out["mesh_history"] = [dict(r) for r in self.stats.mesh_history]
        return out

    def __repr__(self) -> str:
        state = "success" if self.success else f"FAILED ({self.status})"
        judged = ("" if self._verdict is None
                  else ", accurate" if self._verdict.accurate else ", INACCURATE")
        return (f"Solution({state}, tf={self.tf:.6g}, cost={self.cost:.8g}, N={self.N}, "
                f"iterations={self.stats.iterations}{judged})")

    # -- I/O ------------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Save to an ``.npz`` archive (arrays, statistics, names, model); `load` reads it.

        Parameters
        ----------
        path : str or Path
            Ends in ``.npz``, or has no suffix (``.npz`` is then added); any other suffix
            raises `ValueError` rather than writing a file of another name.

        Returns
        -------
        Path
            The file written.

        Notes
        -----
        A built-in model is saved by class and parameters, so the loaded solution
        re-simulates; a user's model is not (set ``sol.model`` on the loaded solution).
        """
        from .io import save_solution

        return save_solution(self, path)

    @classmethod
    def load(cls, path: str | Path) -> "Solution":
        """Read a solution written by `save`.

        Raises
        ------
        FileNotFoundError
            No file at `path`.
        ValueError
            The file is not an archive written by `save` (a text file, an ``.npz`` without
            ``meta``, ...).
        """
        from .io import load_solution

        return load_solution(cls, path, stats_type=SolveStats, violation_type=Violation)
