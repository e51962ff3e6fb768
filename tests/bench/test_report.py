"""Reports: table rows, Markdown, CSV, success rates, the Pareto front and the figures."""

import csv
import json

import pytest

from ocpkit.bench import markdown_table, table_rows, write_csv, write_report
from ocpkit.bench.report import TIME_COLUMNS, pareto_front, success_rates
from ocpkit.bench.worker import RECORD_FIELDS


def _record(problem, method, N, solver="ipopt", success=True, objective=1.0, error=1e-3, time=0.01):
    r = dict.fromkeys(RECORD_FIELDS)
    r.update(key=f"{problem}{method}{N}{solver}", problem=problem, method=method, N=N,
             solver=solver,
             success=success, status="ok" if success else "crashed",
             objective=objective if success else None,
             objective_rel_error=error if success else None, solve_time=time if success else None,
             solve_time_iqr=0.001 if success else None, iterations=7 if success else None,
             transcription={"method": method[:2], "N": N},
             reason=None if success else "worker died")
    return r


RECORDS = [
    _record("b", "ms-rk4", 50, time=0.02, error=1e-6),
    _record("b", "ms-rk4", 10, time=0.005, error=1e-3),
    _record("a", "dc-radau3", 20, objective=12.000000001234, error=1e-12, time=0.03),
    _record("a", "ms-euler", 20, solver="fatrop", success=False),
    _record("a", "ms-euler", 100, time=0.1, error=5e-4),
]


def test_rows_are_sorted_and_formatted():
    rows = table_rows(RECORDS)
    assert [(r["problem"], r["method"], r["N"]) for r in rows] == [
        ("a", "dc-radau3", "20"), ("a", "ms-euler", "20"), ("a", "ms-euler", "100"),
        ("b", "ms-rk4", "10"), ("b", "ms-rk4", "50"),
    ]
    assert (rows[0]["objective"], rows[0]["rel. error"], rows[0]["solve [ms]"]) == (
        "12", "1.0e-12", "30")
    assert rows[1]["status"] == "crashed" and rows[1]["objective"] == ""
    assert set(TIME_COLUMNS) <= set(rows[0]) and not set(TIME_COLUMNS) & set(
        table_rows(RECORDS, times=False)[0])


def test_markdown_table_shape():
    md = markdown_table(RECORDS).splitlines()
    assert len(md) == 2 + len(RECORDS)
    assert md[0].startswith("| problem | method | N | solver | status | objective |")
    assert all(line.count("|") == md[0].count("|") for line in md)
    assert markdown_table([]) == "(no results)\n"


def test_csv_round_trip(tmp_path):
    path = write_csv(RECORDS, tmp_path / "r.csv")
    rows = list(csv.DictReader(open(path)))
    assert list(rows[0]) == list(RECORD_FIELDS)
    assert float(rows[0]["objective"]) == 12.000000001234
    assert json.loads(rows[0]["transcription"]) == {"method": "dc", "N": 20}
    assert rows[1]["objective"] == "" and rows[1]["success"] == "False"


def test_success_rates_per_method_and_solver():
    assert success_rates(RECORDS) == {
        "dc-radau3 ipopt": (1, 1), "ms-euler fatrop": (0, 1), "ms-euler ipopt": (1, 1),
        "ms-rk4 ipopt": (2, 2),
    }


@pytest.mark.parametrize(
    "points, front",
    [
        ([(1, 1e-3), (2, 1e-6), (3, 1e-4), (0.5, 1e-2)], [(0.5, 1e-2), (1, 1e-3), (2, 1e-6)]),
        ([(1, 1e-3), (1, 1e-3)], [(1, 1e-3)]),
        ([(2, 1e-9), (1, 1e-9)], [(1, 1e-9)]),
        ([], []),
    ],
)
def test_pareto_front(points, front):
    assert pareto_front(points) == front


def test_write_report_files(tmp_path):
    paths = write_report(RECORDS, tmp_path)
    assert set(paths) == {"markdown", "csv", "pareto", "time_vs_N", "success"}
    for key in ("pareto", "time_vs_N", "success"):
        data = paths[key].read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    md = paths["markdown"].read_text()
    assert "5 cases, 4 solved" in md and "| ms-rk4 ipopt | 2/2 |" in md
    assert "- a ms-euler N=20 fatrop: crashed: worker died" in md
    assert "![Pareto: solve time against objective error](pareto.png)" in md
    only_tables = write_report(RECORDS, tmp_path / "t", figures=False)
    assert set(only_tables) == {"markdown", "csv"}
