"""How the build grows with N: ocpkit's assembly, CasADi's plugins, and whole `OCP.build`s.

For P1 (alpha = 1) and N = 200 ... 1600 it times, in one run and interleaved by N:

- the parts, on MultipleShooting (Euler) laid out stage-wise as ocpkit builds it for fatrop:
  ``assemble`` (ocpkit's transcription into SX and the stage order), ``derivatives`` (the
  constraint Jacobian and Lagrangian Hessian in SX, what any solver needs), and one
  ``casadi.nlpsol`` call on that problem: ``nlpsol fatrop auto`` (CasADi detects the stage
  structure from the Jacobian), ``nlpsol fatrop manual`` (the structure ocpkit reads off
  its layout, `ocpkit.ocp.nlp.stages`), ``nlpsol ipopt``;
- whole builds, ``OCP.build`` from an empty cache (the solver and its warm-start instance):
  ``build <transcription> <solver>`` for MultipleShooting (Euler) and DirectCollocation
  (Radau 3) on IPOPT and fatrop, fatrop with its structure given (ocpkit's default) and
  detected (``structure_detection = "auto"``).

Medians of ``--repeats`` runs; the growth exponent is the least-squares slope of log(time)
against log(N) over all N; ``ms/interval`` is the time at the largest N divided by it.
``--quick``: N = 100, 200, 400, one repeat (a minute on a busy 2-core machine).

What it showed (CasADi 3.8.2): fatrop's plugin spends most of its build in
``casadi::FatropInterface::blocksparsity`` (``perf record --call-graph dwarf`` at N = 1600:
77 %; ``Matrix<double>::set`` on the full-size Jacobian once per stage block, quadratic in
N). The plugin runs it for a manual structure too, after taking the sizes, so giving the
structure does not change the build time; only a change in CasADi would.

Run: ``python benchmarks/fatrop_build.py [--quick] [--N 200 400 800 1600] [--repeats 2]
[--json]``.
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
from ocpkit.ocp import DirectCollocation, MultipleShooting  # noqa: E402
from ocpkit.ocp.nlp.builder import NLPBuilder  # noqa: E402
from ocpkit.ocp.nlp.stages import stage_structure  # noqa: E402

#: Whole builds: label -> (transcription factory, solver, solver options).
BUILDS = {
    "build ms ipopt": (lambda N: MultipleShooting(N=N, integrator="euler"), "ipopt", None),
    "build ms fatrop": (lambda N: MultipleShooting(N=N, integrator="euler"), "fatrop", None),
    "build ms fatrop auto": (lambda N: MultipleShooting(N=N, integrator="euler"), "fatrop",
                             {"structure_detection": "auto"}),
    "build dc ipopt": (lambda N: DirectCollocation(N=N), "ipopt", None),
    "build dc fatrop": (lambda N: DirectCollocation(N=N), "fatrop", None),
    "build dc fatrop auto": (lambda N: DirectCollocation(N=N), "fatrop",
                             {"structure_detection": "auto"}),
}


def problem(N: int) -> tuple[dict, list[bool], dict, float]:
    """P1's stage-wise NLP as ocpkit lays it out for fatrop: (problem dict, equality flags,
    the manual-structure options, assembly time [s]).
    """
    t0 = time.perf_counter()
    ocp = p1_ocp(1.0)
    spec = ocp._spec()
    b = NLPBuilder(spec.p)
    MultipleShooting(N=N, integrator="euler").transcribe(spec, b, stagewise=True)
    blocks, cblocks = b.stage_ordered()
    w = ca.vertcat(*[v.sym for v in blocks])
    g = ca.vertcat(*[c.expr for c in cblocks])
    eq = [bool(e) for e in np.concatenate([c.equality for c in cblocks])]
    structure = stage_structure(blocks, cblocks).options()
    return {"x": w, "f": b.f, "g": g, "p": b.p}, eq, structure, time.perf_counter() - t0


def whole_build(label: str, N: int) -> float:
    """Seconds of one `OCP.build` of `label`'s series at `N`, from a new OCP (empty cache)."""
    make, solver, options = BUILDS[label]
    ocp = p1_ocp(1.0)
    tr = make(N)
    t0 = time.perf_counter()
    ocp.build(tr, solver=solver, solver_options=options)
    return time.perf_counter() - t0


def measure(N: int, builds: bool = True) -> dict[str, float]:
    prob, eq, structure, assemble = problem(N)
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
    ca.nlpsol("f", "fatrop", prob, {"print_time": False, **structure,
                                    "equality": eq, "fatrop": {"print_level": 0}})
    manual = time.perf_counter() - t0
    t0 = time.perf_counter()
    ca.nlpsol("i", "ipopt", prob, {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}})
    ipopt = time.perf_counter() - t0
    out = {"assemble": assemble, "derivatives": derivatives, "nlpsol fatrop auto": fatrop,
           "nlpsol fatrop manual": manual, "nlpsol ipopt": ipopt}
    if builds:
        out.update({label: whole_build(label, N) for label in BUILDS})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--N", type=int, nargs="+", default=None,
                    help="horizons (default 200 400 800 1600; --quick: 100 200 400)")
    ap.add_argument("--repeats", type=int, default=None, help="default 2 (--quick: 1)")
    ap.add_argument("--quick", action="store_true", help="small N, one repeat")
    ap.add_argument("--parts-only", action="store_true", help="leave out the whole builds")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if args.N is None:
        args.N = [100, 200, 400] if args.quick else [200, 400, 800, 1600]
    if args.repeats is None:
        args.repeats = 1 if args.quick else 2
    if args.repeats < 1 or len(set(args.N)) < 2:
        ap.error("`--repeats` must be >= 1 and `--N` must hold at least two horizons")
    for plugin in ("fatrop", "ipopt"):  # load the plugins before the first measurement
        ca.nlpsol_options(plugin)
    rows = {}
    for N in args.N:
        runs = [measure(N, not args.parts_only) for _ in range(args.repeats)]
        rows[N] = {k: T.median([r[k] for r in runs]) for k in runs[0]}
    parts = list(next(iter(rows.values())))
    slopes = {k: T.loglog_slope(list(rows), [rows[N][k] for N in rows]) for k in parts}
    last = max(rows)
    per_interval = {k: rows[last][k] / last for k in parts}
    if args.json:
        print(json.dumps({"rows": {str(N): r for N, r in rows.items()}, "exponents": slopes,
                          "per_interval_at_largest_N": per_interval}))
        return
    print(f"P1; parts: MultipleShooting(Euler), stage-wise layout; builds: OCP.build from an "
          f"empty cache; medians of {args.repeats}; {T.blas_report()}")
    print(T.format_table(["part or build"] + [f"N = {N}" for N in rows]
                         + ["exponent", f"ms/interval at {last}"],
                         [[k] + [T.fmt_time(rows[N][k]) for N in rows]
                          + [f"{slopes[k]:.2f}", f"{per_interval[k] * 1e3:.2f}"]
                          for k in parts]))


if __name__ == "__main__":
    main()
