"""P3 MPC in the homework's wind: per-step times of ocpkit's MPC against Opti, rockit, do-mpc.

The closed loop of `examples/06_quadrotor_mpc.py`: the planar quadrotor regulated to
(10, 7) around the obstacle, N = 20 RK4 steps of 0.1 s, a re-plan every 0.1 s for 10 s
(100 steps), the plant integrated by RK4 at dt = 0.01 s in the homework's wind, every
controller fed the plant state and the wind measured where the vehicle is
(`ocpkit.bench.mpc_reference`; the wind a parameter of each tool's problem). Each approach
runs the whole loop `--repeats` times; a step's time is the wall time from the measured
state to the returned control (ocpkit's: setting the wind parameters included); reported
per approach: the median, 95th percentile and max of all steps (the first, cold step
included, also shown alone), failed steps, final error and closest approach. Ratios are
medians against the plain `casadi.Opti` loop of the same run, which always runs; rockit
and do-mpc (``pip install rockit-meco do-mpc``, the ``bench`` extra) are skipped with a
message when missing.

Targets (issue 15): median <= 0.5 ms on the fastest ocpkit path and <= 1.5 ms on IPOPT,
95th percentile <= 3x the median, >= 5x the Opti loop and rockit, >= 10x do-mpc; final
error below GS-LQR's 0.875 with the 3 m margin kept, no failed step.

Run: ``python benchmarks/mpc.py [--repeats R] [--only NAME ...] [--json] [--plot PATH]``
(figure by default in ``out/benchmarks/mpc_step_times.png``).
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)  # before numpy loads OpenBLAS (kept if the user set the variables)

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from ocpkit.bench.mpc_reference import P3_GOAL, p3_mpc, run_p3_mpc  # noqa: E402
from ocpkit.bench.reference import P3_OBSTACLE  # noqa: E402
from ocpkit.dynamics import WindField  # noqa: E402

SAMPLE = 0.1
REPO = Path(__file__).resolve().parent.parent
WIND = WindField.homework()


class Sampled:
    """A stateful controller: calls `policy.step(x, wind)` every `SAMPLE` s, holds between."""

    vectorized = False

    def __init__(self, policy) -> None:
        self.policy = policy
        self.reset_count = 0
        self.reset()

    def reset(self) -> None:
        self.policy.reset()
        self.times, self.failed = [], []
        self._next, self._u = 0.0, None
        self.reset_count += 1

    def __call__(self, t, x):
        if self._u is None or t >= self._next - 1e-9:
            w = np.asarray(WIND.wind(x[0], x[2]), dtype=float).reshape(-1)
            t0 = time.perf_counter()
            u, ok = self.policy.step(t, x, w)
            self.times.append(time.perf_counter() - t0)
            if not ok:
                self.failed.append(round(t, 6))
            self._u, self._next = np.clip(u, 0.0, None), t + SAMPLE
        return self._u


class OcpkitPolicy:
    """ocpkit's MPC, its wind parameters set before each call (timed with the call)."""

    def __init__(self, name, solver, options=None, **kwargs) -> None:
        self.name = name
        self.mpc = p3_mpc(solver, options, wind=WIND, **kwargs).mpc

    def reset(self) -> None:
        self.mpc.reset()

    def step(self, t, x, w):
        n = len(self.mpc.failures)
        self.mpc.set_parameter("wx", w[0])
        self.mpc.set_parameter("wy", w[1])
        u = self.mpc(t, x)
        return u, len(self.mpc.failures) == n


class PeerPolicy:
    def __init__(self, peer) -> None:
        self.peer, self.name = peer, peer.name

    def reset(self) -> None:
        self.peer.reset()

    def step(self, t, x, w):
        return self.peer.step(x, w)


def _policies(only):
    import _mpc_peers as peers

    ocpkit = [
        ("ocpkit MPC, defaults (solver='auto')", lambda: OcpkitPolicy(
            "ocpkit MPC, defaults (solver='auto')", "auto")),
        ("ocpkit MPC + IPOPT", lambda: OcpkitPolicy("ocpkit MPC + IPOPT", "ipopt")),
        ("ocpkit MPC + IPOPT, shifted primal only", lambda: OcpkitPolicy(
            "ocpkit MPC + IPOPT, shifted primal only", "ipopt", warm_start="primal")),
        ("ocpkit MPC + IPOPT, jit", lambda: OcpkitPolicy("ocpkit MPC + IPOPT, jit", "ipopt",
                                                         jit=True)),
        ("ocpkit MPC + fatrop", lambda: OcpkitPolicy("ocpkit MPC + fatrop", "fatrop")),
        ("ocpkit MPC + fatrop, jit", lambda: OcpkitPolicy("ocpkit MPC + fatrop, jit", "fatrop",
                                                          jit=True)),
        ("ocpkit MPC + SQP-RTI (qrqp)", lambda: OcpkitPolicy(
            "ocpkit MPC + SQP-RTI (qrqp)", "sqpmethod", {"qpsol": "qrqp"}, real_time=True,
            cold_solver="ipopt")),
        ("ocpkit MPC + SQP-RTI (qrqp), jit", lambda: OcpkitPolicy(
            "ocpkit MPC + SQP-RTI (qrqp), jit", "sqpmethod", {"qpsol": "qrqp"},
            real_time=True, cold_solver="ipopt", jit=True)),
        ("ocpkit MPC + sqp_hpipm", lambda: OcpkitPolicy("ocpkit MPC + sqp_hpipm",
                                                        "sqp_hpipm")),
        ("ocpkit MPC + sqp_hpipm, exact Hessian", lambda: OcpkitPolicy(
            "ocpkit MPC + sqp_hpipm, exact Hessian", "sqp_hpipm", {"convexify_strategy": "none"})),
        ("ocpkit MPC + SQP-RTI (hpipm)", lambda: OcpkitPolicy(
            "ocpkit MPC + SQP-RTI (hpipm)", "sqp_hpipm", real_time=True, cold_solver="fatrop")),
        ("ocpkit MPC + SQP-RTI (hpipm), jit", lambda: OcpkitPolicy(
            "ocpkit MPC + SQP-RTI (hpipm), jit", "sqp_hpipm", real_time=True,
            cold_solver="fatrop", jit=True)),
    ]
    others = [(c.name, (lambda c=c: PeerPolicy(c())))
              for c in (peers.OptiLoop, peers.RockitLoop, peers.DoMPCLoop)]
    return [(n, f) for n, f in ocpkit + others if not only or any(o in n for o in only)]


def measure(make, repeats: int) -> dict:
    policy = make()
    ctrl = Sampled(policy)
    times, failed, sim = [], [], None
    for _ in range(repeats):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sim = run_p3_mpc(ctrl, steps=1000, dt=0.01, wind=WIND)  # calls ctrl.reset()
        times.append(np.array(ctrl.times))
        failed.append(len(ctrl.failed))
    # jit="auto" (the defaults' row): a background compile started in these loops is waited
    # for, so that it never runs beside the next approach (`benchmarks/mpc_auto.py` times the
    # steps after its switch)
    job = getattr(getattr(getattr(policy, "mpc", None), "nlp", None), "compiling", None)
    if getattr(job, "job", None) is not None:
        job.job.wait(900.0)
    allt = np.concatenate([t[1:] for t in times])  # warm steps of every repeat
    first = np.array([t[0] for t in times])
    steps = np.concatenate(times)
    dist = sim.distance_to(P3_OBSTACLE[:2])
    return {
        "name": policy.name, "steps": int(times[0].size), "repeats": repeats,
        "median_ms": 1e3 * float(np.median(steps)), "p95_ms": 1e3 * float(np.percentile(steps, 95)),
        "max_ms": 1e3 * float(steps.max()), "warm_median_ms": 1e3 * float(np.median(allt)),
        "first_ms": 1e3 * float(np.median(first)), "failed_steps": int(max(failed)),
        "final_error": float(np.linalg.norm(sim.final - np.array(P3_GOAL))),
        "closest_approach": float(dist.min()), "_times": steps,
    }


def _targets(rows: dict) -> list[str]:
    out = []
    base = rows.get("plain casadi.Opti + IPOPT (expand)")
    ours = {k: r for k, r in rows.items() if k.startswith("ocpkit")}
    if not ours:
        return out
    fastest = min(ours.values(), key=lambda r: r["median_ms"])
    ipopts = [r for k, r in ours.items() if "IPOPT" in k and "primal" not in k]
    ipopt = min(ipopts, key=lambda r: r["median_ms"]) if ipopts else None
    check = lambda ok: "met" if ok else "NOT met"  # noqa: E731
    out.append(f"fastest path {fastest['name']}: median {fastest['median_ms']:.3f} ms "
               f"(target <= 0.5): {check(fastest['median_ms'] <= 0.5)}")
    if ipopt:
        out.append(f"IPOPT ({ipopt['name']}) median {ipopt['median_ms']:.3f} ms (target <= 1.5): "
                   f"{check(ipopt['median_ms'] <= 1.5)}")
    for r in ours.values():
        out.append(f"{r['name']}: p95 / median = {r['p95_ms'] / r['median_ms']:.2f} "
                   f"(target <= 3): {check(r['p95_ms'] <= 3 * r['median_ms'])}; failed steps "
                   f"{r['failed_steps']}; final error {r['final_error']:.3f} (< 0.875: "
                   f"{check(r['final_error'] < 0.875)}), closest {r['closest_approach']:.3f} "
                   f"(>= 3: {check(r['closest_approach'] >= 3.0)})")
    for peer, target in (("plain casadi.Opti + IPOPT (expand)", 5),
                         ("rockit to_function + IPOPT", 5),
                         ("do-mpc (discrete RK4) + IPOPT", 10)):
        if peer in rows:
            ratio = rows[peer]["median_ms"] / fastest["median_ms"]
            out.append(f"{peer} / fastest ocpkit = {ratio:.1f}x (target >= {target}x): "
                       f"{check(ratio >= target)}")
    if base is None:
        out.append("the Opti baseline did not run")
    return out


def _plot(rows: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 4), layout="constrained")
    ax = fig.subplots()
    names = list(rows)
    ax.boxplot([rows[n]["_times"] * 1e3 for n in names], orientation="horizontal", whis=(5, 95),
               tick_labels=names, showfliers=True)
    ax.set(xscale="log", xlabel="step time [ms]",
           title="P3 MPC in wind, N = 20: per-step times\n(box: quartiles, line: median, "
                 "whiskers: 5-95 %, circles: steps outside them)")
    fig.savefig(path, dpi=120)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="closed-loop runs per approach")
    ap.add_argument("--only", nargs="*", default=None, help="approaches whose name contains any")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--plot", default=str(REPO / "out" / "benchmarks" / "mpc_step_times.png"),
                    help="where the step-time distribution figure goes ('' for none)")
    args = ap.parse_args(argv)
    rows, skipped = {}, []
    for name, make in _policies(args.only):
        try:
            rows[name] = measure(make, args.repeats)
        except ImportError as exc:
            skipped.append(f"{name}: {exc} (pip install rockit-meco do-mpc)")
        except RuntimeError as exc:  # a peer that cannot set the problem up: reported, not fatal
            skipped.append(f"{name}: {str(exc).strip().splitlines()[-1]}")
    base = rows.get("plain casadi.Opti + IPOPT (expand)")
    table = []
    for r in rows.values():
        ratio = base["median_ms"] / r["median_ms"] if base else float("nan")
        table.append([r["name"], f"{r['median_ms']:.3f}", f"{r['p95_ms']:.3f}",
                      f"{r['max_ms']:.1f}", f"{r['first_ms']:.1f}", str(r["failed_steps"]),
                      f"{r['final_error']:.3f}", f"{r['closest_approach']:.3f}", f"{ratio:.1f}x"])
    if args.json:
        print(json.dumps({"rows": [{k: v for k, v in r.items() if k != "_times"}
                                   for r in rows.values()], "skipped": skipped,
                          "targets": _targets(rows), "blas": T.blas_report()}))
    else:
        print(T.blas_report())
        print(T.format_table(["approach", "median ms", "p95 ms", "max ms", "first ms", "failed",
                              "final err", "closest m", "Opti / this"], table))
        for line in skipped:
            print("skipped: " + line)
        for line in _targets(rows):
            print("target: " + line)
    if args.plot and rows:
        Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
        _plot(rows, args.plot)
        if not args.json:
            print(f"figure: {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
