"""`TrajectorySolution`: the result of `Trajectory.solve`, one `Solution` per phase."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..._validation import check_name
from ...errors import SolveError
from ..solution.solution import Solution, Violation
from ..solution.verdict import FINAL_TOL, PATH_TOL, Verdict, check_tolerances, combine

__all__ = ["TrajectorySolution", "TrajectoryStats"]


@dataclass
class TrajectoryStats:
    """Numbers of one trajectory solve (the NLP of all phases together).

    ``objective_scale`` is the factor the solver's objective was scaled by (fatrop: IPOPT's
    gradient-based rule, `ocpkit.ocp.solvers.scaling`; 1 when unscaled or scaled inside the solver),
    as in `SolveStats`; so is ``solver_choice`` (why `solver` ran).
    """

    iterations: int
    solve_time: float
    build_time: float
    max_violation: float
    solver: str
    n_variables: int
    n_constraints: int
    nnz_jacobian: int
    nnz_hessian: int
    objective_scale: float = 1.0
    solver_choice: str = "requested"


@dataclass
class TrajectorySolution:
    """The solution of a `Trajectory`: the phases' `Solution` objects in physical time.

    Attributes
    ----------
    phases : list of Solution
        One per phase; ``phases[i].t`` (N_i+1,) starts at the phase's start time.
    success : bool
    status, message : str
    cost : float
        The trajectory's objective, the sum of the phases' costs.
    t : ndarray, shape (M,)
        All node times, a junction node once (twice when ``continuity=False``).
    x : ndarray, shape (M, n)
        The states that every phase has (`state_names`), at those times.
    state_names : tuple of str
    start_times : ndarray, shape (n_phases,)
    violations : list of Violation
        Named by phase: "phase 1 (glide): continuity of state v at the junction".
    stats : TrajectoryStats
    verdict : Verdict
        Whether every phase's plan is accurate (computed on first access, then kept):
        `check`.
    """

    phases: list[Solution]
    success: bool
    status: str
    message: str
    cost: float
    t: NDArray[np.float64]
    x: NDArray[np.float64]
    state_names: tuple[str, ...]
    start_times: NDArray[np.float64]
    violations: list[Violation]
    stats: TrajectoryStats
    _w: np.ndarray | None = field(default=None, repr=False)
    _lam_x: np.ndarray | None = field(default=None, repr=False)
    _lam_g: np.ndarray | None = field(default=None, repr=False)
    _key: Any = field(default=None, repr=False)
    _verdict: Verdict | None = field(default=None, repr=False, compare=False)
    _tolerances: tuple = field(default=(PATH_TOL, FINAL_TOL), repr=False, compare=False)

    def state(self, name: str) -> NDArray[np.float64]:
        """One state over the whole trajectory, shape (M,)."""
        return self.x[:, check_name(name, self.state_names, "state")]

    @property
    def tf(self) -> float:
        """The trajectory's final time (the end of the last phase)."""
        return float(self.phases[-1].t[-1])

    def resimulate(self, method: str = "cvodes", refine: int = 10) -> dict[str, Any]:
        """Re-simulate each phase's plan (`Solution.resimulate`) and report the worst defect.

        Returns
        -------
        dict
            ``node_error``, ``final_error`` and ``max_path_violation`` (None without path
            constraints): the largest over the phases; ``phases``: each phase's
            `Resimulation`.
        """
        runs = [s.resimulate(method, refine) for s in self.phases]
        self._verdict = None  # judged again on these re-simulations
        paths = [r.max_path_violation for r in runs if r.max_path_violation is not None]
        return {"method": method, "refine": refine,
                "node_error": max(float(r.node_error) for r in runs),
                "final_error": max(float(r.final_error) for r in runs),
                "max_path_violation": max(paths) if paths else None, "phases": runs}

    @property
    def verdict(self) -> Verdict:
        """The re-simulation verdict over all phases (`Solution.verdict` of each, with this
        trajectory's tolerances): accurate when every phase is; warnings name the phase.
        Computed on first access, then kept.
        """
        if self._verdict is None:
            verdicts = [s.check(*self._tolerances) for s in self.phases]
            self._verdict = combine(verdicts, [f"phase {k}: " for k in range(len(verdicts))])
        return self._verdict

    def check(self, path_tol: float | None = None, final_tol: float | None = None) -> Verdict:
        """Judge every phase with other tolerances (`Solution.check`), keep them and return
        the trajectory's verdict; raises `ValueError` for a tolerance that is not a positive
        finite number.
        """
        path = self._tolerances[0] if path_tol is None else path_tol
        final = self._tolerances[1] if final_tol is None else final_tol
        self._tolerances = check_tolerances(path, final)
        self._verdict = None
        return self.verdict

    def report(self) -> str:
        """A few lines for a person: status, cost, tf, NLP size, iterations, times, each
        phase, the worst violations by name and the verdict (computed if it is not yet).
        """
        from ..solution.report import trajectory_report

        return trajectory_report(self)

    def save(self, path: str | Path) -> Path:
        """Save to a folder: one ``phase_<k>.npz`` per phase (`Solution.save`) and
        ``trajectory.json`` (verdict, cost, start times, statistics); `load` reads it.

        Parameters
        ----------
        path : str or Path
            The folder (created if missing).

        Returns
        -------
        Path
            The folder.
        """
        folder = Path(path)
        folder.mkdir(parents=True, exist_ok=True)
        for k, s in enumerate(self.phases):
            s.save(folder / f"phase_{k}.npz")
        meta = {"format": "ocpkit-trajectory-1", "success": self.success,
                "status": str(self.status), "message": self.message, "cost": self.cost,
                "start_times": self.start_times.tolist(), "n_phases": len(self.phases),
                "continuity": self.t.size == sum(s.t.size for s in self.phases)
                - len(self.phases) + 1,
                "violations": [[v.name, v.amount] for v in self.violations],
                "stats": asdict(self.stats)}
        (folder / "trajectory.json").write_text(json.dumps(meta, indent=1))
        return folder

    @classmethod
    def load(cls, path: str | Path) -> "TrajectorySolution":
        """Read a trajectory solution written by `save`.

        Raises
        ------
        FileNotFoundError
            No ``trajectory.json`` in the folder `path`.
        ValueError
            The file was not written by `save`.
        """
        folder = Path(path)
        meta_file = folder / "trajectory.json"
        if not meta_file.is_file():
            raise FileNotFoundError(f"`path` {str(folder)!r} holds no trajectory.json")
        meta = json.loads(meta_file.read_text())
        if not isinstance(meta, dict) or meta.get("format") != "ocpkit-trajectory-1":
            raise ValueError(f"`path` {str(folder)!r}: trajectory.json was not written by "
                             f"TrajectorySolution.save")
        phases = [Solution.load(folder / f"phase_{k}.npz") for k in range(meta["n_phases"])]
        t, x, names = join_phases(phases, bool(meta["continuity"]))
        return cls(phases=phases, success=bool(meta["success"]), status=meta["status"],
                   message=meta["message"], cost=float(meta["cost"]), t=t, x=x,
                   state_names=names, start_times=np.array(meta["start_times"], float),
                   violations=[Violation(n, float(a)) for n, a in meta["violations"]],
                   stats=TrajectoryStats(**meta["stats"]))

    def raise_for_status(self) -> "TrajectorySolution":
        """Raise `SolveError` if the solve failed; return the solution otherwise."""
        if not self.success:
            raise SolveError(self.message)
        return self

    def __repr__(self) -> str:
        judged = ("" if self._verdict is None
                  else ", accurate" if self._verdict.accurate else ", INACCURATE")
        return (f"TrajectorySolution(success={self.success}, status={self.status!r}, "
                f"cost={self.cost:.6g}, phases={len(self.phases)}, tf={self.tf:.6g}{judged})")


def join_phases(phases: list[Solution], continuity: bool) -> tuple:
    """``(t, x, names)``: the phases' nodes in one array, junction nodes once when
    `continuity` (the later phase's first node dropped).
    """
    names = [n for n in phases[0].state_names if all(n in s.state_names for s in phases)]
    ts, xs = [], []
    for i, s in enumerate(phases):
        cols = [list(s.state_names).index(n) for n in names]
        start = 1 if (i > 0 and continuity) else 0
        ts.append(s.t[start:])
        xs.append(s.x[start:, cols])
    return np.concatenate(ts), np.concatenate(xs, axis=0), tuple(names)
