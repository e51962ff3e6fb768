"""`Solution`: the plan a solve returns, with statistics, sampling, diagnostics and I/O.

A failed solve is still a `Solution` (``success=False``) holding the solver's status and
message, the last iterate and the violated constraints by name; `raise_for_status` turns it
into a `SolveError`.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import check_name
from ..errors import SolveError

__all__ = ["Solution", "SolveStats", "Violation", "lagrange_basis"]


def lagrange_basis(roots: NDArray[np.float64], s: ArrayLike) -> NDArray[np.float64]:
    """Lagrange basis polynomials of `roots` at points `s`: shape (len(s), len(roots))."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    out = np.ones((s.size, roots.size))
    for j, rj in enumerate(roots):
        for m, rm in enumerate(roots):
            if m != j:
                out[:, j] *= (s - rm) / (rj - rm)
    return out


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
        """States at times `t`, linearly interpolated between nodes.

        Parameters
        ----------
        t : float or array_like, shape (k,)

        Returns
        -------
        ndarray
            Shape (nx,) for a scalar `t`, (nx, k) for an array (scipy ``OdeSolution``'s rule).
        """
        tt = np.asarray(t, dtype=float)
        out = np.stack([np.interp(tt.ravel(), self.t, self.x[:, i]) for i in range(self.x.shape[1])])
        return out[:, 0] if tt.ndim == 0 else out

    def u_at(self, t: ArrayLike) -> NDArray[np.float64]:
        """Controls at times `t`: piecewise constant (right-continuous; the last at ``tf``),
        or the collocation polynomial of the interval when `u_points` is set.

        Returns shape (nu,) for a scalar `t`, (nu, k) for an array.
        """
        tt = np.asarray(t, dtype=float)
        flat = tt.ravel()
        k = np.clip(np.searchsorted(self.t, flat, side="right") - 1, 0, self.N - 1)
        if self.u_points is None:
            out = self.u[k].T
        else:
            roots, vals = self.u_points
            s = (flat - self.t[k]) / (self.t[k + 1] - self.t[k])
            basis = lagrange_basis(roots, s)  # (k, d)
            out = np.einsum("kd,kdn->nk", basis, vals[k])
        return out[:, 0] if tt.ndim == 0 else out

    def resimulate(self, method: str = "cvodes", refine: int = 10):
        """Integrate the plan's controls accurately and report its defect.

        The defect (largest state error at the nodes, at the end, and the largest path
        constraint violation on the fine grid) is also stored in ``stats.resim``.

        Parameters
        ----------
        method : {"cvodes", "rk4"}
        refine : int
            Fine-grid points per interval.

        Returns
        -------
        Resimulation
        """
        from .resimulate import resimulate

        res = resimulate(self, method, refine)
        self.stats.resim = res.as_dict()
        return res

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
        return out

    def __repr__(self) -> str:
        state = "success" if self.success else f"FAILED ({self.status})"
        return (f"Solution({state}, tf={self.tf:.6g}, cost={self.cost:.8g}, N={self.N}, "
                f"iterations={self.stats.iterations})")

    # -- I/O ------------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Save to an ``.npz`` file (arrays, statistics and names); `load` reads it back."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        meta = {
            "tf": self.tf, "cost": self.cost, "success": self.success, "status": self.status,
            "message": self.message, "stats": asdict(self.stats),
            "state_names": list(self.state_names), "control_names": list(self.control_names),
            "violations": [[v.name, v.amount] for v in self.violations],
            "params": {k: np.asarray(v).tolist() for k, v in self.params.items()},
            "layout": None if self._layout is None else repr(self._layout),
        }
        arrays = {"t": self.t, "x": self.x, "u": self.u}
        for key in ("_w", "_lam_x", "_lam_g"):
            if getattr(self, key) is not None:
                arrays[key] = getattr(self, key)
        if self.u_points is not None:
            arrays["u_roots"], arrays["u_values"] = self.u_points
        np.savez(path, meta=json.dumps(meta), **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> "Solution":
        """Read a solution written by `save`."""
        with np.load(Path(path), allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            extra = {k: data[k].copy() for k in ("_w", "_lam_x", "_lam_g") if k in data}
            if "u_roots" in data:
                extra["u_points"] = (data["u_roots"].copy(), data["u_values"].copy())
            t, x, u = data["t"].copy(), data["x"].copy(), data["u"].copy()
        return cls(
            t=t, x=x, u=u, tf=float(meta["tf"]), cost=float(meta["cost"]),
            success=bool(meta["success"]), status=meta["status"], message=meta["message"],
            stats=SolveStats(**meta["stats"]), state_names=tuple(meta["state_names"]),
            control_names=tuple(meta["control_names"]),
            violations=[Violation(n, float(a)) for n, a in meta["violations"]],
            params=meta["params"], _layout=_parse_layout(meta.get("layout")), **extra,
        )


def _parse_layout(text: str | None) -> tuple | None:
    """Read back a layout tuple written by `Solution.save` (literals only)."""
    if text is None:
        return None
    import ast

    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return None
