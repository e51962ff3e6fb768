"""The ``ocpkit`` command: ``demo``, ``solve`` and ``bench``.

Human-readable output by default; ``--json`` prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import runpy
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["main", "build_parser", "solve_reference", "DEMO_EXAMPLES"]

#: The reference problems `ocpkit solve` states itself (with their guesses and options);
#: any other name is a library problem or MODULE:ATTR (`ocpkit._cli_solve`).
REFERENCE_PROBLEMS = ("unicycle", "quadrotor")

#: The examples `ocpkit demo` runs, in order: P2, P2, P1, P3.
DEMO_EXAMPLES = (
    "01_turtlebot_rollouts.py",
    "02_double_integrator_rollouts.py",
    "03_unicycle_obstacle.py",
    "04_quadrotor_gain_scheduling.py",
)


def _examples_dir() -> Path:
    """The example scripts: the copy a wheel ships, else ``examples/`` of a checkout."""
    here = Path(__file__).resolve().parent
    packaged = here / "_examples"
    return packaged if packaged.is_dir() else here.parent / "examples"


# -- demo ---------------------------------------------------------------------------------
def run_demo(out: Path | None) -> int:
    """Run the reference examples headless and say where their figures went."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    if out is not None and out.exists() and not out.is_dir():  # before minutes of solves
        print(f"ocpkit demo: error: `--out` must be a folder, got the file {str(out)!r}",
              file=sys.stderr)
        return 2
    folder = _examples_dir()
    if not folder.is_dir():
        print(f"ocpkit demo: no example scripts in {folder} (a broken install?)", file=sys.stderr)
        return 2
    if out is None and folder.name == "_examples":
        # Installed from a wheel: the figures go under the working directory, not into
        # site-packages.
        out = Path(os.environ.get("OCPKIT_OUT") or "out")
    sys.path.insert(0, str(folder))
    failures = 0
    for name in DEMO_EXAMPLES:
        path = folder / name
        if not path.exists():
            continue
        print(f"\n=== {name} " + "=" * max(0, 60 - len(name)))
        argv = [] if out is None else ["--out", str(out / path.stem)]
        t0 = time.perf_counter()
        try:
            module = runpy.run_path(str(path), run_name="ocpkit_demo")
            result = module["main"](argv)
        except Exception as exc:  # noqa: BLE001 - a demo reports every example's fate
            failures += 1
            print(f"{name} failed: {type(exc).__name__}: {exc}", file=sys.stderr)
            continue
        print(f"[{name}: {time.perf_counter() - t0:.1f} s; figures in {_figure_folder(result)}]")
    return 1 if failures else 0


def _figure_folder(result: Any) -> str:
    """Where an example's `main()` result says it saved its figures."""
    if not isinstance(result, dict):
        return "?"
    if result.get("out"):
        return str(result["out"])
    figures = result.get("figures") or []
    return str(Path(figures[0]).parent) if figures else "?"


# -- solve --------------------------------------------------------------------------------
def _spec(method: str, N: int, integrator: str | None, degree: int, scheme: str) -> dict:
    """The transcription spec the `solve` options name (shooting defaults to RK4, as
    `MultipleShooting` and `SingleShooting` do).
    """
    spec: dict[str, Any] = {"method": method, "N": N}
    if method == "dc":
        spec.update(degree=degree, scheme=scheme)
    else:
        spec["integrator"] = integrator or "rk4"
    return spec


def _transcription(method: str, N: int, integrator: str | None, degree: int, scheme: str):
    """The transcription the `solve` options name, from the transcription registry: each
    option the method takes (its registry defaults' keys) and that was given, the others
    left to the class (shooting defaults to RK4, as `MultipleShooting` and
    `SingleShooting` do).
    """
    from .ocp.transcriptions.registry import method_of

    entry = method_of(method)
    given = {"integrator": integrator, "degree": degree, "scheme": scheme}
    return entry.cls(N, **{k: v for k, v in given.items() if k in entry.defaults and v is not None})


def solve_reference(problem: str, *, alpha: float = 1.0, N: int = 50, method: str = "ms",
                    integrator: str | None = None, degree: int = 3, scheme: str = "radau",
                    solver: str = "auto", side: str = "right", resim: bool = True,
                    refine: float | None = None):
    """Solve reference problem P1 ("unicycle") or the P3 plan ("quadrotor").

    Returns
    -------
    Solution
    """
    from .bench.reference import p1_guess, p1_ocp, p3_guess, p3_ocp

    transcription = _transcription(method, N, integrator, degree, scheme)
    if problem == "unicycle":
        ocp, guess = p1_ocp(alpha), p1_guess(side)
    elif problem == "quadrotor":
        ocp, guess = p3_ocp(), p3_guess()
    else:
        raise ValueError(f"`problem` must be 'unicycle' or 'quadrotor', got {problem!r}")
    sol = ocp.solve(transcription, solver=solver, guess=guess, refine=refine)
    if resim:
        sol.resimulate("cvodes")
    return sol


def _reference_ocp(args: argparse.Namespace) -> tuple:
    """The OCP (or Trajectory) and transcription ``ocpkit solve`` names (for ``--starts``):
    a reference problem, a library problem or ``MODULE:ATTR``.
    """
    from ._cli_solve import resolve_problem
    from .bench.reference import p1_ocp, p3_ocp

    tr = _transcription(args.method, args.N, args.integrator, args.degree, args.scheme)
    if args.problem in REFERENCE_PROBLEMS:
        return (p1_ocp(args.alpha) if args.problem == "unicycle" else p3_ocp()), tr
    return resolve_problem(args.problem)[0], tr


def _print_solution(problem: str, sol) -> None:
    s = sol.summary()
    v = sol.verdict if sol.stats.resim is not None else None
    plan = ("" if v is None
            else f"; plan {'accurate' if v.accurate else 'INACCURATE'} by re-simulation")
    print(f"{problem}: {'converged' if sol.success else 'FAILED'} ({sol.status}){plan}")
    print(f"  {sol.stats.transcription} on {sol.stats.solver}")
    print(f"  tf          {s['tf']:.6f} s")
    print(f"  cost        {s['cost']:.8g}")
    print(f"  iterations  {s['iterations']}")
    print(
        f"  solve time  {1e3 * s['solve_time']:.2f} ms   build time {1e3 * s['build_time']:.1f} ms")
    print(f"  NLP         {s['n_variables']} variables, {s['n_constraints']} constraints")
    print(f"  max violation {s['max_violation']:.2e}")
    if "resim" in s:
        r = s["resim"]
        mpv = r["max_path_violation"]
        print(f"  re-simulation ({r['method']}): node error {r['node_error']:.2e}, "
              f"final error {r['final_error']:.2e}"
              + ("" if mpv is None else f", path violation between nodes {mpv:.2e}"))
        _print_verdict(v)
    if not sol.success:
        print(f"  {sol.message}")


def _print_verdict(v) -> None:
    print(f"  verdict     {v.summary()}")
    for line in v.warnings:
        print(f"  WARNING: {line}")


def run_solve(args: argparse.Namespace) -> int:
    from . import _cli_solve
    from ._cli_checks import check_solve_args
    from .errors import OCPDefinitionError, OptionError

    try:
        check_solve_args(args)
        if args.starts is not None or args.scheduler is not None:  # a multi-start search
            from ._cli_multistart import run_multistart

            return run_multistart(args, *_reference_ocp(args))
        if args.problem in REFERENCE_PROBLEMS:
            sol = solve_reference(args.problem, alpha=args.alpha, N=args.N, method=args.method,
                                  integrator=args.integrator, degree=args.degree,
                                  scheme=args.scheme, solver=args.solver, side=args.side,
                                  resim=not args.no_resim, refine=args.refine)
            bounds = None
        else:
            sol, bounds = _cli_solve.solve_problem(args, _spec(args.method, args.N, args.integrator,
                                                       args.degree, args.scheme))
    except (OCPDefinitionError, OptionError, ValueError, TypeError) as exc:
        print(f"ocpkit solve: {exc}", file=sys.stderr)
        return 2
    trajectory = not hasattr(sol, "summary")
    if args.json:
        if trajectory:
            out = _cli_solve.trajectory_json(args.problem, sol, judged=not args.no_resim)
        else:
            out = {"problem": args.problem, **sol.summary()}
            if sol.stats.resim is not None:
                out["verdict"] = sol.verdict.as_dict()
        if args.problem == "unicycle":
            out.update(alpha=args.alpha, side=args.side)
    elif trajectory:
        _cli_solve.print_trajectory(args.problem, sol, judged=not args.no_resim)
    else:
        _print_solution(args.problem, sol)
    if args.plot is not None:
        written = _cli_solve.save_plot(sol, args.plot, resimulated=not args.no_resim,
                                       bounds=bounds)
        if args.json:
            out["plot"] = written
        else:
            print(f"  figure      {written}")
    if args.json:
        print(json.dumps(out))
    return 0 if sol.success else 1


# -- parser -------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    """The ``ocpkit`` command-line parser, with its subcommands and their options."""
    from . import __version__

    p = argparse.ArgumentParser(prog="ocpkit", description="Optimal control on CasADi.")
    p.add_argument("--version", action="version", version=_version_line(__version__))
    sub = p.add_subparsers(dest="command", required=True)

    demo = sub.add_parser("demo", help="run the reference examples (P2, P1, P3), save figures")
    demo.add_argument("--out", type=Path, default=None,
                      help="base folder for the figures (default: out/<example>/)")

    # Options that apply to some problems or methods only default to None here; the
    # defaults named in their help are filled in by `check_solve_args`, which refuses an
    # option given where it does not apply.
    solve = sub.add_parser("solve", help="solve a problem and print its numbers and verdict")
    solve.add_argument("problem", metavar="PROBLEM",
                       help="unicycle: P1 around an obstacle, free final time; "
                            "quadrotor: the P3 plan; a library problem by name "
                            "(ocpkit bench --list); or MODULE:ATTR naming an OCP, a "
                            "Trajectory, a Problem or a zero-argument callable returning one")
    solve.add_argument("--alpha", type=float, default=None,
                       help="unicycle only: P1's weight on time, > 0 (default 1)")
    solve.add_argument("--N", type=int, default=50, help="intervals (default 50)")
    from .ocp.transcriptions.registry import TRANSCRIPTIONS

    solve.add_argument("--method", choices=list(TRANSCRIPTIONS), default="ms",
                       help=", ".join(f"{k}: {m.description or m.cls.__name__}"
                                      for k, m in TRANSCRIPTIONS.items()) + " (default ms)")
    solve.add_argument("--integrator", choices=["euler", "rk4", "cvodes"], default=None,
                       help="ms and ss only (default rk4)")
    solve.add_argument("--degree", type=int, default=None,
                       help="dc only: collocation degree, 1 to 9 (default 3)")
    solve.add_argument("--scheme", choices=["radau", "legendre"], default=None,
                       help="dc only: collocation points (default radau)")
    from .ocp.solvers.registry import SOLVERS

    solve.add_argument("--solver", default="auto",
                       help=f"auto, {', '.join(SOLVERS)} (default auto: picked for the "
                            "problem, IPOPT again if it fails)")
    solve.add_argument("--side", choices=["right", "left"], default=None,
                       help="unicycle only: pass the obstacle right (south-east) or left "
                            "(default right)")
    solve.add_argument("--refine", type=float, default=None, metavar="TOL",
                       help="refine the mesh to this error tolerance (one OCP; default: no "
                            "refinement)")
    solve.add_argument("--plot", default=None, metavar="FILE",
                       help="save a figure of the solution (states, controls, bounds; the "
                            "re-simulation overlaid) to FILE (default: no figure)")
    solve.add_argument("--no-resim", action="store_true", help="skip the CVODES re-simulation")
    solve.add_argument("--json", action="store_true", help="print one JSON object")
    from ._cli_multistart import add_multistart_arguments

    add_multistart_arguments(solve)

    from .bench.cli import add_bench_arguments

    bench = sub.add_parser("bench", help="benchmark transcription choices on the problem library")
    add_bench_arguments(bench)
    return p


def _version_line(version: str) -> str:
    """``ocpkit 0.1.0 (casadi 3.8.2, Python 3.11.2)``: what a bug report needs."""
    import platform
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as dist_version

    try:
        casadi = dist_version("casadi")
    except PackageNotFoundError:
        casadi = "not installed"
    return f"ocpkit {version} (casadi {casadi}, Python {platform.python_version()})"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ocpkit`` console script."""
    args = build_parser().parse_args(argv)
    if args.command == "demo":
        return run_demo(args.out)
    if args.command == "solve":
        return run_solve(args)
    from .bench.cli import run_bench

    return run_bench(args)


if __name__ == "__main__":
    sys.exit(main())
