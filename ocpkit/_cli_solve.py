"""``ocpkit solve`` for any problem: a library problem by name, or ``MODULE:ATTR``.

``MODULE:ATTR`` names an `OCP`, a `Trajectory`, a benchmark `Problem`, or a callable taking
no argument that returns one of them (loaded as ``ocpkit bench --problem`` loads its
problems). The problem is solved with the transcription the options name, re-simulated
(`Solution.verdict`) unless ``--no-resim``, and printed as a report (or one JSON object).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

__all__ = ["resolve_problem", "solve_problem", "print_trajectory", "trajectory_json",
           "save_plot"]


def _library_names() -> list[str]:
    from .bench.problems import problems

    return list(problems())


def resolve_problem(item: str) -> tuple[Any, Any]:
    """``(statement, guess)`` for the ``problem`` argument `item`.

    Parameters
    ----------
    item : str
        A library problem's name (``ocpkit bench --list``) or ``MODULE:ATTR``.

    Returns
    -------
    statement : OCP or Trajectory
        A new statement (a library problem is built afresh).
    guess : callable or None
        ``guess(spec) -> dict | None``: the library problem's guess for a transcription spec.

    Raises
    ------
    ValueError
        An unknown name, a ``MODULE:ATTR`` that cannot be loaded, a callable that fails, or
        an object that is no problem; each message names the argument.
    """
    from ._validation import closest
    from .bench.cli import load_attribute
    from .bench.problem import Problem
    from .ocp import OCP, Trajectory

    kinds = (OCP, Trajectory, Problem)
    if ":" in item:
        obj = load_attribute(item, "problem")
        if callable(obj) and not isinstance(obj, kinds):
            try:
                obj = obj()
            except Exception as exc:  # noqa: BLE001 - the user's code: say what it raised
                raise ValueError(f"`problem {item}`: calling {item} raised "
                                 f"{type(exc).__name__}: {exc}") from None
        if not isinstance(obj, kinds):
            raise ValueError(f"`problem {item}` must name an OCP, a Trajectory, a Problem or a "
                             f"callable returning one, got {type(obj).__name__}")
    else:
        from .bench.problems import problems

        library = problems()
        if item not in library:
            hint = closest(item, [*library, "unicycle", "quadrotor"])
            extra = f"; did you mean {', '.join(map(repr, hint))}?" if hint else ""
            raise ValueError(
                f"`problem` must be unicycle, quadrotor, a library problem "
                f"({', '.join(library)}) or MODULE:ATTR, got {item!r}{extra}")
        obj = library[item]
    if isinstance(obj, Problem):
        return obj.build(), obj.initial_guess
    return obj, None


def solve_problem(args: argparse.Namespace, spec: dict[str, Any]) -> Any:
    """Solve the problem `args.problem` with the transcription `spec` names.

    Parameters
    ----------
    args : argparse.Namespace
        ``problem``, ``solver``, ``refine`` (None or a tolerance) and ``no_resim``.
    spec : dict
        A transcription spec (`ocpkit.bench.specs.make_transcription`), ``N`` included.

    Returns
    -------
    sol : Solution or TrajectorySolution
        Its verdict computed, unless ``args.no_resim``.
    bounds : dict
        The statement's bounds by name (`OCP.bounds`; a trajectory's phases together), for
        the figure.
    """
    from .bench.specs import make_transcription
    from .ocp import Trajectory

    statement, guess_fn = resolve_problem(args.problem)
    transcription = make_transcription(spec)
    guess = guess_fn(spec) if guess_fn is not None else None
    if isinstance(statement, Trajectory):
        if args.refine is not None:
            raise ValueError(f"`--refine` refines one OCP's mesh; {args.problem!r} is a "
                             f"Trajectory of {len(statement.phases)} phases")
        sol = statement.solve(transcription, solver=args.solver)
        bounds: dict = {}
        for phase in statement.phases:
            bounds = {**phase.bounds(), **bounds}
    else:
        bounds = statement.bounds()
        sol = statement.solve(transcription, solver=args.solver, guess=guess,
                              refine=args.refine)
    if not args.no_resim:
        _ = sol.verdict
    return sol, bounds


def print_trajectory(label: str, tsol: Any, judged: bool) -> None:
    """The human-readable output for a `TrajectorySolution`: a first line, then its report
    (without the verdict unless `judged`: ``--no-resim`` skips the re-simulation).
    """
    plan = ("" if not judged
            else f"; plan {'accurate' if tsol.verdict.accurate else 'INACCURATE'} by re-simulation")
    print(f"{label}: {'converged' if tsol.success else 'FAILED'} ({tsol.status}){plan}")
    if judged:
        lines = tsol.report().splitlines()[1:]
    else:
        from .ocp.solution import report

        lines = report.trajectory_report_lines(tsol)[1:]
    print("\n".join(lines))


def trajectory_json(label: str, tsol: Any, judged: bool) -> dict[str, Any]:
    """The ``--json`` object of a `TrajectorySolution` (with its verdict if `judged`)."""
    out: dict[str, Any] = {
        "problem": label, "success": bool(tsol.success), "status": str(tsol.status),
        "cost": float(tsol.cost), "tf": float(tsol.tf),
        "iterations": int(tsol.stats.iterations), "solve_time": float(tsol.stats.solve_time),
        "build_time": float(tsol.stats.build_time),
        "max_violation": float(tsol.stats.max_violation),
        "n_variables": tsol.stats.n_variables, "n_constraints": tsol.stats.n_constraints,
        "violations": [str(v) for v in tsol.violations[:10]],
        "phases": [s.summary() for s in tsol.phases],
    }
    if judged:
        out["verdict"] = tsol.verdict.as_dict()
    return out


def save_plot(sol: Any, path: str, resimulated: bool, bounds: dict | None = None) -> str:
    """Draw `sol` (`ocpkit.plotting.plot_solution`, with its re-simulation when there is one,
    and `bounds`) to the file `path`; returns the path written.
    """
    from pathlib import Path

    import matplotlib

    if "matplotlib.pyplot" not in sys.modules:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .plotting import plot_solution

    fig = plot_solution(sol, resimulate=resimulated, bounds=bounds)
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(target, dpi=110)
    plt.close(fig)
    return str(target)
