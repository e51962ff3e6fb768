"""The default `ocpkit bench` study, locally and on a Dask LocalCluster: the same table."""

import argparse
import json

import pytest

from ocpkit.bench import table_rows
from ocpkit.bench.cli import add_bench_arguments, run_bench


def _bench(argv, capsys):
    parser = add_bench_arguments(argparse.ArgumentParser(prog="ocpkit bench"))
    code = run_bench(parser.parse_args(argv + ["--json", "--no-figures", "--repeats", "1"]))
    assert code == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.slow
def test_default_study_gives_the_same_table_on_dask(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    local = _bench(["--out", str(tmp_path / "local")], capsys)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        on_dask = _bench(
            ["--out", str(tmp_path / "dask"), "--scheduler", cluster.scheduler_address], capsys)
    assert local["cases"] == on_dask["cases"] >= 64
    assert table_rows(on_dask["records"], times=False) == table_rows(local["records"], times=False)
    # every reference problem has a case within 1e-4 of its optimum (but the boundary-layer
    # problem, which needs refinement: `--refine`, tests/bench/test_hypersensitive.py)
    best = {}
    for r in local["records"]:
        if r["success"] and r["objective_rel_error"] is not None:
            best[r["problem"]] = min(best.get(r["problem"], 1.0), r["objective_rel_error"])
    assert len(best) == 14 and best.pop("hypersensitive") > 1e-4
    assert max(best.values()) < 1e-4, best
