"""MPC with default settings against a plain Opti loop: the solver ``"auto"`` picks, and
``jit="auto"``'s compiled functions once they are loaded.

Two closed loops, 100 re-plans each:

- ``p3-wind``: the P3 quadrotor in the homework's wind of ``benchmarks/mpc.py`` (N = 20
  RK4 steps of 0.1 s, plain Opti from ``_mpc_peers.OptiLoop``);
- ``unicycle``: a unicycle (P1's model and control bounds) driven from (0, 0, 0) to
  (4, 4) past a disc at (2, 1.7) of radius 0.8 m, N = 20 RK4 steps of 0.15 s, a re-plan
  every 0.15 s for 15 s, the plant RK4 at 0.015 s; plain Opti of the same problem here
  (the cost a Riemann sum of the stage cost, as ``OptiLoop``'s).

For each: the Opti loop, ocpkit's MPC with its defaults but no compile (``$OCPKIT_JIT=off``:
what the solver choice alone gives), with IPOPT and with fatrop (``jit=False``), each
``--repeats`` closed loops, one loop of each in turn (a load that comes and goes on the
machine falls on all of them); a step's time is the wall time from the measured state to
the returned control. Then the MPC with its defaults and the compile allowed (a fresh,
empty private cache): one closed loop, in which the tenth re-plan starts the background
compile; the script waits for it (as ``benchmarks/default_path.py`` does) and runs
``--repeats`` more loops on the compiled functions, in turn with as many Opti loops (their
own baseline). Steps on interpreted functions (beside the compile from the tenth on), the
step that switched and the steps after the switch are reported apart. Ratios are medians
of warm steps (the first, cold step of each loop left out) against the Opti loop's, in
the same run.

``--rti`` adds real-time iterations (``solver="sqpmethod"``, qrqp, ``jit=True``) for
comparison: one SQP step a re-plan, not a converged solve, so never the default.

Run: ``python benchmarks/mpc_auto.py [--repeats R] [--cases NAME ...] [--no-compile]
[--rti]``.
"""

from __future__ import annotations

import _timing as T

T.pin_blas_env(1)  # before numpy loads OpenBLAS (kept if the user set the variables)

import argparse  # noqa: E402
import os  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from collections.abc import Callable  # noqa: E402
from typing import Any  # noqa: E402

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402
from _mpc_peers import IPOPT_OPTIONS, OptiLoop, warm_step  # noqa: E402

from ocpkit.bench.mpc_reference import P3_GOAL, p3_mpc, run_p3_mpc  # noqa: E402
from ocpkit.bench.reference import P3_OBSTACLE  # noqa: E402
from ocpkit.controllers import MPC, simulate  # noqa: E402
from ocpkit.dynamics import Unicycle, WindField  # noqa: E402
from ocpkit.ocp import OCP, MultipleShooting  # noqa: E402

WIND = WindField.homework()
P3_SAMPLE = 0.1

# -- the unicycle case -----------------------------------------------------------------------
U_N, U_HORIZON = 20, 3.0
U_H = U_HORIZON / U_N
U_GOAL = np.array([4.0, 4.0])
U_OBSTACLE = (2.0, 1.7, 0.8)
U_START = np.array([0.0, 0.0, 0.0])
U_RV, U_ROM = 0.1, 0.1  # control weights


def _unicycle_cost(x: Any, y: Any, v: Any, om: Any) -> Any:
    return (x - U_GOAL[0]) ** 2 + (y - U_GOAL[1]) ** 2 + U_RV * v ** 2 + U_ROM * om ** 2


def unicycle_ocp() -> OCP:
    """The unicycle's MPC problem (no initial state: the MPC measures it)."""
    ocp = OCP(Unicycle(), horizon=U_HORIZON)
    ocp.minimize(running=lambda x, u: _unicycle_cost(x["x"], x["y"], u["v"], u["om"]))
    cx, cy, r = U_OBSTACLE
    ocp.subject_to_path(lambda x, u: (x["x"] - cx) ** 2 + (x["y"] - cy) ** 2 >= r ** 2)
    return ocp


def unicycle_mpc(**kwargs: Any) -> MPC:
    return MPC(unicycle_ocp(), MultipleShooting(N=U_N, integrator="rk4"), **kwargs)


class UnicycleOpti:
    """casadi.Opti + IPOPT (expand) of the unicycle MPC, the last solution (primal and dual)
    as the next start; IPOPT as ``_mpc_peers.OptiLoop`` sets it.
    """

    name = "plain casadi.Opti + IPOPT (expand)"

    def __init__(self) -> None:
        opti = ca.Opti()
        X, U, x0 = opti.variable(3, U_N + 1), opti.variable(2, U_N), opti.parameter(3)

        def ode(x: Any, u: Any) -> Any:
            return ca.vertcat(u[0] * ca.cos(x[2]), u[0] * ca.sin(x[2]), u[1])

        J = 0
        for k in range(U_N):
            x, u, h = X[:, k], U[:, k], U_H
            k1 = ode(x, u)
            k2 = ode(x + h / 2 * k1, u)
            k3 = ode(x + h / 2 * k2, u)
            k4 = ode(x + h * k3, u)
            opti.subject_to(X[:, k + 1] == x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
            J += h * _unicycle_cost(x[0], x[1], u[0], u[1])
        opti.subject_to(X[:, 0] == x0)
        opti.subject_to(opti.bounded(0.01, U[0, :], 0.5))
        opti.subject_to(opti.bounded(-1.0, U[1, :], 1.0))
        cx, cy, r = U_OBSTACLE
        opti.subject_to((X[0, 1:] - cx) ** 2 + (X[1, 1:] - cy) ** 2 >= r ** 2)
        opti.minimize(J)
        opti.solver("ipopt", {"expand": True, "print_time": False}, dict(IPOPT_OPTIONS))
        self.opti, self.X, self.U, self.x0 = opti, X, U, x0
        self.reset()

    def reset(self) -> None:
        self._sol = None

    def step(self, t: float, x: np.ndarray) -> tuple[np.ndarray, bool]:
        opti = self.opti
        opti.set_value(self.x0, x)

        def cold() -> None:
            opti.set_initial(self.X, np.tile(x[:, None], (1, U_N + 1)))
            opti.set_initial(self.U, np.tile([[0.25], [0.0]], (1, U_N)))

        u, ok, self._sol = warm_step(opti, self._sol, self.U, cold)
        return u, ok


# -- policies and the closed loop ------------------------------------------------------------
class MPCPolicy:
    """An ocpkit `MPC` as a policy; `wind`: set its wind parameters before each call."""

    def __init__(self, mpc: MPC, wind: bool) -> None:
        self.mpc, self.wind = mpc, wind

    def reset(self) -> None:
        self.mpc.reset()

    def compiled(self) -> bool:
        return isinstance(self.mpc.nlp.source, str)  # a compiled library's path

    def step(self, t: float, x: np.ndarray, w: np.ndarray | None = None
             ) -> tuple[np.ndarray, bool]:
        n = len(self.mpc.failures)
        if w is not None:
            self.mpc.set_parameter("wx", w[0])
            self.mpc.set_parameter("wy", w[1])
        u = self.mpc(t, x)
        return u, len(self.mpc.failures) == n


class Sampled:
    """Calls the policy every `sample` s (the wind measured at the vehicle, for P3), holds
    between; records each step's time and whether the MPC's functions were compiled
    before and after it.
    """

    vectorized = False

    def __init__(self, policy: Any, sample: float, wind: bool) -> None:
        self.policy, self.sample, self.wind = policy, sample, wind
        self.reset()

    def reset(self) -> None:
        self.policy.reset()
        self.times: list[float] = []
        self.kinds: list[str] = []  # "interpreted", "switch", "compiled"
        self.failed: list[float] = []
        self._next, self._u = 0.0, None

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        if self._u is None or t >= self._next - 1e-9:
            compiled = getattr(self.policy, "compiled", lambda: False)
            before = compiled()
            args = ()
            if self.wind:
                args = (np.asarray(WIND.wind(x[0], x[2]), dtype=float).reshape(-1),)
            t0 = time.perf_counter()
            if isinstance(self.policy, MPCPolicy):
                u, ok = self.policy.step(t, x, *args)
            else:
                u, ok = self.policy.step(x, *args) if self.wind else self.policy.step(t, x)
            self.times.append(time.perf_counter() - t0)
            after = compiled()
            self.kinds.append("compiled" if before else "switch" if after else "interpreted")
            if not ok:
                self.failed.append(round(t, 6))
            self._u, self._next = u, t + self.sample
        return self._u


def _run_p3(ctrl: Sampled) -> dict:
    sim = run_p3_mpc(ctrl, steps=1000, dt=0.01, wind=WIND)
    return {"final_error": float(np.linalg.norm(sim.final - np.array(P3_GOAL))),
            "closest": float(sim.distance_to(P3_OBSTACLE[:2]).min())}


def _run_unicycle(ctrl: Sampled) -> dict:
    sim = simulate(Unicycle(), ctrl, U_START, dt=U_H / 10, steps=1000, method="rk4")
    xy = np.asarray(sim.x)[:, :2]
    return {"final_error": float(np.linalg.norm(xy[-1] - U_GOAL)),
            "closest": float(np.linalg.norm(xy - np.array(U_OBSTACLE[:2]), axis=1).min()
                             - U_OBSTACLE[2])}


def _p3_mpc(**kwargs: Any) -> MPC:
    kwargs.setdefault("solver", "auto")  # `p3_mpc`'s own default is IPOPT; MPC's is "auto"
    return p3_mpc(wind=WIND, **kwargs).mpc


CASES: dict[str, dict[str, Any]] = {
    "p3-wind": {"sample": P3_SAMPLE, "wind": True, "run": _run_p3, "mpc": _p3_mpc,
                "opti": lambda: OptiLoop(),
                "closest": "closest approach to the obstacle's centre [m] (margin 3)"},
    "unicycle": {"sample": U_H, "wind": False, "run": _run_unicycle, "mpc": unicycle_mpc,
                 "opti": UnicycleOpti,
                 "closest": "closest approach to the disc's edge [m] (>= 0: clear)"},
}


def _loops(ctrl: Sampled, run: Callable[[Sampled], dict], repeats: int) -> dict:
    times, kinds, failed, out = [], [], 0, {}
    for _ in range(repeats):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = run(ctrl)  # calls ctrl.reset()
        times.append(np.array(ctrl.times))
        kinds.append(list(ctrl.kinds))
        failed = max(failed, len(ctrl.failed))
    return {"times": times, "kinds": kinds, "failed": failed, **out}


def _warm(loops: dict, kind: str | None = None) -> np.ndarray:
    """The warm steps (every loop's first, cold one left out), of `kind` only if given
    (the switching step counted wherever it is).
    """
    out = [t for ts, ks in zip(loops["times"], loops["kinds"], strict=True)
           for i, (t, k) in enumerate(zip(ts, ks, strict=True))
           if (i > 0 or kind == "switch") and (kind is None or k == kind)]
    return np.array(out)


def _row(name: str, steps: np.ndarray, loops: dict, base: float | None) -> list[str]:
    if steps.size == 0:
        return [name, "-", "-", "0", str(loops["failed"]), f"{loops['final_error']:.3f}",
                f"{loops['closest']:.3f}", "-"]
    med = 1e3 * float(np.median(steps))
    ratio = f"{base / med:.2f}x" if base else "-"
    return [name, f"{med:.3f}", f"{1e3 * float(np.percentile(steps, 95)):.3f}",
            str(steps.size), str(loops["failed"]), f"{loops['final_error']:.3f}",
            f"{loops['closest']:.3f}", ratio]


def measure_case(name: str, repeats: int, compile_allowed: bool,
                 rti: bool = False) -> list[list[str]]:
    case = CASES[name]
    sample, wind, run, make = case["sample"], case["wind"], case["run"], case["mpc"]
    rows: list[list[str]] = []
    saved = os.environ.get("OCPKIT_JIT")
    os.environ["OCPKIT_JIT"] = "off"
    try:  # every approach one closed loop in turn, so that the load of the machine is shared
        ctrls = {"plain casadi.Opti + IPOPT (expand)": Sampled(case["opti"](), sample, wind)}
        approaches: list[tuple[str, dict[str, Any]]] = [
            ("ocpkit MPC, defaults, no compile", {}),
            ("ocpkit MPC + IPOPT (jit=False)", {"solver": "ipopt", "jit": False}),
            ("ocpkit MPC + fatrop (jit=False)", {"solver": "fatrop", "jit": False})]
        if rti:  # for comparison only: one SQP step a re-plan is not a converged solve
            approaches.append(("ocpkit MPC + SQP-RTI (qrqp), jit=True", {
                "solver": "sqpmethod", "solver_options": {"qpsol": "qrqp"}, "real_time": True,
                "cold_solver": "ipopt", "jit": True}))
        for label, kwargs in approaches:
            policy = MPCPolicy(make(**kwargs), wind)
            if not kwargs:
                label += f" [{policy.mpc.nlp.preset.name}]"
                choice = policy.mpc.solver_choice
            ctrls[label] = Sampled(policy, sample, wind)
        runs: dict[str, list[dict]] = {label: [] for label in ctrls}
        for _ in range(repeats):
            for label, ctrl in ctrls.items():
                runs[label].append(_loops(ctrl, run, 1))
    finally:
        if saved is None:
            os.environ.pop("OCPKIT_JIT", None)
        else:
            os.environ["OCPKIT_JIT"] = saved
    merged = {label: {**r[-1], "times": [t for x in r for t in x["times"]],
                      "kinds": [k for x in r for k in x["kinds"]],
                      "failed": max(x["failed"] for x in r)} for label, r in runs.items()}
    opti = merged.pop("plain casadi.Opti + IPOPT (expand)")
    base = 1e3 * float(np.median(_warm(opti)))
    rows.append(_row("plain casadi.Opti + IPOPT (expand)", _warm(opti), opti, base))
    for label, loops in merged.items():
        rows.append(_row(label, _warm(loops), loops, base))
    print(f"{name}: solver_choice = {choice!r}")
    if not compile_allowed:
        return rows
    with tempfile.TemporaryDirectory() as cache:
        saved_cache = os.environ.get("OCPKIT_JIT_CACHE")
        os.environ["OCPKIT_JIT_CACHE"] = cache  # empty: the compile happens in this run
        os.environ.pop("OCPKIT_JIT", None)
        try:
            policy = MPCPolicy(make(), wind)  # the defaults: no solver, no jit argument
            ctrl = Sampled(policy, sample, wind)
            first = _loops(ctrl, run, 1)
            job = getattr(policy.mpc.nlp.compiling, "job", None)
            waited = 0.0
            if job is not None:  # still compiling: wait, so that nothing runs beside it
                t0 = time.perf_counter()
                job.wait(900.0)
                waited = time.perf_counter() - t0
            print(f"{name}: first loop's steps {first['kinds'][0].count('interpreted')} "
                  f"interpreted, {first['kinds'][0].count('switch')} switch; waited "
                  f"{waited:.1f} s for the compile after it")
            opti_ctrl = Sampled(case["opti"](), sample, wind)
            after_runs, opti_runs = [], []
            for _ in range(repeats):  # in turn with the Opti loop, its own baseline
                after_runs.append(_loops(ctrl, run, 1))
                opti_runs.append(_loops(opti_ctrl, run, 1))
            after = {**after_runs[-1], "times": [t for x in after_runs for t in x["times"]],
                     "kinds": [k for x in after_runs for k in x["kinds"]],
                     "failed": max(x["failed"] for x in after_runs)}
            opti2 = {**opti_runs[-1], "times": [t for x in opti_runs for t in x["times"]],
                     "kinds": [k for x in opti_runs for k in x["kinds"]],
                     "failed": max(x["failed"] for x in opti_runs)}
        finally:
            if saved_cache is None:
                os.environ.pop("OCPKIT_JIT_CACHE", None)
            else:
                os.environ["OCPKIT_JIT_CACHE"] = saved_cache
            if saved is not None:
                os.environ["OCPKIT_JIT"] = saved
    rows.append(_row("ocpkit MPC, defaults: before the switch", _warm(first, "interpreted"),
                     first, base))
    both = {**after, "times": first["times"] + after["times"],
            "kinds": first["kinds"] + after["kinds"]}
    rows.append(_row("ocpkit MPC, defaults: the switching step", _warm(both, "switch"),
                     both, base))
    rows.append(_row("ocpkit MPC, defaults: after the switch", _warm(both, "compiled"),
                     after, base))
    base2 = 1e3 * float(np.median(_warm(opti2)))
    rows.append(_row("  the same, against Opti loops run in turn with it",
                     _warm(both, "compiled"), after, base2))
    rows.append(_row("  plain casadi.Opti, in turn with it", _warm(opti2), opti2, base2))
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="closed loops per approach")
    ap.add_argument("--cases", nargs="*", default=list(CASES), choices=list(CASES))
    ap.add_argument("--no-compile", action="store_true",
                    help="leave out the loops with the background compile allowed")
    ap.add_argument("--rti", action="store_true",
                    help="add real-time iterations (one SQP step a re-plan, compiled) to compare")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error("`--repeats` must be >= 1")
    print(T.blas_report())
    for name in args.cases:
        rows = measure_case(name, args.repeats, not args.no_compile, args.rti)
        print(f"\n{name} ({CASES[name]['closest']}):")
        print(T.format_table(["approach", "median ms", "p95 ms", "steps", "failed",
                              "final err", "closest", "Opti / this"], rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
