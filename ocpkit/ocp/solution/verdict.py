"""Whether a plan is accurate: the re-simulation verdict printed next to the solver's status.

A solver that converged says the NLP is solved, not that the plan is right: forward Euler
with N = 50 cuts into an obstacle between its nodes. `verdict` re-simulates the plan's
controls accurately (`Solution.resimulate`, CVODES) and says whether that trajectory keeps
the path constraints (between the nodes too) and reaches the plan's final state, each within
a tolerance; the command line and the examples print it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..._validation import check_positive

__all__ = ["Verdict", "verdict", "combine", "check_tolerances", "PATH_TOL", "FINAL_TOL"]

#: Largest violation of a path constraint by the accurate re-simulation that still counts as
#: keeping it, relative to ``1 + |bound|`` (a clearance ``d^2 >= 9`` may be short by 0.01).
PATH_TOL = 1e-3
#: Largest distance (infinity norm) between the re-simulated and the planned final state.
FINAL_TOL = 1e-3


@dataclass(frozen=True)
class Verdict:
    """The re-simulation verdict of a plan.

    Attributes
    ----------
    accurate : bool
        The re-simulation keeps the path constraints within `path_tol` and ends within
        `final_tol` of the plan's final state.
    method : str
        The re-simulation's integrator.
    node_error, final_error : float
        Largest state error at the nodes, and at the final time (infinity norm).
    path_violation : float or None
        Largest path-constraint violation on the fine grid, in the constraint's units (None:
        no path constraints).
    path_relative : float or None
        The same relative to ``1 + |bound|`` of each constraint row (what `path_tol` bounds).
    path_tol, final_tol : float
    final_miss : dict of str to float
        The final-state error of each state by name, largest first (empty when unknown).
    warnings : tuple of str
        One sentence per failed check.
    """

    accurate: bool
    method: str
    node_error: float
    final_error: float
    path_violation: float | None
    path_relative: float | None
    path_tol: float
    final_tol: float
    warnings: tuple[str, ...]
    final_miss: dict = field(default_factory=dict, compare=False)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready fields (the ``--json`` output's ``"verdict"``)."""
        return {"accurate": self.accurate, "method": self.method, "node_error": self.node_error,
                "final_error": self.final_error, "path_violation": self.path_violation,
                "path_relative": self.path_relative, "path_tol": self.path_tol,
                "final_tol": self.final_tol,
                "warnings": list(self.warnings), "final_miss": dict(self.final_miss)}

    def summary(self) -> str:
        """One line: ``accurate`` or ``INACCURATE`` with the numbers."""
        word = "accurate" if self.accurate else "INACCURATE"
        path = ("" if self.path_violation is None
                else f", path violation between nodes {self.path_violation:.2g}")
        return (f"plan {word} by re-simulation ({self.method}): final state off by "
                f"{self.final_error:.2g}{path}")


def verdict(sol: Any, path_tol: float = PATH_TOL, final_tol: float = FINAL_TOL,
            method: str = "cvodes") -> Verdict:
    """The re-simulation verdict of `sol` (re-simulated with `method` unless it already was).

    Parameters
    ----------
    sol : Solution
        The plan to judge.
    path_tol : float
        Tolerance on path-constraint violations of the re-simulated trajectory, relative to
        ``1 + |bound|`` of each constraint row.
    final_tol : float
        Tolerance on its final state's distance from the plan's (infinity norm).
    method : {"cvodes", "rk4"}
        Integrator for the re-simulation when ``sol.stats.resim`` is not set yet.
    """
    from .resimulate import resimulate

    resim = sol.stats.resim
    if resim is None or "final_miss" not in resim:  # (a dict from an older file)
        res = resimulate(sol, resim["method"] if resim is not None else method,
                         resim["refine"] if resim is not None else 10)
        resim = sol.stats.resim = res.as_dict()
    path = resim.get("max_path_violation")
    relative = None if path is None else resim["max_path_relative"]
    warnings = []
    # `not (a <= tol)`: a NaN defect (a re-simulation that blew up) is never accurate.
    if relative is not None and not relative <= path_tol:
        warnings.append(f"the accurate re-simulation violates a path constraint by {path:.3g} "
                        f"between the nodes ({relative:.2g} of 1 + |bound|, tolerance "
                        f"{path_tol:g}): refine the mesh or use a more accurate transcription")
    if not resim["final_error"] <= final_tol:
        worst = list((resim.get("final_miss") or {}).items())[:3]
        named = ", ".join(f"{n} by {e:.3g}" for n, e in worst)
        warnings.append(f"the accurate re-simulation misses the planned final state by "
                        f"{resim['final_error']:.3g} (tolerance {final_tol:g})"
                        + (f": {named}" if named else ""))
    return Verdict(accurate=not warnings, method=str(resim["method"]),
                   node_error=float(resim["node_error"]), final_error=float(resim["final_error"]),
                   path_violation=None if path is None else float(path),
                   path_relative=relative, path_tol=float(path_tol),
                   final_tol=float(final_tol), warnings=tuple(warnings),
                   final_miss=dict(resim.get("final_miss") or {}))


def check_tolerances(path_tol: float, final_tol: float) -> tuple[float, float]:
    """``(path_tol, final_tol)`` as floats; raises `ValueError` naming one that is not a
    positive finite number.
    """
    return check_positive(path_tol, "path_tol"), check_positive(final_tol, "final_tol")


def combine(verdicts: list[Verdict], labels: list[str]) -> Verdict:
    """One verdict for several plans (the phases of a trajectory): accurate when each is.

    Parameters
    ----------
    verdicts : list of Verdict
        One per plan, all with the same tolerances.
    labels : list of str
        A prefix per plan for its warnings ("phase 1: ").

    Returns
    -------
    Verdict
        The largest errors and violations over the plans; the warnings of each, prefixed.
    """
    paths = [v.path_violation for v in verdicts if v.path_violation is not None]
    rels = [v.path_relative for v in verdicts if v.path_relative is not None]
    warnings = tuple(f"{label}{w}" for v, label in zip(verdicts, labels) for w in v.warnings)
    return Verdict(accurate=all(v.accurate for v in verdicts), method=verdicts[0].method,
                   node_error=max(v.node_error for v in verdicts),
                   final_error=max(v.final_error for v in verdicts),
                   path_violation=max(paths) if paths else None,
                   path_relative=max(rels) if rels else None,
                   path_tol=verdicts[0].path_tol, final_tol=verdicts[0].final_tol,
                   warnings=warnings,
                   final_miss={f"{label}{n}": e for v, label in zip(verdicts, labels)
                               for n, e in v.final_miss.items()})
