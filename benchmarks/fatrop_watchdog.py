"""Cost of the fatrop watchdog (a forked solve): median solve time of one OCP with fatrop as
shipped (`NLP.watchdog_reason` decides: this NLP is clear, so no fork), with the watchdog
forced (a fork per solve: every fatrop solve before `ocpkit.ocp.solvers.hazard`), and with
the plain in-process call, in the same run. The problem is padded with ballast (a large
Python heap) on request, since the fork's cost grows with the process.

    python benchmarks/fatrop_watchdog.py [N] [repeats] [ballast_MiB]
"""

from __future__ import annotations

import statistics
import sys
import time

import casadi as ca

from ocpkit.dynamics import Model
from ocpkit.ocp import OCP, MultipleShooting
from ocpkit.ocp.nlp import built


def main(N: int = 50, repeats: int = 15, ballast_mib: int = 0) -> None:
    ballast = [bytearray(1 << 20) for _ in range(ballast_mib)]  # noqa: F841 - kept alive
    m = Model(["pos", "vel"], ["force"], ode=lambda x, u, p: ca.vertcat(x["vel"], u["force"]))
    o = OCP(m, 2.0)
    o.initial_state([0, 0])
    o.final_state([1, 0])
    o.minimize(running=lambda x, u: u["force"] ** 2)
    tr = MultipleShooting(N=N)
    nlp = o.build(tr, solver="fatrop")
    o.solve(tr, solver="fatrop")
    print(f"watchdog_reason as shipped: {nlp.watchdog_reason()!r}")
    times = {}
    hazard, needs = built.nan_hazard, built.needs_watchdog
    modes = (("as shipped", hazard, needs),
             ("watchdog forced", lambda *a: "forced", needs),
             ("in-process", hazard, lambda plugin: False))
    for label, hz, nw in modes:
        built.nan_hazard, built.needs_watchdog = hz, nw
        nlp._hazard = None  # asked again under this mode
        samples = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            sol = o.solve(tr, solver="fatrop")
            samples.append(time.perf_counter() - t0)
            assert sol.success
        times[label] = statistics.median(samples)
    built.nan_hazard, built.needs_watchdog = hazard, needs
    nlp._hazard = None
    for label, t in times.items():
        print(f"{label:>16}: {t * 1e3:7.2f} ms (median of {repeats})")
    base = times["in-process"]
    print(f"ratio to in-process: as shipped {times['as shipped'] / base:.2f}, "
          f"watchdog forced {times['watchdog forced'] / base:.2f}")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:4]))
