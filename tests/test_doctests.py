"""The examples in ocpkit's docstrings run and print what they show (``>>>`` lines)."""

import doctest
import importlib
import pkgutil

import pytest

import ocpkit


def _modules_with_examples() -> list[str]:
    names = ["ocpkit"] + [m.name for m in pkgutil.walk_packages(ocpkit.__path__, "ocpkit.")
                          if not m.name.endswith("__main__")]  # importing it runs the CLI
    out = []
    for name in names:
        finder = doctest.DocTestFinder()
        module = importlib.import_module(name)
        if any(t.examples for t in finder.find(module, name)):
            out.append(name)
    return out


MODULES = _modules_with_examples()


def test_there_are_docstring_examples():
    assert {"ocpkit", "ocpkit.bench", "ocpkit.controllers.simulate",
            "ocpkit.dynamics.rollout"} <= set(MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # examples that write files write them here
    monkeypatch.setenv("MPLBACKEND", "Agg")
    result = doctest.testmod(importlib.import_module(name), verbose=False, report=True,
                             optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples in {name} failed"
