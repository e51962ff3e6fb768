"""Generated inputs (hypothesis) over the public entry points: every call either succeeds with
finite, consistent results or raises an ocpkit error (or a builtin ``TypeError`` /
``ValueError``, which ocpkit's errors subclass) whose message names the argument in
backticks, within a time bound. No raw CasADi error, no ``AttributeError``/``IndexError``,
no hang.

The default run draws a fixed set of cases (``derandomize=True``: the same cases every run,
no example database); most fail validation before anything is built, and the cases that
solve are tiny. The ``slow`` variants draw ten times as many.
"""

from __future__ import annotations

import json
import math
import re
import time

import casadi as ca
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ocpkit.controllers import LQR, MPC, simulate
from ocpkit.dynamics import DoubleIntegrator, Model, PlanarQuadrotor, WindField, rollout
from ocpkit.errors import SolveError
from ocpkit.ocp import OCP, DirectCollocation, MultipleShooting, SingleShooting, Solution
from ocpkit.ocp.solvers.registry import resolve_options, solver_preset

#: Seconds one drawn case may take (a solve of a tiny problem included).
TIME_BOUND = 10.0
#: Errors a bad argument may raise: ocpkit's own (`SolveError` for a problem with no solution,
#: such as a Riccati equation without a stabilizing one), and the builtins they subclass.
ALLOWED = (TypeError, ValueError, KeyError, FileNotFoundError, SolveError)
# the argument in backticks, a quoted name, or the list of valid names
_NAMED = re.compile(r"`[^`]+`|'[A-Za-z_][\w.]*'|valid names")


def _profile(n: int):
    return settings(max_examples=n, derandomize=True, database=None, deadline=None,
                    suppress_health_check=list(HealthCheck), print_blob=False)


def _check_outcome(call, *, name_required: bool = True):
    """Run `call`; return its result, or None when it raised an allowed, named error."""
    t0 = time.monotonic()
    try:
        out = call()
    except ALLOWED as exc:
        elapsed = time.monotonic() - t0
        assert elapsed < TIME_BOUND, f"took {elapsed:.1f} s to fail: {exc}"
        msg = str(exc)
        assert "Traceback" not in msg, msg
        for raw in ("casadi/core", "SWIG", "Degenerate map", "Rootfinder::init",
                    "Error in Function::"):
            assert raw not in msg, f"raw CasADi text: {msg}"
        if name_required:
            assert _NAMED.search(msg), f"the message names no argument: {type(exc).__name__}: {msg}"
        return None
    elapsed = time.monotonic() - t0
    assert elapsed < TIME_BOUND, f"took {elapsed:.1f} s"
    return out


# -- strategies ---------------------------------------------------------------------------
FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)
JUNK = st.one_of(
    st.none(), st.booleans(), st.integers(-(2 ** 70), 2 ** 70), FLOATS,
    st.text(max_size=4), st.just(object()), st.just({1, 2}), st.just({"a": 1}),
    st.lists(FLOATS, max_size=4), st.just(np.zeros((2, 2))), st.just(np.array([])),
    st.just(np.full(3, np.nan)), st.just(lambda *a: 1.0),
)
NAMES = st.one_of(
    st.lists(st.sampled_from(["x", "v", "pos", "a b", "1x", "", "u", "x"]), max_size=4),
    st.just({"x", "v"}), st.just("xv"), st.just(("x", 3)), st.just(None), st.just([b"x"]),
)
JSONABLE = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-(2 ** 70), 2 ** 70), FLOATS,
              st.text(max_size=4)),
    lambda inner: st.one_of(st.lists(inner, max_size=3),
                            st.dictionaries(st.text(max_size=3), inner, max_size=3)),
    max_leaves=6)
SIZES = st.one_of(st.integers(-3, 6), st.integers(10 ** 8, 10 ** 12), st.floats(-2, 5),
                  st.text(max_size=2), st.none(), st.booleans())


def _raising(*_a, **_k):
    raise ZeroDivisionError("user code failed")


def _odes():
    """Right-hand sides: a good one, raising, the wrong shape or type, NaN, not callable."""
    return st.sampled_from([
        lambda x, u, p: ca.vertcat(x[1], u[0]) if False else [x["v"], u["f"]],
        lambda x, u, p: [x["v"]],  # too short
        lambda x, u, p: "fast",
        lambda x, u, p: None,
        lambda x, u, p: [float("nan"), 0.0],
        lambda x, u, p: [x["nope"], 0.0],  # an unknown name
        lambda x: [x["v"], 0.0],  # the wrong signature
        _raising,
        "not callable",
        lambda x, u, p: np.zeros((3, 3)),
    ])


def _good_model():
    return Model(["x", "v"], ["f"], lambda x, u, p: [x["v"], u["f"]])


def _ocp():
    o = OCP(_good_model(), 1.0)
    o.initial_state([0.0, 0.0])
    o.final_state([1.0, 0.0])
    o.minimize(running=lambda x, u: u["f"] ** 2)
    return o


_SOLVED: dict = {}


def _solution():
    """One small solved plan shared by the sampling properties (solved on first use)."""
    if "sol" not in _SOLVED:
        _SOLVED["sol"] = _ocp().solve(MultipleShooting(N=4))
        assert _SOLVED["sol"].success
    return _SOLVED["sol"]


# -- properties ---------------------------------------------------------------------------
def prop_model(data):
    states = data.draw(NAMES, "states")
    controls = data.draw(NAMES, "controls")
    ode = data.draw(_odes(), "ode")
    params = data.draw(st.one_of(st.none(), st.just({"k": 1.0}), st.just({"k": np.nan}),
                                 st.just([1.0]), st.just({"1k": 2.0})), "params")
    m = _check_outcome(lambda: Model(states, controls, ode, params))
    if m is not None:
        assert m.nx == len(m.state_names) and m.nu == len(m.control_names)
        assert list(m.state_names) == list(states) and list(m.control_names) == list(controls)


def prop_transcription(data):
    kind = data.draw(st.sampled_from([MultipleShooting, SingleShooting, DirectCollocation]))
    N = data.draw(SIZES, "N")
    if kind is DirectCollocation:
        kw = {"degree": data.draw(SIZES, "degree"),
              "scheme": data.draw(st.sampled_from(["radau", "legendre", "gauss", 3]))}
    else:
        kw = {"substeps": data.draw(SIZES, "substeps"),
              "integrator": data.draw(st.sampled_from([None, "rk4", "euler", "cvodes", "rk9",
                                                       3]))}
    if data.draw(st.booleans(), "mesh?"):
        kw["mesh"] = data.draw(st.one_of(st.lists(FLOATS, max_size=4), JUNK), "mesh")
    tr = _check_outcome(lambda: kind(N, **kw))
    if tr is not None:
        assert 1 <= tr.N <= 10 ** 6
        assert np.isfinite(tr.tau).all() and tr.tau[0] == 0 and abs(tr.tau[-1] - 1) < 1e-9


def prop_ocp_statement(data):
    o = OCP(_good_model(), 1.0)
    calls = {
        "horizon": lambda: OCP(_good_model(), data.draw(JUNK, "horizon")),
        "initial_state": lambda: o.initial_state(data.draw(JUNK, "x0")),
        "final_state": lambda: o.final_state(data.draw(JUNK, "xf")),
        "bound_state": lambda: o.bound_state(data.draw(st.sampled_from(["x", "v", "q", 3])),
                                             data.draw(FLOATS), data.draw(FLOATS)),
        "bound_control": lambda: o.bound_control(data.draw(st.sampled_from(["f", "g"])),
                                                 data.draw(FLOATS), data.draw(FLOATS)),
        "minimize": lambda: o.minimize(running=data.draw(st.one_of(
            _odes(), st.just(lambda x, u: u["f"] ** 2), st.just(lambda x, u: [1.0, 2.0]))),
            terminal=data.draw(st.one_of(st.none(), st.just(_raising),
                                         st.just(lambda xf, tf: xf["x"])))),
        "subject_to_path": lambda: o.subject_to_path(data.draw(st.one_of(
            st.just(lambda x, u: x["x"] <= 1), st.just(lambda x, u: x["x"]), st.just(_raising),
            st.just(lambda x, u: x["nope"] <= 1), JUNK))),
        "parameter": lambda: o.parameter(data.draw(st.sampled_from(["w", "x", "1a", ""])),
                                         data.draw(JUNK)),
    }
    which = data.draw(st.sampled_from(sorted(calls)), "call")
    _check_outcome(calls[which])


def prop_solver_options(data):
    solver = data.draw(st.sampled_from(["ipopt", "fatrop", "sqpmethod", "snopt", None]))
    keys = st.sampled_from(["tol", "max_iter", "ipopt.mu_init", "fatrop.mu_init",
                            "print_time", "ipopt.linear_solver", "linear_solver", "qpsol",
                            "tolerance", "fatrop.max_iter", "ipopt.bound_push", "min_step_size",
                            "mu_strategy", 3])
    values = st.one_of(JUNK, st.sampled_from(["mumps", "ma27", "qrqp", "adaptive"]),
                       st.integers(-5, 2 ** 40))
    opts = data.draw(st.one_of(st.dictionaries(keys, values, max_size=3), JUNK), "options")

    def resolve():
        return resolve_options(solver_preset(solver), opts)

    out = _check_outcome(resolve)
    if out is not None:  # accepted: every number is finite and fits 32 bits
        def walk(d):
            for v in d.values():
                if isinstance(v, dict):
                    walk(v)
                elif isinstance(v, (int, float)) and not isinstance(v, bool):
                    assert math.isfinite(v) and (not isinstance(v, int) or abs(v) < 2 ** 31)
        walk(out)


def prop_sampling(data):
    sol = _solution()
    method = data.draw(st.sampled_from(["x_at", "u_at", "state", "control"]))
    arg = data.draw(st.one_of(JUNK, st.floats(0, 1), st.lists(st.floats(0, 1), max_size=5),
                              st.sampled_from(["x", "v", "f", "q"])), "t")
    out = _check_outcome(lambda: getattr(sol, method)(arg))
    if out is not None:
        out = np.asarray(out)
        assert np.isfinite(out).all()
        if method in ("x_at", "u_at"):
            n = 2 if method == "x_at" else 1
            assert out.shape == ((n,) if np.ndim(arg) == 0 else (len(arg), n))


def prop_load(data, tmp_path_factory=None):
    sol = _solution()
    folder = _SOLVED.setdefault("dir", __import__("tempfile").mkdtemp(prefix="ocpkit-gen-"))
    path = f"{folder}/s.npz"
    meta = {"tf": sol.tf, "cost": sol.cost, "success": True, "status": "ok", "message": "",
            "stats": {}, "state_names": ["x", "v"], "control_names": ["f"], "violations": [],
            "params": {}}
    key = data.draw(st.sampled_from(sorted(meta)), "field")
    meta[key] = data.draw(JSONABLE, "value")
    x = data.draw(st.sampled_from([sol.x, sol.x[:, :1], np.full_like(sol.x, np.nan),
                                   sol.x.astype(str)]), "x")
    try:
        text = json.dumps(meta)
    except (TypeError, ValueError):
        return
    with open(path, "wb") as fh:
        np.savez(fh, meta=text, t=sol.t, x=x, u=sol.u)
    back = _check_outcome(lambda: Solution.load(path))
    if back is not None and back.success:
        assert np.isfinite(back.x).all() and back.x.shape == (back.t.size, 2)
        assert isinstance(back.success, bool)


def prop_lqr(data):
    di = DoubleIntegrator()
    args = dict(x_ref=np.zeros(4), u_ref=np.zeros(2), Q=np.eye(4), R=np.eye(2))
    key = data.draw(st.sampled_from(sorted(args) + ["dt", "discrete"]), "argument")
    args[key] = data.draw(st.one_of(JUNK, st.just(-np.eye(4)), st.just(np.eye(3)),
                                    st.just(np.full((4, 4), np.inf))), "value")
    lqr = _check_outcome(lambda: LQR(di, **args))
    if lqr is not None:
        u = lqr(0.0, np.array([0.1, 0.0, 0.0, 0.0]))
        assert np.isfinite(u).all() and np.shape(u) == (2,)


def prop_simulate_rollout(data):
    which = data.draw(st.sampled_from(["simulate", "rollout"]))
    q = PlanarQuadrotor()
    steps = data.draw(st.one_of(st.integers(-1, 5), SIZES), "steps")
    dt = data.draw(st.one_of(st.floats(1e-3, 0.1), FLOATS, JUNK), "dt")
    x0 = data.draw(st.one_of(st.just(np.zeros(6)), JUNK), "x0")
    if which == "simulate":
        ctrl = data.draw(st.sampled_from([lambda t, x: np.full(2, q.hover_thrust), _raising,
                                          lambda t, x: np.zeros(3), lambda t, x: "u", None]))
        call = lambda: simulate(q, ctrl, x0, dt, steps)  # noqa: E731
    else:
        controls = data.draw(st.one_of(st.just(np.zeros((5, 2))), JUNK), "controls")
        call = lambda: rollout(q, x0, controls, dt, steps=steps)  # noqa: E731
    with np.errstate(all="ignore"), __import__("warnings").catch_warnings():
        __import__("warnings").simplefilter("ignore", RuntimeWarning)
        out = _check_outcome(call)
    if out is not None:
        assert out.x.shape[-1] == 6


def prop_wind(data):
    x = data.draw(st.one_of(st.just([0.0, 1.0]), st.lists(FLOATS, max_size=3), JUNK), "x")
    y = data.draw(st.one_of(st.just([0.0, 1.0]), st.lists(FLOATS, max_size=3), JUNK), "y")
    u = data.draw(st.one_of(st.just([[0.0, 0.0], [1.0, 1.0]]), JUNK), "u")
    f = _check_outcome(lambda: WindField(x, y, u, [[0.0, 0.0], [0.0, 0.0]]))
    if f is not None:
        px = data.draw(st.one_of(st.floats(0, 1), JUNK), "px")
        w = _check_outcome(lambda: f.wind(px, 0.5))
        if w is not None:
            assert np.isfinite(np.asarray(w, dtype=float)).all()


def prop_feedback_on_a_plan(data):
    from ocpkit.controllers import TVLQR, GainScheduledLQR

    sol = _solution()
    m = _good_model()
    args = {"Q": np.eye(2), "R": np.eye(1)}
    key = data.draw(st.sampled_from(["Q", "R", "plan", "model", "grid", "schedule"]), "argument")
    value = data.draw(st.one_of(JUNK, st.just(-np.eye(2)), st.just(np.eye(3)),
                                st.just(np.full((2, 2), np.nan)), st.integers(-2, 3),
                                st.sampled_from(["time", "nearest", "state", "x"])), "value")
    cls = data.draw(st.sampled_from([TVLQR, GainScheduledLQR]), "class")
    model, plan = m, sol
    kw = dict(args)
    if key == "plan":
        plan = value
    elif key == "model":
        model = value
    elif key == "grid":
        if cls is not TVLQR:
            return
        kw["grid"] = value
    elif key == "schedule":
        if cls is not GainScheduledLQR:
            return
        kw["schedule"] = value
    else:
        kw[key] = value
    ctrl = _check_outcome(lambda: cls(model, plan, **kw))
    if ctrl is not None:
        u = ctrl(0.1, np.array([0.05, 0.0]))
        assert np.isfinite(u).all() and np.shape(u) == (1,)


def prop_trajectory(data):
    from ocpkit.ocp import Trajectory

    phases = data.draw(st.one_of(JUNK, st.just([]), st.just([_ocp(), "phase"]),
                                 st.just((_ocp(), _ocp()))), "phases")
    names = data.draw(st.one_of(st.none(), NAMES), "names")
    continuity = data.draw(st.one_of(st.booleans(), JUNK), "continuity")
    tr = _check_outcome(lambda: Trajectory(phases, continuity=continuity, names=names))
    if tr is not None:
        assert len(tr.phases) == len(phases)


def prop_resimulate(data):
    sol = _solution()
    method = data.draw(st.sampled_from(["cvodes", "rk4", "euler", "", 3, None]), "method")
    refine = data.draw(st.one_of(st.integers(-1, 4), SIZES), "refine")
    res = _check_outcome(lambda: sol.resimulate(method, refine))
    if res is not None:
        assert np.isfinite(res.x).all() and res.x.shape == (4 * refine + 1, 2)
        assert 0 <= res.node_error < 1.0  # Euler's own error at N = 4: finite, bounded


_MPC_OCP: dict = {}


def prop_mpc(data):
    if "ocp" not in _MPC_OCP:
        o = OCP(_good_model(), 1.0)
        o.minimize(running=lambda x, u: x["x"] ** 2 + u["f"] ** 2)
        _MPC_OCP["ocp"] = o
    o = _MPC_OCP["ocp"]
    kw = {}
    for key, strat in (("sampling_time", st.one_of(st.floats(0.01, 2.0), JUNK)),
                       ("stats_window", st.one_of(st.integers(-2, 50), JUNK)),
                       ("max_iter", st.one_of(st.integers(-2, 50), JUNK)),
                       ("on_failure", st.sampled_from(["shift", "raise", "iterate", "x", 3]))):
        if data.draw(st.booleans(), f"{key}?"):
            kw[key] = data.draw(strat, key)
    mpc = _check_outcome(lambda: MPC(o, MultipleShooting(N=3), solver="ipopt", **kw))
    if mpc is not None:
        assert 0 < mpc.sampling_time <= 1.0
        x = data.draw(st.one_of(st.just([0.5, 0.0]), JUNK), "state")

        def step():
            try:
                return mpc(0.0, x)
            except SolveError as exc:  # asked for: on_failure="raise"
                assert kw.get("on_failure") == "raise", exc
                return None
        u = _check_outcome(step)
        if u is not None:
            assert np.isfinite(u).all() and np.shape(u) == (1,)


def prop_cli(data):
    from ocpkit.cli import main

    flag = data.draw(st.sampled_from(["--N", "--alpha", "--solver", "--method", "--degree",
                                      "--integrator"]))
    value = data.draw(st.one_of(st.sampled_from(["nan", "inf", "-1", "0", "1e400", "x", "",
                                                 "--", "ms", "dc", "snopt", "99"]),
                                st.text(alphabet="abc019.-", max_size=4)))
    argv = ["solve", "unicycle", "--no-resim", flag, value]
    if flag in ("--degree",):
        argv += ["--method", "dc"]
    # a value the parser takes may make a valid (slow) solve: keep to the refusals
    if (flag, value) in {("--N", v) for v in ("1", "9", "19", "10")} or (
            flag == "--alpha" and re.fullmatch(r"[0-9.]+", value or "-")
            and _finite_positive(value)):
        return
    if flag in ("--solver", "--method", "--integrator") and value in (
            "ipopt", "ms", "dc", "ss", "rk4", "euler", "fatrop", "sqpmethod"):
        return
    if flag == "--N" and value.isdigit() and 1 <= int(value) <= 10 ** 6:
        return
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse's own refusal: exit 2 with a usage line
            code = exc.code
    text = err.getvalue()
    assert "Traceback" not in text, text
    assert code != 0 or not text, (argv, code, text)
    if code:
        assert text.strip(), (argv, code)


#: ``__file__`` in a drawn argument stands for a file that exists (made per case in a
#: temporary folder): an ``--out`` or ``--plot`` under it must be refused.
_SOLVE_FLAGS = {
    "--N": ["2", "3", "0", "-1", "x", "1e9", "nan", "", "2.5"],
    "--method": ["ms", "dc", "ss", "zz", ""],
    "--solver": ["ipopt", "fatrop", "sqpmethod", "snopt", "", "ma27"],
    "--degree": ["2", "0", "10", "x", "-3"],
    "--integrator": ["euler", "rk4", "rk5", ""],
    "--alpha": ["1", "0", "-1", "nan", "inf", "x"],
    "--refine": ["nan", "-1", "0", "inf", "x"],
    "--side": ["left", "right", "up"],
    "--starts": ["0", "-2", "x", "2.5"],
    "--seed": ["x", "-1", "1.5"],
    "--workers": ["0", "-1", "x"],
    "--start-timeout": ["0", "nan", "-1", "x"],
    "--plot": ["__file__/fig.png"],
}
_BENCH_FLAGS = {
    "--problem": ["nope", "os:path", "json:dumps", "no_such_mod:x", "", "p1-alpha1"],
    "--method": ["zz", "ms-q", "", "ms-euler"],
    "--N": ["0", "-1", "x", "1e9", "5"],
    "--solver": ["snopt", "", "ipopt"],
    "--repeats": ["0", "-1", "x", "1"],
    "--jobs": ["0", "-1", "x"],
    "--timeout": ["0", "nan", "-1", "x", "inf"],
    "--scheduler": ["not-an-address", "tcp://host:99999", "udp://a:1", ""],
    "--out": ["__file__"],
    "--refine": ["nan", "-1", "0", "x"],
}
#: A value of each bench flag that a study takes: a draw made only of these would run one.
_BENCH_VALID = {"p1-alpha1", "ms-euler", "5", "ipopt", "1"}


def _argv(data, flags: dict, n_max: int) -> list[str]:
    argv: list[str] = []
    for flag in data.draw(st.lists(st.sampled_from(sorted(flags)), max_size=n_max,
                                   unique=True)):
        argv += [flag, data.draw(st.sampled_from(flags[flag]))]
    return argv


def prop_cli_commands(data):
    """`ocpkit demo`, `solve` and `bench` with drawn arguments, run in the process: exit 0,
    or 1 / 2 with one clean error line, never a traceback.
    """
    from ocpkit.cli import main

    command = data.draw(st.sampled_from(["demo", "solve", "solve", "bench"]))
    if command == "demo":  # its valid runs take minutes: draw its refusals only
        argv = ["demo", *data.draw(st.sampled_from(
            [["--out", "__file__"], ["--out"], ["--bogus"], ["--out", "__file__", "x"],
             ["--N", "3"]]))]
    elif command == "solve":
        problem = data.draw(st.sampled_from(
            ["block-move", "di-min-time", "unicycle", "quadrotor", "nope", "os:path",
             "json:dumps", "", "bryson-denham"]))
        argv = ["solve", problem, "--no-resim", *_argv(data, _SOLVE_FLAGS, 3)]
        if data.draw(st.booleans()):
            argv.append("--json")
        if "--N" not in argv:
            argv += ["--N", "2"]  # tiny: a valid draw solves in a blink
    else:
        if data.draw(st.integers(0, 9)) == 0:
            argv = ["bench", "--list", *data.draw(st.sampled_from([[], ["--json"]]))]
        else:
            argv = ["bench", "--quiet", "--no-figures", *_argv(data, _BENCH_FLAGS, 4)]
            values = argv[4::2]
            if all(v in _BENCH_VALID for v in values):  # a study that runs: minutes
                argv += ["--repeats", "0"]
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as folder:
        tmp_file = str(Path(folder) / "afile")
        Path(tmp_file).write_text("not a folder")
        argv = [a.replace("__file__", tmp_file) for a in argv]
        _check_cli(main, argv)
        assert Path(tmp_file).read_text() == "not a folder"  # nothing written over it


def _check_cli(main, argv: list[str]) -> None:
    import contextlib
    import io

    err, out = io.StringIO(), io.StringIO()
    t0 = time.monotonic()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse's own refusal: exit 2 with a usage line
            code = exc.code
    elapsed = time.monotonic() - t0
    assert elapsed < TIME_BOUND, (argv, elapsed)
    text = err.getvalue()
    assert "Traceback" not in text and "Traceback" not in out.getvalue(), (argv, text)
    assert code in (0, 1, 2), (argv, code, text)
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert code or not lines, (argv, text)  # a success says nothing on stderr
    if code == 2 or lines:  # a failed solve (1) may say it on stdout alone
        errors = [ln for ln in lines if re.match(r"ocpkit( \w+)?: ", ln)]
        assert len(errors) == 1 and lines[-1] == errors[0], (argv, code, text)
        for raw in ("casadi/core", "SWIG", "Error in Function::"):
            assert raw not in text, (argv, text)


def _finite_positive(text: str) -> bool:
    try:
        v = float(text)
    except ValueError:
        return False
    return math.isfinite(v) and v > 0


# -- the tests: each property twice, the default draw and a slow one ten times larger -----
PROPERTIES = {
    "model": (prop_model, 300),
    "transcription": (prop_transcription, 300),
    "ocp_statement": (prop_ocp_statement, 300),
    "solver_options": (prop_solver_options, 250),
    "sampling": (prop_sampling, 250),
    "load": (prop_load, 150),
    "lqr": (prop_lqr, 150),
    "simulate_rollout": (prop_simulate_rollout, 200),
    "wind": (prop_wind, 150),
    "mpc": (prop_mpc, 60),
    "cli": (prop_cli, 80),
    "cli_commands": (prop_cli_commands, 150),
    "feedback_on_a_plan": (prop_feedback_on_a_plan, 150),
    "trajectory": (prop_trajectory, 100),
    "resimulate": (prop_resimulate, 60),
}
DRAWN = sum(n for _, n in PROPERTIES.values())


def _run(prop, n) -> int:
    """Run `prop` on `n` drawn cases; return how many were drawn (the last, shrunk
    failure, if any, raises).
    """
    count = [0]

    @_profile(n)
    @given(st.data())
    def run(data):
        count[0] += 1
        prop(data)

    run()
    return count[0]


@pytest.mark.parametrize("name", sorted(PROPERTIES))
def test_generated(name):
    prop, n = PROPERTIES[name]
    drawn = _run(prop, n)
    assert drawn >= n  # every case drawn (none exhausted, none filtered away)


#: How many times the default draw the slow step draws (15,900 cases; CI's time budget).
SLOW_FACTOR = 6


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(PROPERTIES))
def test_generated_slow(name):
    prop, n = PROPERTIES[name]
    assert _run(prop, SLOW_FACTOR * n) >= SLOW_FACTOR * n


def test_the_default_draw_is_at_least_2000_cases():
    assert DRAWN >= 2000


# -- what the draws found, each kept as a plain check -----------------------------------
def test_sampling_at_no_times_gives_no_rows():
    sol = _solution()  # it used to end in CasADi's "Degenerate map operation"
    assert sol.x_at([]).shape == (0, 2) and sol.u_at([]).shape == (0, 1)


def test_a_user_function_that_raises_is_named():
    o = OCP(_good_model(), 1.0)
    with pytest.raises(ValueError, match=r"`running` raised ZeroDivisionError"):
        o.minimize(running=_raising)


def test_a_name_that_is_no_string_lists_the_valid_names():
    with pytest.raises(ValueError, match=r"a state name must be a string, got None; "
                                         r"valid names: x, v"):
        _solution().state(None)


def test_demo_out_naming_a_file_is_refused_at_once(tmp_path, capsys):
    from ocpkit.cli import main

    f = tmp_path / "afile"
    f.write_text("x")
    t0 = time.monotonic()
    assert main(["demo", "--out", str(f)]) == 2  # it used to run every example, then fail
    assert time.monotonic() - t0 < 2.0 and f.read_text() == "x"
    assert capsys.readouterr().err.strip() == (
        f"ocpkit demo: error: `--out` must be a folder, got the file {str(f)!r}")


def test_a_plot_under_a_file_is_refused_before_the_solve(tmp_path, capsys):
    from ocpkit.cli import main

    f = tmp_path / "afile"
    f.write_text("x")
    # it used to solve, then end in a FileExistsError traceback
    assert main(["solve", "block-move", "--N", "2", "--plot", str(f / "fig.png")]) == 2
    assert capsys.readouterr().err.strip() == (
        f"ocpkit solve: `--plot` {str(f / 'fig.png')!r}: {str(f)!r} is a file, not a folder")


def test_an_over_constrained_nlp_starts_no_solver():
    # quadrotor at N = 2 (`ocpkit solve quadrotor --N 2`) used to print CasADi's warning and
    # an iteration count IPOPT never set (1936615796)
    o = OCP(_good_model(), 1.0)
    o.initial_state([0.0, 0.0])
    o.final_state([1.0, 0.0])
    o.minimize(running=lambda x, u: u["f"] ** 2)
    sol = o.solve(MultipleShooting(N=1))
    assert not sol.success and sol.status == "Not_Enough_Degrees_Of_Freedom"
    assert sol.stats.iterations == 0
    assert re.search(r"^ipopt was not started: the NLP has \d+ equality constraints but only "
                     r"\d+ free variables \(over-constrained\); raise `N` \(now 1\)", sol.message)
