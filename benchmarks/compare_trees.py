"""Build and solve times of two ocpkit trees, measured alternately in one run.

Runs ``build_solve.py --json`` with ``PYTHONPATH`` set to each tree in turn, ``--rounds``
times, and prints, per case, the median build and solve times of each tree over the rounds
and their ratio (B / A). Alternating rounds spread a shared machine's load over both trees.

Run: ``python benchmarks/compare_trees.py TREE_A TREE_B [--rounds K] [--repeats R]``; a tree
is a checkout's root (``git worktree add /tmp/base <commit>`` makes one of an older commit).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def run_once(tree: Path, repeats: int) -> dict:
    """One ``build_solve.py --json`` run importing ocpkit from `tree`."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, str(HERE / "build_solve.py"), "--json",
                          "--repeats", str(repeats)], env=env, capture_output=True, text=True,
                         check=True, cwd=HERE)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("tree_a", type=Path)
    parser.add_argument("tree_b", type=Path)
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    runs: dict[str, list[dict]] = {"a": [], "b": []}
    for k in range(args.rounds):
        order = ("a", "b") if k % 2 == 0 else ("b", "a")
        for side in order:
            runs[side].append(run_once(args.tree_a if side == "a" else args.tree_b, args.repeats))
    print(f"A = {args.tree_a}, B = {args.tree_b}; medians over {args.rounds} alternating rounds "
          f"of {args.repeats} repeats")
    print(f"{'case':20s} {'build A ms':>11s} {'build B ms':>11s} {'B/A':>6s}   "
          f"{'solve A ms':>11s} {'solve B ms':>11s} {'B/A':>6s}")
    for case in runs["a"][0]:
        med = {s: {q: statistics.median(r[case][q] for r in runs[s]) for q in ("build_s",
                                                                               "solve_s")}
               for s in runs}
        costs = {s: runs[s][-1][case]["cost"] for s in runs}
        same = "" if abs(costs["a"] - costs["b"]) < 1e-9 * max(1.0, abs(costs["a"])) else \
            f"  costs differ: {costs['a']:.9f} / {costs['b']:.9f}"
        print(f"{case:20s} {1e3 * med['a']['build_s']:11.2f} {1e3 * med['b']['build_s']:11.2f} "
              f"{med['b']['build_s'] / med['a']['build_s']:6.3f}   "
              f"{1e3 * med['a']['solve_s']:11.2f} {1e3 * med['b']['solve_s']:11.2f} "
              f"{med['b']['solve_s'] / med['a']['solve_s']:6.3f}{same}")


if __name__ == "__main__":
    main()
