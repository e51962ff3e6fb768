"""Memory of a long MPC run: resident memory after every block of re-plans, with the records
kept in a bounded window (`MPC(stats_window=...)`, default 10,000) against an unbounded one.

    python benchmarks/mpc_memory.py [replans] [window]

A one-state integrator with N = 2 real-time SQP steps (qrqp), so that a re-plan costs well
under a millisecond and 100,000 of them fit in a short run; each call is a re-plan (the time
advances by the sampling time).
"""

from __future__ import annotations

import sys
import time

import casadi as ca
import numpy as np

from ocpkit.controllers import MPC
from ocpkit.dynamics import Model
from ocpkit.ocp import OCP, MultipleShooting


def rss_mib() -> float:
    """The resident memory of this process now [MiB] (Linux: /proc/self/statm)."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    import resource
    return pages * resource.getpagesize() / 2 ** 20


def run(replans: int, window: int | None) -> list[tuple[int, float]]:
    m = Model(["x"], ["u"], ode=lambda x, u, p: ca.vertcat(u["u"]))
    o = OCP(m, 0.2)
    o.minimize(running=lambda x, u: x["x"] ** 2 + u["u"] ** 2)
    mpc = MPC(o, MultipleShooting(N=2), solver="sqpmethod", solver_options={"qpsol": "qrqp"},
              real_time=True, stats_window=window)
    dt = mpc.sampling_time
    x = np.array([1.0])
    marks = []
    block = max(replans // 10, 1)
    t0 = time.perf_counter()
    for k in range(replans):
        u = mpc(k * dt, x)
        x = x + dt * u
        if x[0] ** 2 < 1e-6:
            x = np.array([1.0])
        if (k + 1) % block == 0:
            marks.append((k + 1, rss_mib()))
    per = (time.perf_counter() - t0) / replans
    print(f"window={window}: {per * 1e6:.0f} us a re-plan, {len(mpc.stats)} records kept")
    return marks


def main(replans: int = 100_000, window: int = 10_000) -> None:
    for w in (window, None):
        marks = run(replans, w)
        print("  re-plans  RSS [MiB]")
        for k, mib in marks:
            print(f"  {k:8d}  {mib:8.1f}")
        print(f"  growth from {marks[1][0]} to {marks[-1][0]} re-plans: "
              f"{marks[-1][1] - marks[1][1]:+.1f} MiB")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
