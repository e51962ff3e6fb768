"""Shared plumbing of the example scripts: the ``--out`` option and the output folder.

Figures go to ``out/<example name>/`` under the repository root by default; the environment
variable ``OCPKIT_OUT`` moves the base folder (``$OCPKIT_OUT/<example name>/``) and ``--out``
names the folder itself.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence
from pathlib import Path

from matplotlib.figure import Figure

__all__ = ["parser", "output_dir", "save_figure", "parse", "print_final_states"]

REPO = Path(__file__).resolve().parent.parent


def parser(description: str) -> argparse.ArgumentParser:
    """An argument parser with the examples' common ``--out`` option."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--out", type=Path, default=None,
                   help="folder for the figures (default: out/<example name>/)")
    return p


def output_dir(name: str, out: str | os.PathLike | None = None) -> Path:
    """The folder for example `name`'s files, created if missing."""
    if out is None:
        base = Path(os.environ.get("OCPKIT_OUT") or REPO / "out")
        out = base / name
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def save_figure(fig: Figure, folder: Path, filename: str) -> Path:
    """Save `fig` as `folder/filename` and return the path."""
    path = folder / filename
    fig.savefig(path, dpi=120)
    return path


def parse(p: argparse.ArgumentParser, argv: Sequence[str] | None) -> argparse.Namespace:
    """Parse `argv` (None: no arguments, so that ``main()`` from a test ignores pytest's)."""
    return p.parse_args([] if argv is None else list(argv))


def print_final_states(prefix: str, states: str, nominal_final, final, rollouts: int,
                       seed_note: str) -> None:
    """Print the noise-free final state and the mean and std of the noisy final states.

    `final` has shape (rollouts, nx); `states` names the components, ``"x, y, th"`` say.
    """
    print(f"{prefix}noise-free final state ({states}): {nominal_final}")
    print(f"{prefix}noisy final state over {rollouts} rollouts ({seed_note}):")
    print(f"  mean {final.mean(axis=0)}")
    print(f"  std  {final.std(axis=0)}")
