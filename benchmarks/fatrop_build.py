"""Where fatrop's build time grows faster than N: ocpkit's assembly against CasADi's plugin.

For P1 (alpha = 1, MultipleShooting Euler, stage-wise layout as ocpkit builds it for
fatrop) and N = 200 ... 1600, it times the parts of `OCP.build` separately:

- ``assemble``: ocpkit's transcription into SX (variables, constraints, stage order);
- ``derivatives``: the constraint Jacobian and Lagrangian Hessian in SX (what any solver
  needs, computed by CasADi's AD);
- ``nlpsol fatrop`` / ``nlpsol ipopt``: one ``casadi.nlpsol`` call on the same problem
  (``OCP.build`` makes two for each: the solver and its warm-start instance).

Medians of ``--repeats`` runs; the growth exponent is the log-log slope over all N.
Profiling ``nlpsol fatrop`` at N = 1600 with ``perf record --call-graph dwarf`` puts 77 %
of it in ``casadi::FatropInterface::blocksparsity`` (``Matrix<double>::set`` and
``Sparsity::triplet`` on the full-size Jacobian once per stage block: quadratic in N),
inside CasADi's fatrop plugin, not in ocpkit.

Run: ``python benchmarks/fatrop_build.py [--N 200 400 800 1600] [--repeats 2] [--json]``.
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402

from ocpkit.bench.reference import p1_ocp  # noqa: E402
from ocpkit.ocp import MultipleShooting  # noqa: E402
from ocpkit.ocp.nlp.builder import NLPBuilder  # noqa: E402


def problem(N: int) -> tuple[dict, list[bool], float]:
    """P1's stage-wise NLP as ocpkit lays it out for fatrop: (problem dict, equality flags,
    assembly time [s]).
    """
    t0 = time.perf_counter()
    ocp = p1_ocp(1.0)
    spec = ocp._spec()
    b = NLPBuilder(spec.p)
    MultipleShooting(N=N, integrator="euler").transcribe(spec, b, stagewise=True)
    order = sorted(range(len(b.vars)), key=lambda i: (b.vars[i].stage, b.vars[i].prio, i))
    corder = sorted(range(len(b.cons)), key=lambda i: (b.cons[i].stage, b.cons[i].prio, i))
    w = ca.vertcat(*[b.vars[i].sym for i in order])
    g = ca.vertcat(*[b.cons[i].expr for i in corder])
    eq = [bool(e) for e in np.concatenate([b.cons[i].equality for i in corder])]
    return {"x": w, "f": b.f, "g": g, "p": b.p}, eq, time.perf_counter() - t0


def measure(N: int) -> dict[str, float]:
    prob, eq, assemble = problem(N)
    t0 = time.perf_counter()
    lam = ca.SX.sym("lam", prob["g"].numel())
    ca.jacobian(prob["g"], prob["x"])
    ca.hessian(prob["f"] + ca.dot(lam, prob["g"]), prob["x"])
    derivatives = time.perf_counter() - t0
    t0 = time.perf_counter()
    ca.nlpsol("f", "fatrop", prob, {"print_time": False, "structure_detection": "auto",
                                    "equality": eq, "fatrop": {"print_level": 0}})
    fatrop = time.perf_counter() - t0
    t0 = time.perf_counter()
    ca.nlpsol("i", "ipopt", prob, {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}})
    ipopt = time.perf_counter() - t0
    return {"assemble": assemble, "derivatives": derivatives, "nlpsol fatrop": fatrop,
            "nlpsol ipopt": ipopt}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--N", type=int, nargs="+", default=[200, 400, 800, 1600])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    for plugin in ("fatrop", "ipopt"):  # load the plugins before the first measurement
        ca.nlpsol_options(plugin)
    rows = {}
    for N in args.N:
        runs = [measure(N) for _ in range(args.repeats)]
        rows[N] = {k: T.median([r[k] for r in runs]) for k in runs[0]}
    parts = list(next(iter(rows.values())))
    slopes = {k: T.loglog_slope(list(rows), [rows[N][k] for N in rows]) for k in parts}
    if args.json:
        print(json.dumps({"rows": {str(N): r for N, r in rows.items()}, "exponents": slopes}))
        return
    print(f"P1 MultipleShooting(Euler), stage-wise layout; medians of {args.repeats}; "
          f"{T.blas_report()}")
    print(T.format_table(["N"] + parts,
                         [[N] + [T.fmt_time(rows[N][k]) for k in parts] for N in rows]
                         + [["exponent"] + [f"{slopes[k]:.2f}" for k in parts]]))


if __name__ == "__main__":
    main()
