"""Isolated execution: results, exceptions, crashes and time limits of child processes."""

import os
import time

import pytest

from ocpkit.bench import (
    CaseTimeout,
    LocalExecutor,
    WorkerCrashed,
    WorkerError,
    make_executor,
    run_isolated,
)


def _double_with_env(a):
    env = os.environ
    return 2 * a, os.getpid(), env.get("OPENBLAS_NUM_THREADS"), env.get("OCPKIT_TEST_VAR")


def _crash():
    print("last words", flush=True)
    os._exit(3)


def _hang():
    time.sleep(60)


def _raise():
    raise KeyError("missing thing")


def test_result_comes_back_from_another_process_with_blas_pinned():
    value, pid, blas, var = run_isolated(_double_with_env, (21,), env={"OCPKIT_TEST_VAR": "x"})
    assert value == 42 and pid != os.getpid() and var == "x"
    assert blas == os.environ.get("OPENBLAS_NUM_THREADS", "1")


def test_crash_is_reported_with_exit_code_and_output():
    with pytest.raises(WorkerCrashed, match=r"exit code 3.*last words"):
        run_isolated(_crash)


def test_timeout_kills_the_child():
    t0 = time.perf_counter()
    with pytest.raises(CaseTimeout, match="time limit of 1 s"):
        run_isolated(_hang, timeout=1.0)
    assert time.perf_counter() - t0 < 5.0


def test_exception_in_child_names_its_type():
    with pytest.raises(WorkerError, match="builtins.KeyError: 'missing thing'") as info:
        run_isolated(_raise)
    assert "_raise" in info.value.remote_traceback


def test_bad_timeout():
    with pytest.raises(ValueError, match="`timeout` must be > 0"):
        run_isolated(_raise, timeout=0)


def test_local_executor_survives_crashes_and_runs_jobs_at_once():
    with LocalExecutor(jobs=2) as ex:
        futures = [ex.submit(run_isolated, _crash)] + [
            ex.submit(run_isolated, _double_with_env, (i,)) for i in range(3)]
        done = list(ex.as_completed(futures))
    assert len(done) == 4
    assert isinstance(futures[0].exception(), WorkerCrashed)
    assert [f.result()[0] for f in futures[1:]] == [0, 2, 4]
    assert len({f.result()[1] for f in futures[1:]}) == 3  # a fresh process per call


def test_make_executor_and_argument_errors():
    assert isinstance(make_executor(2), LocalExecutor)
    with pytest.raises(ValueError, match="`jobs` must be >= 1"):
        LocalExecutor(0)
    pytest.importorskip("distributed")
    from ocpkit.bench import DaskExecutor

    with pytest.raises(TypeError, match="`client` must be a scheduler address"):
        DaskExecutor(3)
