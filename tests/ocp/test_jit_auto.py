"""``jit="auto"``: the first solve runs interpreted while a detached child compiles; later
solves switch to the library, with the same iterations and optimum; a cached problem is
compiled from its first solve; no compiler means one warning; bad values are refused.
"""

from __future__ import annotations

import contextlib
import os
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from ocpkit._casadi import background
from ocpkit._casadi import jit as jitmod
from ocpkit.controllers import MPC
from ocpkit.controllers.rti import RealTimeIteration
from ocpkit.errors import OptionError
from ocpkit.ocp import MultipleShooting
from ocpkit.ocp.nlp import autojit

from .conftest import build_p1

N = 8
COMPILE_S = 120.0  # the test waits for the child (the solves never do)
needs_cc = pytest.mark.skipif(jitmod.find_compiler() is None, reason="no C compiler")


@pytest.fixture
def auto(tmp_path, monkeypatch):
    """jit="auto" on (the suite turns it off), a private tmp cache, and small NLPs compiled."""
    folder = tmp_path / "jit"
    monkeypatch.setenv("OCPKIT_JIT_CACHE", str(folder))
    monkeypatch.setenv("OCPKIT_JIT", "on")
    monkeypatch.setattr(autojit, "MIN_VARIABLES", 0)
    return folder


def _tr():
    return MultipleShooting(N=N, integrator="euler")


@contextlib.contextmanager
def _strict():
    """No fallback warning expected."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        yield


def _zombie_children() -> list[str]:
    """The pids of this process's children that have exited and not been reaped."""
    out = []
    for task in Path("/proc/self/task").iterdir():
        for pid in (task / "children").read_text().split():
            with contextlib.suppress(OSError):
                if Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z":
                    out.append(pid)
    return out


@needs_cc
def test_the_switch_keeps_iterations_and_optimum(auto):
    ocp = build_p1(1.0)
    nlp = ocp.build(_tr())
    assert nlp.compiling is not None and not nlp.compiling.started  # nothing at build
    first = ocp.solve(_tr())
    assert isinstance(nlp.source, dict)  # interpreted
    job = nlp.compiling.job
    assert job is not None and job.forked == 0  # a single solve never compiles
    for _ in range(autojit.LAUNCH_AT - 2):  # a few solves never compile
        second = ocp.solve(_tr())
    assert job.forked == 0
    ocp.solve(_tr())
    assert isinstance(nlp.source, dict)
    assert job.forked == 1 and job.lock.exists()  # from the LAUNCH_AT-th solve: a child compiles
    assert job.wait(COMPILE_S) is not None
    third = ocp.solve(_tr())
    assert isinstance(nlp.source, str) and nlp.compiling is None  # switched
    plain = build_p1(1.0).solve(_tr(), jit=False)
    for sol in (first, second, third):
        assert sol.success
        assert sol.stats.iterations == plain.stats.iterations
        assert sol.cost == pytest.approx(plain.cost, rel=1e-10)
        np.testing.assert_allclose(sol.x, plain.x, atol=1e-9)
        np.testing.assert_allclose(sol.u, plain.u, atol=1e-9)
    assert not job.lock.exists()
    assert not _zombie_children()
    assert (auto.stat().st_mode & 0o777) == 0o700
    (lib,) = auto.glob("*.so")
    assert jitmod.verified(lib)


@needs_cc
def test_a_cached_problem_is_compiled_from_its_first_solve(auto):
    ocp = build_p1(1.0)
    ocp.solve(_tr())
    assert ocp.build(_tr()).compiling.job.wait(COMPILE_S) is not None
    (lib,) = auto.glob("*.so")
    stamp = lib.stat().st_mtime_ns
    other = build_p1(1.0)  # a new build of the same problem (another process, say)
    with _strict():
        sol = other.solve(_tr())
    nlp = other.build(_tr())
    assert isinstance(nlp.source, str) and nlp.compiling is None
    assert sol.cost == pytest.approx(ocp.solve(_tr()).cost, rel=1e-10)
    assert lib.stat().st_mtime_ns == stamp and len(list(auto.glob("*.so"))) == 1
    # jit=True finds the same library (named by its C code) and compiles nothing
    with _strict():
        build_p1(1.0).solve(_tr(), jit=True)
    assert lib.stat().st_mtime_ns == stamp and len(list(auto.glob("*.so"))) == 1


@pytest.mark.slow  # compiles in the background: the default suite has enough of it
@needs_cc
def test_the_key_is_the_expressions_not_the_numbers(auto):
    a, b, c = build_p1(1.0), build_p1(2.0), build_p1(1.0)
    a.solve(_tr())
    b.solve(_tr())  # another weight: a parameter value, the same expressions
    c.solve(MultipleShooting(N=N + 1, integrator="euler"))  # other expressions
    for ocp, tr in ((a, _tr()), (b, _tr()), (c, MultipleShooting(N=N + 1, integrator="euler"))):
        assert ocp.build(tr).compiling.job.wait(COMPILE_S) is not None
    assert len(list(auto.glob("*.ref"))) == 2 and len(list(auto.glob("*.so"))) == 2
    for alpha, ocp in ((1.0, a), (2.0, b)):
        sol = ocp.solve(_tr())
        assert isinstance(ocp.build(_tr()).source, str)
        assert sol.cost == pytest.approx(build_p1(alpha).solve(_tr(), jit=False).cost,
                                         rel=1e-10)
    assert a.solve(_tr()).cost != pytest.approx(b.solve(_tr()).cost, rel=1e-6)


@pytest.mark.slow  # compiles in the background: the default suite has enough of it
@needs_cc
def test_one_compile_per_key_at_a_time(auto):
    ocp = build_p1(1.0)
    nlp = ocp.build(_tr())
    for _ in range(autojit.LAUNCH_AT):
        ocp.solve(_tr())
    first = nlp.compiling.job
    assert first.forked == 1 and first.lock.exists()
    second = background.BackgroundCompile.start(autojit.solver_key(nlp), nlp.solver.name(),
                                                lambda: b"never called: the lock is held")
    assert second is not None and second.ref == first.ref
    assert second.forked == 0  # the lock is held: no second compiler
    assert first.wait(COMPILE_S) is not None
    assert second.wait(COMPILE_S) is not None  # it finds the one library
    assert len(list(auto.glob("*.so"))) == 1


def test_a_stale_lock_is_taken_over(auto):
    job = background.BackgroundCompile(auto, auto / "x.ref", None, "x", "cc")
    auto.mkdir(mode=0o700)
    job.lock.write_text("999999999")  # no such process
    assert job._stale()
    job.lock.write_text(str(os.getpid()))  # alive
    assert not job._stale()
    old = background.time.time() - background.LOCK_STALE_S - 1
    os.utime(job.lock, (old, old))
    assert job._stale()


def test_no_compiler_warns_once_and_solves_interpreted(auto, monkeypatch):
    monkeypatch.setattr(jitmod, "find_compiler", lambda: None)
    background.warn_once.cache_clear()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sols = [build_p1(1.0).solve(_tr()) for _ in range(2)]
        sols.append(build_p1(2.0).solve(_tr()))
    background.warn_once.cache_clear()
    messages = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
    assert len(messages) == 1 and "no C compiler" in messages[0]
    plain = build_p1(1.0).solve(_tr(), jit=False)
    assert all(s.success for s in sols)
    assert sols[0].cost == pytest.approx(plain.cost, rel=1e-12)
    assert not auto.exists() or not list(auto.glob("*.so"))


def test_off_and_small_nlps_never_compile(tmp_path, monkeypatch):
    monkeypatch.setenv("OCPKIT_JIT_CACHE", str(tmp_path / "jit"))
    monkeypatch.setenv("OCPKIT_JIT", "off")
    ocp = build_p1(1.0)
    ocp.solve(_tr())
    assert ocp.build(_tr()).compiling is None
    assert ocp.build(_tr()) is ocp.build(_tr(), jit=False)  # "auto" is False when off
    monkeypatch.setenv("OCPKIT_JIT", "on")  # on, but below MIN_VARIABLES
    small = build_p1(1.0)
    nlp = small.build(_tr())
    assert nlp.maps.nw < autojit.MIN_VARIABLES
    small.solve(_tr())
    assert nlp.compiling is None and isinstance(nlp.source, dict)
    assert not (tmp_path / "jit").exists()


@needs_cc
def test_mpc_replans_switch_to_the_compiled_library(auto):
    ocp = build_p1(1.0, horizon=20.0)
    mpc = MPC(ocp, _tr(), sampling_time=2.5)
    ref = MPC(build_p1(1.0, horizon=20.0), _tr(), sampling_time=2.5, jit=False)
    x = np.array([0.0, 0.0, 0.0])
    u0 = mpc(0.0, x)
    assert mpc.nlp.compiling is not None
    assert mpc.nlp.compiling.job.wait(COMPILE_S) is not None
    us = [u0, mpc(2.5, x + 0.1), mpc(5.0, x + 0.2)]
    assert isinstance(mpc.nlp.source, str) and mpc.nlp.compiling is None
    refs = [ref(0.0, x), ref(2.5, x + 0.1), ref(5.0, x + 0.2)]
    np.testing.assert_allclose(us, refs, atol=1e-9)
    assert [s.iterations for s in mpc.stats] == [s.iterations for s in ref.stats]


BAD = [("no", OptionError), ("on", OptionError), (1, OptionError), (None, OptionError),
       ("AUTO", OptionError)]


@pytest.mark.parametrize("value, error", BAD)
def test_a_bad_jit_value_is_refused(value, error):
    ocp = build_p1(1.0)
    for call in (lambda: ocp.solve(_tr(), jit=value), lambda: ocp.build(_tr(), jit=value),
                 lambda: MPC(build_p1(1.0, horizon=20.0), _tr(), sampling_time=2.5,
                             jit=value)):
        with pytest.raises(error, match=r"`jit` must be True, False or 'auto'"):
            call()
    assert ocp.n_builds == 0


@needs_cc
def test_a_real_time_step_switches_to_its_compiled_function(auto):
    w, p = ca.SX.sym("w", 3), ca.SX.sym("p", 1)
    f = (w[0] - 1) ** 2 + (w[1] - p[0]) ** 2 + 0.5 * w[0] * w[1] ** 2
    g = ca.vertcat(w[0] + w[1] ** 2 - w[2], w[0] * w[2])
    inputs = dict(x0=np.array([0.4, 0.6, 0.3]), p=np.array([2.0]), lam_x0=np.zeros(3),
                  lam_g0=np.zeros(2), lbx=np.array([-5, -1.5, -5.0]),
                  ubx=np.array([5, 1.5, 5.0]), lbg=np.array([0.5, 0.1]),
                  ubg=np.array([0.5, np.inf]))
    qrqp = {"print_iter": False, "print_header": False, "print_info": False}
    rti = RealTimeIteration(w, p, f, g, qpsol="qrqp", qpsol_options=qrqp, steps=3, jit="auto")
    plain = RealTimeIteration(w, p, f, g, qpsol="qrqp", qpsol_options=qrqp, steps=3)
    first, _ = rti(inputs)
    job = rti._auto
    assert isinstance(job, background.BackgroundCompile) and job.wait(COMPILE_S) is not None
    second, stats = rti(inputs)
    assert rti._auto is None and rti.fn is not plain.fn and rti.fn.class_name() != "MXFunction"
    ref, ref_stats = plain(inputs)
    assert stats == ref_stats
    for res in (first, second):
        for name in ("x", "lam_x", "lam_g", "f", "g"):
            np.testing.assert_allclose(res[name], ref[name], atol=1e-12, rtol=0)


@pytest.mark.slow  # compiles in the background: the default suite has enough of it
@needs_cc
def test_a_trajectory_switches_too(auto):
    from ocpkit.ocp import Trajectory

    traj = Trajectory([build_p1(1.0)])
    first = traj.solve(_tr())
    built = traj.build(_tr())
    assert built.nlp.compiling.job.wait(COMPILE_S) is not None
    second = traj.solve(_tr())
    assert isinstance(built.nlp.source, str) and built.nlp.compiling is None
    plain = Trajectory([build_p1(1.0)]).solve(_tr(), jit=False)
    for sol in (first, second):
        assert sol.success and sol.stats.iterations == plain.stats.iterations
        assert sol.cost == pytest.approx(plain.cost, rel=1e-10)
    with pytest.raises(OptionError, match=r"`jit`"):
        traj.solve(_tr(), jit="yes")


def _no_code() -> bytes:
    raise RuntimeError("'cvodes' does not support code generation")


@needs_cc
def test_a_failed_compile_is_noted_and_not_tried_again(auto):
    background.warn_once.cache_clear()
    job = background.BackgroundCompile.start(b"an NLP", "broken", _no_code)
    assert job is not None and job.forked == 1
    with pytest.warns(RuntimeWarning, match="could not be compiled.*code generation"):
        assert job.wait(COMPILE_S) is None and job.failed
    note = job.ref.with_suffix(".failed")
    assert "does not support code generation" in note.read_text()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = background.BackgroundCompile.start(b"an NLP", "broken", _no_code)
    background.warn_once.cache_clear()
    assert not caught  # one warning per process
    assert again.failed and again.forked == 0 and again.poll() is None
    assert not job.lock.exists() and not list(auto.glob("*.so"))
