"""Test configuration: headless matplotlib, shared fixtures."""

import matplotlib

matplotlib.use("Agg")

import importlib.util
import os
import sys
from pathlib import Path

import pytest

# jit="auto" (the default) compiles in the background: not in the default suite, whose
# thousands of small solves on 2 cores must not spawn compilers (and whose subprocesses,
# the examples and the CLI, inherit this). tests/ocp/test_jit_auto.py opts in.
os.environ["OCPKIT_JIT"] = "off"

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _import_example(name: str):
    """Import ``examples/<name>.py`` as a module (its folder on sys.path while it loads)."""
    sys.path.insert(0, str(EXAMPLES))
    try:
        spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(EXAMPLES))
    return module


@pytest.fixture(scope="session")
def import_example():
    """``import_example("03_unicycle_obstacle")`` -> the example's module."""
    return _import_example


@pytest.fixture
def processes_before() -> set[int]:
    """The test process's descendants when a test starts (a Dask test's multiprocessing
    resource tracker, say, lives on for the session): a test asserting that it leaves no
    process behind compares against these.
    """
    from ocpkit._proctree import descendants

    return set(descendants(os.getpid()))
