"""Build hook: the wheel carries the example scripts as ``ocpkit/_examples/``.

``ocpkit demo`` runs the reference examples. In a checkout (and an editable install) they
are read from ``examples/``; a wheel has no ``examples/`` folder next to the package, so
`build_py` copies the scripts into the package it builds. Everything else is in
``pyproject.toml``.
"""

from pathlib import Path
import shutil

from setuptools import setup
from setuptools.command.build_py import build_py


class BuildPyWithExamples(build_py):
    """`build_py` that also copies ``examples/*.py`` into ``ocpkit/_examples/``."""

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return  # an editable install reads examples/ from the checkout
        source = Path(__file__).resolve().parent / "examples"
        target = Path(self.build_lib) / "ocpkit" / "_examples"
        target.mkdir(parents=True, exist_ok=True)
        for script in sorted(source.glob("*.py")):
            shutil.copy2(script, target / script.name)


setup(cmdclass={"build_py": BuildPyWithExamples})
