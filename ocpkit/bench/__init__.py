"""Problem library with reference optima, and the study runner for transcription choices.

>>> from ocpkit.bench import grid_study, write_report
>>> study = grid_study(["block-move", "brachistochrone"], ["ms-rk4", "dc-radau3"], [20, 50])
>>> records = study.run("out/bench", progress=None)   # resumable: finished cases are skipped
>>> sum(r["success"] for r in records), len(records)
(8, 8)
>>> sorted(write_report(records, "out/bench"))         # results.md, results.csv, figures
['csv', 'markdown', 'pareto', 'success', 'time_vs_N']

`problems()` lists the built-in problems; a user `Problem` goes into a `Study` next to them.
Cases run in fresh worker processes with a time limit (`LocalExecutor`), or on Dask
(``scheduler="tcp://..."`` or a ``dask.distributed.Client``; the ``ocpkit[dask]`` extra).
"""

from .executors import (
    CaseTimeout,
    DaskExecutor,
    LocalExecutor,
    WorkerCrashed,
    WorkerError,
    make_executor,
    run_isolated,
)
from .problems import Problem, Reference, get_problem, problems, resolve_problems
from .report import markdown_table, table_rows, write_csv, write_report
from .specs import grid, make_transcription, method_label, normalize_spec, parse_method
from .store import ResultStore
from .study import Case, Progress, Study, case_key, grid_study, run_case

__all__ = [
    "Problem",
    "Reference",
    "problems",
    "get_problem",
    "resolve_problems",
    "Study",
    "Case",
    "grid_study",
    "run_case",
    "case_key",
    "Progress",
    "ResultStore",
    "grid",
    "normalize_spec",
    "method_label",
    "parse_method",
    "make_transcription",
    "LocalExecutor",
    "DaskExecutor",
    "make_executor",
    "run_isolated",
    "WorkerCrashed",
    "CaseTimeout",
    "WorkerError",
    "markdown_table",
    "table_rows",
    "write_csv",
    "write_report",
]
