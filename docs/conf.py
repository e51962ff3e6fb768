"""Sphinx configuration of the ocpkit documentation.

Build: ``python -m sphinx -W --keep-going -b html docs docs/_build/html`` (what `.ci/run`
runs; ``pip install -e ".[docs]"`` first). Warnings are errors, so a broken reference, a
missing figure or a docstring numpydoc cannot parse fails the build. The gallery is made at
build time by running the examples (`_gallery.py`).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
os.environ.setdefault("MPLBACKEND", "Agg")

import ocpkit  # noqa: E402
from _gallery import build_gallery  # noqa: E402

project = "ocpkit"
author = "the ocpkit developers"
copyright = "2026, the ocpkit developers"  # noqa: A001 - Sphinx's name
release = version = ocpkit.__version__

extensions = ["sphinx.ext.autodoc", "numpydoc", "myst_parser"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build"]
default_role = "py:obj"  # `Solution` in a docstring links to the object when it can

autodoc_default_options = {"members": True}
autodoc_typehints = "none"  # numpydoc's type lines say it, with shapes
autodoc_member_order = "bysource"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set[str] = set()

myst_heading_anchors = 3
html_theme = "furo"
html_title = f"ocpkit {release}"
html_static_path: list[str] = []


def setup(app):  # noqa: ANN001, ANN201 - Sphinx's hook
    app.connect("builder-inited", lambda app: build_gallery(HERE))
