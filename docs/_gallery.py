"""The example gallery: run each example script, keep its figures and what it prints.

`build_gallery` writes ``gallery/<example>.md`` (the script's docstring, its printed
numbers, its figures and its source) and ``gallery/index.md`` under the docs folder; Sphinx
then builds them like any page. ``gallery/`` is generated, not committed.
"""

from __future__ import annotations

import contextlib
import io
import runpy
import sys
from pathlib import Path

EXAMPLES = ("01_turtlebot_rollouts", "02_double_integrator_rollouts",
            "03_unicycle_obstacle", "04_quadrotor_gain_scheduling")


def _title_and_text(path: Path) -> tuple[str, str]:
    doc = (runpy.run_path(str(path), run_name="ocpkit_docs").get("__doc__") or "").strip()
    first, _, rest = doc.partition("\n\n")  # the first paragraph is the title
    return " ".join(first.split()).rstrip("."), rest.strip()


def build_gallery(docs: Path) -> list[Path]:
    """Run the examples into ``docs/gallery/`` and write one page per example."""
    examples = docs.parent / "examples"
    out = docs / "gallery"
    out.mkdir(exist_ok=True)
    sys.path.insert(0, str(examples))
    pages = []
    for name in EXAMPLES:
        script = examples / f"{name}.py"
        folder = out / name
        module = runpy.run_path(str(script), run_name="ocpkit_docs")
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            module["main"](["--out", str(folder)])
        title, text = _title_and_text(script)
        figures = sorted(folder.glob("*.png"))
        lines = [f"# {title}", "", text.replace("``", "`"), "",
                 f"`python examples/{name}.py` prints:", "", "```text",
                 printed.getvalue().rstrip(), "```", ""]
        for fig in figures:
            lines += [f"![{fig.stem}]({name}/{fig.name})", ""]
        lines += ["## Source", "", f"```{{literalinclude}} ../../examples/{name}.py",
                  ":language: python", "```", ""]
        page = out / f"{name}.md"
        page.write_text("\n".join(lines), encoding="utf-8")
        pages.append(page)
    index = ["# Examples", "",
             "The reference problems, each run when the documentation is built: what it",
             "prints and the figures it saves.", "", "```{toctree}", ":maxdepth: 1", "",
             *EXAMPLES, "```", ""]
    (out / "index.md").write_text("\n".join(index), encoding="utf-8")
    return pages
