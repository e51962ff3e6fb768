"""Cost of the fatrop watchdog (a forked solve): median solve time of one OCP with fatrop,
with the watchdog and with the plain in-process call, in the same run.

    python benchmarks/fatrop_watchdog.py [N] [repeats]
"""

from __future__ import annotations

import statistics
import sys
import time

import casadi as ca

from ocpkit.dynamics import Model
from ocpkit.ocp import OCP, MultipleShooting
from ocpkit.ocp.nlp import built


def main(N: int = 50, repeats: int = 15) -> None:
    m = Model(["pos", "vel"], ["force"], ode=lambda x, u, p: ca.vertcat(x["vel"], u["force"]))
    o = OCP(m, 2.0)
    o.initial_state([0, 0])
    o.final_state([1, 0])
    o.minimize(running=lambda x, u: u["force"] ** 2)
    tr = MultipleShooting(N=N)
    o.solve(tr, solver="fatrop")
    times = {}
    original = built.needs_watchdog
    for label, watched in (("watchdog", original), ("in-process", lambda plugin: False)):
        built.needs_watchdog = watched
        samples = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            sol = o.solve(tr, solver="fatrop")
            samples.append(time.perf_counter() - t0)
            assert sol.success
        times[label] = statistics.median(samples)
    built.needs_watchdog = original
    for label, t in times.items():
        print(f"{label:>11}: {t * 1e3:7.2f} ms (median of {repeats})")
    print(f"ratio watchdog / in-process: {times['watchdog'] / times['in-process']:.2f}")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
