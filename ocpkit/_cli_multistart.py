"""``ocpkit solve PROBLEM --starts K [--scheduler ADDR]``: a multi-start search of a problem,
its distinct optima printed as a table (or one JSON object).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

__all__ = ["add_multistart_arguments", "run_multistart"]


def add_multistart_arguments(parser: argparse.ArgumentParser) -> None:
    """The multi-start options of ``ocpkit solve``."""
    parser.add_argument("--starts", type=int, default=None, metavar="K",
                        help="multi-start search from K starts (the default guess, routings "
                             "around obstacles, random ones); prints the distinct optima "
                             "(default: one solve)")
    parser.add_argument("--scheduler", default=None, metavar="ADDR",
                        help="with --starts: run on this Dask scheduler, tcp://host:8786 "
                             "(default: local processes)")
    parser.add_argument("--seed", type=int, default=0,
                        help="with --starts: the starts' seed (default 0)")
    parser.add_argument("--workers", type=int, default=None,
                        help="with --starts: local worker processes (default: one per core)")
    parser.add_argument("--start-timeout", type=float, default=60.0, metavar="S",
                        help="with --starts: seconds one start may run before its worker is "
                             "killed and the start counted as failed (default 60)")


def _optimum_dict(k: int, o: Any) -> dict[str, Any]:
    return {"rank": k, "cost": o.cost, "tf": o.tf, "count": o.count, "starts": list(o.starts)}


def run_multistart(args: argparse.Namespace, ocp: Any, transcription: Any) -> int:
    """Search `ocp` from ``args.starts`` starts; print the table, or JSON with ``args.json``.

    Returns
    -------
    int
        0 when some start converged, 1 when none did, 2 on bad arguments.
    """
    from .errors import OCPDefinitionError, OptionError
    from .ocp import multistart

    if args.starts is None or args.starts < 1:
        given = "not given" if args.starts is None else args.starts
        print(f"ocpkit solve: `--starts` must be an integer >= 1 (with `--scheduler`), got {given}",
              file=sys.stderr)
        return 2
    try:
        ms = multistart(ocp, transcription, args.starts, seed=args.seed, solver=args.solver,
                        scheduler=args.scheduler, workers=args.workers, progress=not args.json,
                        start_timeout=args.start_timeout)
    except (OCPDefinitionError, OptionError, ValueError, TypeError) as exc:
        print(f"ocpkit solve: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps({
            "problem": args.problem, "starts": ms.n, "seed": args.seed, "where": ms.where,
            "optima": [_optimum_dict(k, o) for k, o in enumerate(ms.optima)],
            "failures": [{"start": f.start, "kind": f.kind,
                          "reason": f.reason} for f in ms.failures],
            "best": None if ms.best is None else ms.best.summary(),
        }, default=float))
    else:
        print(f"{args.problem}: {ms.table()}")
    return 0 if ms.best is not None else 1
