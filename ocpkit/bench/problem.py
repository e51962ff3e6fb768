"""`Problem` and `Reference`: a benchmark problem, its OCP factory and its reference optima.

A `Problem` builds its `OCP` through the public API only, so every problem runs under every
transcription, and says where its reference optimum comes from. Users write their own
problems the same way and pass them to `Study` next to the built-in ones.

How the objective error is defined. A `Reference` is either the optimum of the continuous
problem (``transcription=None``), against which every case is measured (the error is then
discretization plus solver error), or the optimum of one discretization (P1 and P3 were
published for forward-Euler multiple shooting with N = 50), against which only the cases of
that discretization are measured (the error is then the solver's alone). A case is compared
with the most specific references that apply to it, and among several local optima (P1's two
obstacle passages) with the one nearest to its objective; the record names the reference it
used. A case with no applicable reference gets no error.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Reference", "Problem"]


@dataclass(frozen=True)
class Reference:
    """A reference optimum of a problem and where it comes from.

    Parameters
    ----------
    objective : float
        Optimal objective value.
    source : str
        Where the value comes from (theory, a paper, a re-computation).
    tf : float, optional
        Optimal final time, when known.
    transcription : mapping, optional
        The transcription spec the value holds for (its keys must match a case's spec);
        None for the optimum of the continuous problem.
    label : str, optional
        Which local optimum this is ("right/SE passage").
    """

    objective: float
    source: str
    tf: float | None = None
    # a mapping is stored as its sorted items
    transcription: Mapping[str, Any] | tuple[tuple[str, Any], ...] | None = None
    label: str = ""

    def __post_init__(self) -> None:
        if isinstance(self.transcription, Mapping):
            object.__setattr__(self, "transcription", tuple(sorted(self.transcription.items())))
        if not math.isfinite(float(self.objective)):
            raise ValueError(f"`objective` must be finite, got {self.objective!r}")

    @property
    def continuous(self) -> bool:
        """True when this is the optimum of the continuous problem."""
        return self.transcription is None

    def applies_to(self, spec: Mapping[str, Any]) -> bool:
        """Whether a case with transcription `spec` is measured against this reference."""
        return self.transcription is None or all(
            spec.get(k) == v for k, v in dict(self.transcription).items())


@dataclass(frozen=True)
class Problem:
    """A benchmark problem: an OCP factory with its reference optima.

    Parameters
    ----------
    name : str
        Short unique name, used on the command line and in result files.
    description : str
        One line saying what the problem is.
    build : callable
        ``build() -> OCP``, a new problem statement each call. Must be picklable (a
        module-level function or a ``functools.partial`` of one) to run in worker processes.
    references : tuple of Reference
        Known optima; may be empty.
    features : tuple of str
        What the problem exercises ("free-time", "path-constraint", "bang-bang", ...).
    guess : callable, optional
        ``guess(spec) -> dict | None``: the default initial guess for a transcription spec
        (a dict with keys among "x", "u", "tf", as `OCP.solve` takes).
    """

    name: str
    description: str
    build: Callable[[], Any]
    references: tuple[Reference, ...] = ()
    features: tuple[str, ...] = ()
    guess: Callable[[Mapping[str, Any]], Mapping[str, Any] | None] | None = field(default=None)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"`name` must be a non-empty string, got {self.name!r}")
        if not callable(self.build):
            raise TypeError(f"`build` must be callable, got {type(self.build).__name__}")
        object.__setattr__(self, "references", tuple(self.references))
        object.__setattr__(self, "features", tuple(self.features))
        for ref in self.references:
            if not isinstance(ref, Reference):
                raise TypeError(f"`references` must hold Reference objects, got {ref!r}")

    def initial_guess(self, spec: Mapping[str, Any]) -> Mapping[str, Any] | None:
        """The default guess for transcription `spec`, or None for the solver's default."""
        return None if self.guess is None else self.guess(spec)

    def reference_for(
        self, spec: Mapping[str, Any], objective: float | None = None
    ) -> Reference | None:
        """The reference a case with transcription `spec` and `objective` is measured against.

        The most specific applicable references win (a discretization's own optimum before
        the continuous one); among them, the one whose objective is nearest to `objective`.
        """
        applicable = [r for r in self.references if r.applies_to(spec)]
        if not applicable:
            return None
        most = max(len(r.transcription or ()) for r in applicable)
        best = [r for r in applicable if len(r.transcription or ()) == most]
        if objective is None or not math.isfinite(objective):
            return best[0]
        return min(best, key=lambda r: abs(objective - r.objective))
