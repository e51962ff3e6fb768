"""What a multi-start search found: the distinct local optima, the failures, a table."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..solution.solution import Solution

__all__ = ["COST_TOL", "STATE_TOL", "Failure", "MultiStart", "Optimum", "group_optima"]

#: Two solutions are one optimum when their costs differ by at most this, relative to
#: ``max(1, |cost|)`` ...
COST_TOL = 1e-6
#: ... and their states at every node (and their final times) by at most this, relative
#: to each state's range over all solutions (at least 1).
STATE_TOL = 1e-3


@dataclass(frozen=True)
class Optimum:
    """One distinct local optimum.

    Attributes
    ----------
    cost : float
    solution : Solution
        The lowest-cost solution that reached it (the first start among equals).
    count : int
        How many starts reached it.
    starts : tuple of int
        Which starts reached it.
    """

    cost: float
    solution: Solution
    count: int
    starts: tuple[int, ...]

    @property
    def tf(self) -> float:
        """Final time of the optimum's solution."""
        return float(self.solution.tf)


@dataclass(frozen=True)
class Failure:
    """A start that did not converge.

    Attributes
    ----------
    start : int
        The start's index.
    label : str
        How the start was made (see `Start`).
    kind : str
        ``"not-converged"`` (the solver returned without success), ``"error"`` (an exception
        in the solve), ``"timeout"`` (killed past its time limit) or ``"crashed"`` (the
        worker died).
    reason : str
    solution : Solution or None
        What the solver returned, where it returned.
    """

    start: int
    label: str
    kind: str
    reason: str
    solution: Solution | None = field(default=None, repr=False)


def _same(a: Solution, b: Solution, scale: np.ndarray, cost_tol: float, state_tol: float) -> bool:
    if abs(a.cost - b.cost) > cost_tol * max(1.0, abs(a.cost), abs(b.cost)):
        return False
    if a.x.shape != b.x.shape or abs(a.tf - b.tf) > state_tol * max(1.0, abs(a.tf)):
        return False
    return bool(np.all(np.abs(a.x - b.x) <= state_tol * scale[None, :]))


def group_optima(solutions: list[Solution | None], cost_tol: float = COST_TOL,
                 state_tol: float = STATE_TOL) -> list[Optimum]:
    """The distinct optima among the successful `solutions`, sorted by cost.

    Solutions are visited by (cost, start index); each joins the first optimum it matches
    (costs within `cost_tol`, states and final times within `state_tol`, see `COST_TOL`,
    `STATE_TOL`) or founds a new one. The result depends only on the solutions, not on
    the order they came back in.
    """
    good = [(s.cost, i, s) for i, s in enumerate(solutions)
            if s is not None and s.success and np.isfinite(s.cost)]
    if not good:
        return []
    good.sort(key=lambda item: (item[0], item[1]))
    stacked = np.concatenate([s.x for _, _, s in good if s.x.shape == good[0][2].x.shape])
    scale = np.maximum(stacked.max(axis=0) - stacked.min(axis=0), 1.0)
    groups: list[list[tuple[float, int, Solution]]] = []
    for item in good:
        for group in groups:
            if _same(group[0][2], item[2], scale, cost_tol, state_tol):
                group.append(item)
                break
        else:
            groups.append([item])
    return [Optimum(float(g[0][0]), g[0][2], len(g),
                    tuple(sorted(i for _, i, _ in g))) for g in groups]


@dataclass(frozen=True)
class MultiStart:
    """The result of `multistart`.

    Attributes
    ----------
    best : Solution or None
        The lowest-cost successful solution (None when no start converged).
    optima : list of Optimum
        The distinct local optima, sorted by cost.
    solutions : list of (Solution or None)
        One per start, in start order (None where the start timed out, crashed or raised).
    failures : list of Failure
        The starts that did not converge, in start order.
    labels : tuple of str
        How each start was made.
    seed : int or None
    wall_time : float
        Seconds for the whole search, from building this process's NLP and making the
        starts (local workers start up meanwhile) to the last outcome.
    where : str
        Where it ran (``"2 local workers"``, ``"dask tcp://..."``).
    busy : tuple of float
        Seconds each worker (each batch, on a cluster) spent in solves, one per worker.
    """

    best: Solution | None
    optima: list[Optimum]
    solutions: list[Solution | None]
    failures: list[Failure]
    labels: tuple[str, ...]
    seed: Any
    wall_time: float
    where: str
    busy: tuple[float, ...] = ()

    @property
    def busy_fraction(self) -> tuple[float, ...]:
        """Each worker's time in solves over the search's wall time (1: never idle)."""
        return tuple(b / self.wall_time if self.wall_time > 0 else 0.0 for b in self.busy)

    @property
    def n(self) -> int:
        """Number of starts."""
        return len(self.solutions)

    def table(self) -> str:
        """A printable summary: one row per distinct optimum, then the failures by kind."""
        head = (f"multi-start: {self.n} starts, {len(self.optima)} distinct optima, "
                f"{len(self.failures)} failed "
                f"({self.where}, {self.wall_time:.1f} s, seed {self.seed})")
        lines = [head]
        if self.optima:
            lines.append(f"{'#':>3}  {'cost':>14}  {'tf':>10}  {'count':>5}  first start")
            for k, o in enumerate(self.optima):
                first = o.starts[0]
                lines.append(f"{k:>3}  {o.cost:>14.6f}  {o.tf:>10.4f}  {o.count:>5}  "
                             f"{first} ({self.labels[first]})")
        kinds: dict[str, int] = {}
        for f in self.failures:
            kinds[f.kind] = kinds.get(f.kind, 0) + 1
        if kinds:
            lines.append("failed: " + ", ".join(f"{v} {k}" for k, v in sorted(kinds.items())))
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.table()

    def __repr__(self) -> str:
        best = "none" if self.best is None else f"{self.best.cost:.6g}"
        return (f"MultiStart(n={self.n}, optima={len(self.optima)}, failures={len(self.failures)}, "
                f"best={best})")
