"""fatrop with NaN or inf reached mid-solve: how each case ends, and how long it takes.

    python benchmarks/fatrop_nan_cases.py

Each case starts finite; the iterates reach a region where the dynamics (or only their
derivatives) are NaN or inf. Every case must end within 10 s with a named failure: most in
fatrop's own line search (Invalid_Number_Detected), the ones with an infinite derivative at
finite values (and NaN constraint values fatrop evaluates without end) by the watchdog
(Watchdog_Timeout, after 8 s). Each NLP here is one `nan_hazard` flags (the reason is
printed), so each runs under the watchdog.
"""

from __future__ import annotations

import time

import casadi as ca

from ocpkit.dynamics import Model
from ocpkit.ocp import OCP, DirectCollocation, MultipleShooting

SQRT = lambda x, u: u["force"] + 0.1 * ca.sqrt(1.5 - x["pos"] ** 2)  # noqa: E731
POW = lambda x, u: u["force"] + 0.1 * (1.3 - x["pos"]) ** 0.5  # noqa: E731
ACOS = lambda x, u: u["force"] + ca.acos(x["pos"] - 0.2)  # noqa: E731
LOG = lambda x, u: u["force"] + 0.1 * ca.log(1.3 - x["pos"])  # noqa: E731

CASES = [
    ("ms-euler sqrt(1.5 - pos^2), N=10", SQRT, lambda: MultipleShooting(N=10)),
    ("ms-euler sqrt(1.5 - pos^2), N=20", SQRT, lambda: MultipleShooting(N=20)),
    ("ms-euler (1.3 - pos)^0.5", POW, lambda: MultipleShooting(N=10)),
    ("ms-euler acos(pos - 0.2)", ACOS, lambda: MultipleShooting(N=10)),
    ("ms-rk4 sqrt(1.5 - pos^2)", SQRT, lambda: MultipleShooting(N=10, integrator="rk4")),
    ("ms-rk4 (1.3 - pos)^0.5 (inf derivative)", POW,
     lambda: MultipleShooting(N=10, integrator="rk4")),
    ("ms-rk4 acos(pos - 0.2)", ACOS, lambda: MultipleShooting(N=10, integrator="rk4")),
    ("collocation sqrt(1.5 - pos^2)", SQRT, lambda: DirectCollocation(N=10)),
    ("collocation (1.3 - pos)^0.5 (inf derivative)", POW,
     lambda: DirectCollocation(N=10)),
    ("collocation acos(pos - 0.2)", ACOS, lambda: DirectCollocation(N=10)),
    ("ms-rk4 log(1.3 - pos) (NaN values: spins too)", LOG,
     lambda: MultipleShooting(N=10, integrator="rk4")),
    ("collocation log(1.3 - pos)", LOG, lambda: DirectCollocation(N=10)),
]


def main() -> None:
    for name, acc, transcription in CASES:
        m = Model(["pos", "vel"], ["force"],
                  ode=lambda x, u, p, acc=acc: ca.vertcat(x["vel"], acc(x, u)))
        o = OCP(m, 2.0)
        o.initial_state([0, 0])
        o.final_state([0.5, 0])
        o.minimize(running=lambda x, u: 0.01 * u["force"] ** 2 - 100 * x["pos"])
        tr = transcription()
        nlp = o.build(tr, solver="fatrop")
        t0 = time.perf_counter()
        sol = o.solve(tr, solver="fatrop")
        seconds = time.perf_counter() - t0
        print(f"{name:48s} {seconds:6.2f} s  success={sol.success!s:5s}  {sol.status:24s} "
              f"(watched: {nlp.watchdog_reason()})")


if __name__ == "__main__":
    main()
