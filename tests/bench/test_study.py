"""Studies end to end: recorded fields against independent computations, resume after a
kill, crashing and hanging cases, and the same table on a Dask cluster.
"""

import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _bench_helpers import CRASHING, HANGING

from ocpkit import ocp as ocp_module
from ocpkit.bench import (
    ResultStore,
    Study,
    case_key,
    grid_study,
    make_transcription,
    problems,
    table_rows,
)
from ocpkit.bench.study import RECORD_FIELDS

HELPERS = str(Path(__file__).parent)
PROBLEMS = ["block-move", "di-min-time"]
THIRD = "dc-radau3" if hasattr(ocp_module, "DirectCollocation") else "ms-rk4x2"
METHODS = ["ms-euler", "ms-rk4", THIRD]
MESHES = [10, 20]
REPEATS = 2


def _small_study(**kw):
    return grid_study(PROBLEMS, METHODS, MESHES, repeats=REPEATS, timeout=60, **kw)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("small")
    study = _small_study()
    t0 = time.perf_counter()
    records = study.run(out, jobs=2, progress=None)
    return study, records, out, time.perf_counter() - t0


def _block_move_discrete_optimum(N, method):
    # min h sum u_k^2 subject to the exact end state of the piecewise-constant-u recursion:
    # a least-norm problem. Euler: pos_N = h^2 sum (N-1-k) u_k; RK4 (exact for this system):
    # pos_N = h^2/2 sum (2(N-k)-1) u_k; both: vel_N = h sum u_k.
    h, k = 1.0 / N, np.arange(N)
    pos = h * h * (N - 1 - k) if method == "ms-euler" else h * h / 2 * (2 * (N - k) - 1)
    A = np.vstack([pos, h * np.ones(N)])
    u = A.T @ np.linalg.solve(A @ A.T, [1.0, 0.0])
    return h * u @ u


def test_small_study_records_every_field_right(small):
    study, records, out, _ = small
    assert len(records) == 2 * 3 * 2
    assert len({r["key"] for r in records}) == 12
    lib = problems()
    for case, r in zip(study.cases(), records):
        assert set(r) == set(RECORD_FIELDS)
        assert r["key"] == case.key == case_key(case.identity())
        assert (r["problem"], r["method"], r["N"], r["repeats"]) == (
            case.problem.name, case.method, case.spec["N"], REPEATS)
        assert r["success"] and r["status"] == "ok" and r["reason"] is None, r
        # objective against theory: the discrete optimum where it is known, else the continuous one
        N, method = r["N"], r["method"]
        if r["problem"] == "block-move":
            scheme = "ms-euler" if method == "ms-euler" else "ms-rk4"
            discrete = _block_move_discrete_optimum(N, scheme)
            if method.startswith("ms"):
                assert r["objective"] == pytest.approx(discrete, rel=1e-7)
            else:  # collocation: 12 with polynomial controls, RK4's with piecewise-constant ones
                assert min(abs(r["objective"] - v) for v in (12.0, discrete)) < 1e-6
            assert r["tf"] == 1.0 and r["reference_objective"] == 12.0
        else:  # bang-bang with the switch on a node: tf = 2 exactly for even N
            assert r["objective"] == pytest.approx(2.0, rel=1e-6)
            assert r["tf"] == pytest.approx(2.0, rel=1e-6)
        assert r["reference_kind"] == "continuous"
        assert r["objective_error"] == pytest.approx(
            abs(r["objective"] - r["reference_objective"]), abs=1e-15)
        assert r["objective_rel_error"] == pytest.approx(
            r["objective_error"] / r["reference_objective"])
        assert r["tf_error"] == pytest.approx(abs(r["tf"] - r["reference_tf"]), abs=1e-15)
        # sizes against the NLP, solved here in this process
        problem = lib[r["problem"]]
        sol = problem.build().solve(make_transcription(r["transcription"]), case.solver,
                                    guess=problem.initial_guess(r["transcription"]))
        free_tf = r["problem"] == "di-min-time"
        if method.startswith("ms"):
            assert r["n_variables"] == (N + 1) * 2 + N * 1 + free_tf
        for field in ("n_variables", "n_constraints", "nnz_jacobian", "nnz_hessian", "iterations"):
            assert r[field] == getattr(sol.stats, field), field
        assert r["objective"] == pytest.approx(sol.cost, rel=1e-10)
        # times positive and consistent
        times = r["solve_times"]
        assert len(times) == REPEATS == len(r["wall_times"])
        assert 0 < r["solve_time_min"] <= r["solve_time"] <= r["solve_time_max"]
        assert r["solve_time_min"] == min(times) and r["solve_time_max"] == max(times)
        assert r["solve_time"] == pytest.approx(float(np.median(times)))
        assert 0 <= r["solve_time_iqr"] <= r["solve_time_max"] - r["solve_time_min"] + 1e-15
        assert all(w >= t for w, t in zip(r["wall_times"], times))
        assert r["build_time"] > 0 and r["define_time"] > 0
        assert r["worker_time"] >= r["define_time"] + sum(r["wall_times"])
        assert 20 < r["peak_rss_mb"] < 4000 and r["pid"] != os.getpid()
        assert r["objective_spread"] == pytest.approx(0.0, abs=1e-12)  # repeats solve the same NLP
        if hasattr(sol, "resimulate"):
            sol.resimulate()
            assert r["resim"] == sol.stats.resim
            assert r["resim_defect"] == pytest.approx(
                sol.stats.resim["node_error"], rel=1e-6, abs=1e-12)
            if method.startswith("ms-rk4"):  # RK4 is exact for the double integrator
                assert r["resim_defect"] < 1e-7
            elif method == "ms-euler":  # Euler drops h^2/2 u per step: an O(h) error
                assert r["resim_defect"] > 1e-3
        else:
            assert r["resim_defect"] is None and r["resim_error"] is None


def test_rerun_of_a_finished_study_runs_nothing(small):
    study, records, out, _ = small
    stream = io.StringIO()
    again = study.run(out, progress=stream)
    assert again == records
    assert "12 case(s) already in the result file" in stream.getvalue()
    assert len(ResultStore(out).path.read_text().splitlines()) == 12


_KILLABLE = """
import sys
sys.path[:0] = [{helpers!r}]
from _bench_helpers import slow_runner
from ocpkit.bench import grid_study
study = grid_study({problems!r}, {methods!r}, {meshes!r}, repeats={repeats}, timeout=60)
study.run({out!r}, jobs=1, runner=slow_runner, progress=None)
"""


def test_killed_study_resumes_with_only_the_missing_cases(tmp_path):
    out = tmp_path / "killed"
    path = ResultStore(out).path
    script = _KILLABLE.format(helpers=HELPERS, problems=PROBLEMS, methods=METHODS, meshes=MESHES,
                              repeats=REPEATS, out=str(out))
    proc = subprocess.Popen([sys.executable, "-c", script])
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not path.exists()
                                           or len(path.read_text().splitlines()) < 3):
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    before = path.read_text().splitlines()
    assert 3 <= len(before) < 12, "the study must be killed midway"
    stream = io.StringIO()
    records = _small_study().run(out, jobs=2, progress=stream)
    lines = path.read_text().splitlines()
    assert lines[: len(before)] == before  # finished cases untouched
    assert len(lines) == 12  # each case once: only the missing ones ran
    assert sorted(json.loads(x)["key"] for x in lines) == sorted(
        c.key for c in _small_study().cases())
    assert f"{len(before)} case(s) already in the result file" in stream.getvalue()
    assert stream.getvalue().count("[bench] ") == 1 + 12 - len(before)
    assert all(r["success"] for r in records)


def test_crash_timeout_and_unsupported_cases_are_failures_with_reasons(tmp_path):
    specs = [{"method": "ms", "integrator": "rk4", "N": 10},
             {"method": "ms", "integrator": "nope", "N": 10}]
    study = Study(["block-move", CRASHING, HANGING], specs, repeats=1, timeout=4.0)
    t0 = time.perf_counter()
    records = {(r["problem"], r["transcription"]["integrator"]): r for r in study.run(
        tmp_path, jobs=2, progress=None)}
    assert time.perf_counter() - t0 < 30
    assert len(records) == 6
    assert records[("block-move", "rk4")]["success"]
    assert records[("block-move", "rk4")]["objective"] == pytest.approx(
        _block_move_discrete_optimum(10, "ms-rk4"))
    bad = records[("block-move", "nope")]
    assert (bad["success"], bad["status"]) == (False, "error") and "nope" in bad["reason"]
    for integrator in ("rk4", "nope"):
        crash = records[("crashing", integrator)]
        assert (crash["success"], crash["status"]) == (False, "crashed")
        assert "exit code 13" in crash["reason"]
        hang = records[("hanging", integrator)]
        assert (hang["success"], hang["status"]) == (False, "timeout")
        assert "time limit of 4 s" in hang["reason"]
    assert {c.problem.name for c in study.pending(ResultStore(tmp_path), retry_failed=True)} == {
        "crashing", "hanging", "block-move"}
    assert len(study.pending(ResultStore(tmp_path), retry_failed=True)) == 5
    assert study.pending(ResultStore(tmp_path)) == []


def test_study_argument_errors():
    with pytest.raises(ValueError, match="`repeats` must be >= 1"):
        Study(["block-move"], [{"method": "ms", "N": 5}], repeats=0)
    with pytest.raises(ValueError, match="`timeout` must be finite and > 0"):
        Study(["block-move"], [{"method": "ms", "N": 5}], timeout=-1)
    with pytest.raises(TypeError, match="sequence of specs"):
        Study(["block-move"], {"method": "ms", "N": 5})
    with pytest.raises(ValueError, match="`solver_options` names solvers not in `solvers`"):
        Study(["block-move"], [{"method": "ms", "N": 5}], solver_options={"fatrop": {}})
    with pytest.raises(ValueError, match="unknown problem"):
        Study(["nope"], [{"method": "ms", "N": 5}])


def test_dask_local_cluster_gives_the_same_table(small, tmp_path):
    distributed = pytest.importorskip("distributed")
    study, records, _, _ = small
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            on_dask = study.run(tmp_path, scheduler=client, progress=None)
            crashed = Study([CRASHING], [{"method": "ms", "N": 4}], repeats=1).run(
                tmp_path / "c", scheduler=client, progress=None)
    assert table_rows(on_dask, times=False) == table_rows(records, times=False)
    assert [r["key"] for r in on_dask] == [r["key"] for r in records]
    assert crashed[0]["status"] == "crashed" and "exit code 13" in crashed[0]["reason"]
