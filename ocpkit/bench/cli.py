"""The ``ocpkit bench`` command: arguments and the function that runs them.

`add_bench_arguments` adds the options to an ``argparse`` parser (the ``bench`` subparser
of ``ocpkit``); `run_bench` runs the study they describe, writes the report and prints the
table (or one JSON object with ``--json``). ``--list`` prints the problems and methods.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..errors import StoreError
from ..ocp.solvers.registry import SOLVERS
from ..ocp.transcriptions.registry import transcriptions
from .problems import Problem, problems
from .specs import METHODS, grid, method_label
from .study import Study

__all__ = ["add_bench_arguments", "run_bench", "default_methods", "DEFAULT_MESHES"]

DEFAULT_MESHES = (20, 50, 100)
_DEFAULT_METHODS = ("ms-euler", "ms-rk4", "ss-rk4", "dc-radau3")


def default_methods() -> list[str]:
    """The default method labels whose transcription this ocpkit has (all of them: the
    transcription registry holds every method a label names).
    """
    return [m for m in _DEFAULT_METHODS if m.split("-")[0] in METHODS]


def _grammar(sep: str) -> str:
    """The label grammar of every registered transcription, joined by `sep`."""
    return sep.join(name + m.grammar for name, m in transcriptions().items())


def _default_out() -> Path:
    return Path(os.environ.get("OCPKIT_OUT", "out")) / "bench"


def add_bench_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``ocpkit bench`` options to `parser` and return it."""
    parser.add_argument("--problem", nargs="+", metavar="P", help=(
        "problems by name, or MODULE:ATTR for a user Problem (or a list of them); "
        "default: all built-ins"))
    parser.add_argument("--method", nargs="+", metavar="M", help=(
        f"method labels: {_grammar(', ')}; "
        f"default: {' '.join(_DEFAULT_METHODS)} (those this ocpkit has)"))
    parser.add_argument("--N", nargs="+", type=int, metavar="N", dest="N",
                        help="mesh sizes (intervals); "
                             f"default: {' '.join(map(str, DEFAULT_MESHES))}")
    parser.add_argument("--solver", nargs="+", metavar="S",
                        help=f"solvers: {', '.join(SOLVERS)}; default: ipopt")
    parser.add_argument("--repeats", type=int, default=3, metavar="R",
                        help="solves per case (default 3)")
    parser.add_argument("--jobs", type=int, default=None, metavar="J",
                        help="cases at once on local processes (default: min(2, CPU count))")
    parser.add_argument("--scheduler", metavar="ADDR",
                        help="Dask scheduler address (tcp://host:8786); needs ocpkit[dask]")
    parser.add_argument("--timeout", type=float, default=120.0, metavar="S",
                        help="time limit per case in seconds (default 120)")
    parser.add_argument("--out", type=Path, default=None, metavar="DIR",
                        help="output folder (default: $OCPKIT_OUT/bench or out/bench); "
                             "results.jsonl there is resumed")
    parser.add_argument("--retry-failed", action="store_true",
                        help="re-run cases recorded as timeout, crashed or error")
    parser.add_argument("--no-figures", action="store_true", help="write the tables only")
    parser.add_argument("--list", action="store_true",
                        help="list problems, methods and solvers, then exit")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object instead of tables")
    parser.add_argument("--refine", type=float, default=None, metavar="TOL", help=(
        "refine each case's mesh to relative state error TOL (N is the first mesh; the "
        "table's final N the last)"))
    parser.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    return parser


def load_attribute(item: str, option: str) -> Any:
    """The object ``MODULE:ATTR`` names (``pkg.mod:name``; the module imported as Python
    imports it, from the working directory too).

    Parameters
    ----------
    item : str
        ``MODULE:ATTR``.
    option : str
        The command-line option it came from, for messages (``--problem``).

    Raises
    ------
    ValueError
        `item` is not ``MODULE:ATTR``, its module cannot be imported, or it has no `ATTR`.
    """
    module, _, attr = item.partition(":")
    if not module or not attr:
        raise ValueError(f"`{option} {item}` must be MODULE:ATTR (a module and a name in it)")
    if "" not in sys.path and "." not in sys.path:
        sys.path.insert(0, "")  # a module in the working directory, as `python -m` finds it
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        raise ValueError(f"`{option} {item}`: cannot import module {module!r} ({exc})") from None
    except Exception as exc:  # noqa: BLE001 - the user's module: say what it raised
        raise ValueError(f"`{option} {item}`: importing module {module!r} raised "
                         f"{type(exc).__name__}: {exc}") from None
    try:
        return getattr(mod, attr)
    except AttributeError:
        raise ValueError(
            f"`{option} {item}`: module {module!r} has no attribute {attr!r}") from None


def _load_problems(items: Sequence[str] | None) -> list[str | Problem] | None:
    if items is None:
        return None
    out: list[str | Problem] = []
    for item in items:
        if ":" not in item:
            out.append(item)
            continue
        obj = load_attribute(item, "--problem")
        if isinstance(obj, Problem):
            found = [obj]
        elif isinstance(obj, (list, tuple)):
            found = list(obj)
        else:
            raise TypeError(f"`--problem {item}` must name a Problem or a list of them, got "
                            f"a {type(obj).__name__}")
        for p in found:
            if not isinstance(p, Problem):
                raise TypeError(
                    f"`--problem {item}` must name a Problem or a list of them, got {p!r}")
        out.extend(found)
    return out


def _ref_label(items: Any) -> str:
    if not items:
        return "continuous"
    spec = dict(items)
    return f"{method_label(spec)} N={spec['N']}" if "method" in spec and "N" in spec else str(spec)


def _listing() -> dict[str, Any]:
    return {
        "problems": [
            {
                "name": p.name,
                "description": p.description,
                "features": list(p.features),
                "references": [
                    {"objective": r.objective, "tf": r.tf, "label": r.label, "source": r.source,
                     "transcription": _ref_label(r.transcription)}
                    for r in p.references
                ],
            }
            for p in problems().values()
        ],
        "methods": {
            m: {"class": cls, "available": True, "defaults": dict(d)}
            for m, (cls, d) in METHODS.items()
        },
        "method_labels": _grammar(" "),
        "default_methods": default_methods(),
        "solvers": {name: s.available() for name, s in SOLVERS.items()},
    }


def _print_listing(info: dict[str, Any]) -> None:
    print("Problems:")
    for p in info["problems"]:
        refs = "; ".join(
            f"J*={r['objective']:.10g}" + (f" tf*={r['tf']:.10g}" if r["tf"] is not None else "")
            + (f" ({r['label']})" if r["label"] else "")
            + f" [{r['transcription']}]"
            for r in p["references"]
        )
        print(f"  {p['name']:16s} {p['description']}")
        print(f"  {'':16s} features: {', '.join(p['features'])}")
        print(f"  {'':16s} reference: {refs or 'none'}")
    print("Methods (labels: " + info["method_labels"] + "):")
    for m, d in info["methods"].items():
        state = "available" if d["available"] else "not in this ocpkit"
        print(f"  {m}  {d['class']:18s} defaults {d['defaults']}  ({state})")
    print("Default methods: " + " ".join(info["default_methods"]))
    print("Solvers: " + ", ".join(f"{s} ({'yes' if ok else 'plugin missing'})" for s,
                                  ok in info["solvers"].items()))


def _with_refine(specs: list[dict[str, Any]], tol: float | None) -> list[dict[str, Any]]:
    """`specs` with the ``--refine`` tolerance (part of each case's key and label)."""
    if tol is None:
        return specs
    if not tol > 0 or tol == float("inf"):
        raise ValueError(f"`--refine` must be a tolerance > 0, got {tol}")
    return [{**s, "refine": tol} for s in specs]


def run_bench(args: argparse.Namespace) -> int:
    """Run the study that `args` (from `add_bench_arguments`) describes; return the exit code.

    Failed cases are results, not errors: the exit code is 0 when the study ran and at
    least one case was solved, 1 when every case failed, 2 for bad arguments (checked
    before the study starts: every method's transcription is built and every solver
    looked up first).
    """
    from .report import markdown_table, write_report

    if args.list:
        info = _listing()
        if args.json:
            print(json.dumps(info, indent=1))
        else:
            _print_listing(info)
        return 0
    from .._cli_checks import check_bench_cases, check_out_folder, check_scheduler

    try:
        jobs = args.jobs if args.jobs is not None else max(1, min(2, os.cpu_count() or 1))
        specs = _with_refine(grid(args.method or default_methods(), args.N or DEFAULT_MESHES),
                             args.refine)
        solvers = args.solver or ["ipopt"]
        check_bench_cases(specs, solvers)
        study = Study(
            _load_problems(args.problem),
            specs,
            solvers,
            repeats=args.repeats,
            timeout=args.timeout,
        )
        if jobs < 1:
            raise ValueError(f"`--jobs` must be >= 1, got {jobs}")
        out = args.out if args.out is not None else _default_out()
        check_out_folder(out)
        if args.scheduler is not None:
            check_scheduler(args.scheduler)
    except (ValueError, TypeError, ImportError, AttributeError) as exc:
        print(f"ocpkit bench: error: {exc}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    try:
        records = study.run(
            out, jobs=jobs, scheduler=args.scheduler, retry_failed=args.retry_failed,
            progress=None if args.quiet or args.json else sys.stderr,
        )
    except ImportError as exc:
        print(f"ocpkit bench: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"ocpkit bench: interrupted; the finished cases are kept in "
              f"{study_results_path(out)} (run the same command again to resume)",
              file=sys.stderr)
        return 130
    except StoreError as exc:  # a read-only folder, a full disk: the line names the folder
        print(f"ocpkit bench: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"ocpkit bench: error: cannot write the results in {out}: "
              f"{exc.strerror or exc} (the finished cases are kept; free space or fix the "
              "folder's permissions, then run again to resume)", file=sys.stderr)
        return 1
    elapsed = time.perf_counter() - t0
    paths = write_report(records, out, figures=not args.no_figures)
    solved = sum(bool(r.get("success")) for r in records)
    if args.json:
        print(json.dumps({
            "cases": len(records), "solved": solved, "elapsed": elapsed,
            "results": str(study_results_path(out)),
            "report": {k: str(v) for k, v in paths.items()},
            "records": records,
        }))
    else:
        print(markdown_table(records), end="")
        _print_failures(records)
        print(f"\n{solved}/{len(records)} cases solved in {elapsed:.1f} s; "
              f"report: {paths['markdown']}, results: {study_results_path(out)}")
    if records and not solved:
        print(f"ocpkit bench: every case failed ({len(records)} of {len(records)})",
              file=sys.stderr)
        return 1
    return 0


def _print_failures(records: Sequence[dict[str, Any]], limit: int = 10) -> None:
    """Say why cases failed: one line per distinct reason, the first `limit` of them."""
    reasons: dict[str, int] = {}
    for r in records:
        if not r.get("success"):
            why = str(r.get("reason") or r.get("solver_status") or r.get("status"))
            reasons[why] = reasons.get(why, 0) + 1
    if reasons:
        print("\nFailed cases, by reason:")
        for why, count in list(reasons.items())[:limit]:
            print(f"  {count} x {why.splitlines()[0][:160]}")


def study_results_path(out: str | Path) -> Path:
    """Where a study with output folder `out` keeps its JSON lines."""
    from .store import ResultStore

    return ResultStore(out).path
