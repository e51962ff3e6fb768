"""Where benchmark cases run: one fresh child process per case, on local threads or on Dask.

The machinery is generic (the multi-start search runs on it too) and lives in
`ocpkit._parallel`, below every other layer; this module keeps its names for the harness.
"""

from .._parallel import (
    THREAD_ENV,
    CaseTimeout,
    DaskExecutor,
    Executor,
    LocalExecutor,
    WorkerCrashed,
    WorkerError,
    make_executor,
    run_isolated,
)

__all__ = [
    "WorkerCrashed",
    "CaseTimeout",
    "WorkerError",
    "run_isolated",
    "Executor",
    "LocalExecutor",
    "DaskExecutor",
    "make_executor",
    "THREAD_ENV",
]
