"""Horizons: a fixed final time or a free one (`FreeTime`), as small value objects."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...errors import OCPDefinitionError

__all__ = ["FixedTime", "FreeTime", "as_horizon"]


@dataclass(frozen=True)
class FixedTime:
    """A fixed final time.

    Parameters
    ----------
    tf : float
        Final time, > 0.
    """

    tf: float

    def __post_init__(self) -> None:
        _finite_positive(self.tf, "tf")
        object.__setattr__(self, "tf", float(self.tf))

    free = False

    @property
    def guess(self) -> float:
        """The final time (a fixed horizon is its own guess)."""
        return float(self.tf)

    @property
    def lower(self) -> float:
        """The lower bound of the final time: `tf` itself."""
        return float(self.tf)

    @property
    def upper(self) -> float:
        """The upper bound of the final time: `tf` itself."""
        return float(self.tf)


@dataclass(frozen=True)
class FreeTime:
    """A free final time, a decision variable of the NLP.

    Parameters
    ----------
    guess : float
        Initial guess of the final time, > 0.
    lower : float, optional
        Lower bound, >= 0 (default 0).
    upper : float, optional
        Upper bound (default inf), > `lower`.
    """

    guess: float
    lower: float = 0.0
    upper: float = math.inf

    free = True

    def __post_init__(self) -> None:
        _finite_positive(self.guess, "guess")
        for name in ("lower", "upper"):
            _number(getattr(self, name), name)
        object.__setattr__(self, "guess", float(self.guess))
        object.__setattr__(self, "lower", float(self.lower))
        object.__setattr__(self, "upper", float(self.upper))
        lo, hi = float(self.lower), float(self.upper)
        if math.isnan(hi):
            raise OCPDefinitionError(f"FreeTime `upper` must not be NaN, got {self.upper!r}")
        if not math.isfinite(lo) or lo < 0:
            raise OCPDefinitionError(
                f"FreeTime `lower` must be finite and >= 0, got {self.lower!r}")
        if not hi > lo:
            raise OCPDefinitionError(
                f"FreeTime `upper` must be > `lower`, got lower={lo}, upper={hi}"
            )
        if not lo <= float(self.guess) <= hi:
            raise OCPDefinitionError(
                f"FreeTime `guess` must lie in [lower, upper] = [{lo}, {hi}], got {self.guess}"
            )


def _number(value: float, name: str) -> float:
    """`value` as a float; strings and booleans are not numbers here."""
    if isinstance(value, (str, bytes, bool)) or value is None:
        raise OCPDefinitionError(f"`{name}` must be a number, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise OCPDefinitionError(f"`{name}` must be a number, got {value!r}") from None


def _finite_positive(value: float, name: str) -> None:
    _number(value, name)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise OCPDefinitionError(f"`{name}` must be a number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise OCPDefinitionError(f"`{name}` must be finite and > 0, got {value!r}")


def as_horizon(horizon: float | FixedTime | FreeTime) -> FixedTime | FreeTime:
    """Turn the `horizon` argument of `OCP` into a `FixedTime` or `FreeTime`."""
    if isinstance(horizon, (FixedTime, FreeTime)):
        return horizon
    if isinstance(horizon, bool) or not isinstance(horizon, (int, float)):
        raise OCPDefinitionError(
            f"`horizon` must be a float (fixed final time) or FreeTime(guess), got {horizon!r}"
        )
    return FixedTime(float(horizon))
