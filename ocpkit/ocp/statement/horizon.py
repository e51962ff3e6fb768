"""Horizons: a fixed final time, a free one (`FreeTime`) or a parameter (`ParametricTime`),
as small value objects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...errors import OCPDefinitionError

__all__ = ["FixedTime", "FreeTime", "ParametricTime", "as_horizon", "horizon_key"]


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


@dataclass(frozen=True)
class ParametricTime:
    """A fixed final time that is a parameter of the NLP: changed without a rebuild.

    ``OCP(model, horizon=ParametricTime("T", 10.0))`` declares the OCP parameter ``T``
    (scalar); ``ocp.set_parameter("T", 15.0)`` then solves the same NLP for another
    horizon (``sol.tf`` is the value). The horizon scales every interval, ``ocp.t``
    included, as a free final time does, but it is no decision variable.

    Parameters
    ----------
    name : str
        The parameter's name, an identifier (not the name of a state or control).
    value : float
        The horizon's first value, finite and > 0.
    """

    name: str
    value: float

    free = False

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise OCPDefinitionError(
                f"ParametricTime `name` must be an identifier, got {self.name!r}")
        check_horizon_value(self.value, "value")
        object.__setattr__(self, "value", float(self.value))

    @property
    def tf(self) -> float:
        """The first value (the OCP's current value is ``ocp.parameters[name]``)."""
        return float(self.value)

    @property
    def guess(self) -> float:
        """The first value, as `tf` (the horizon is no decision variable)."""
        return float(self.value)

    @property
    def lower(self) -> float:
        """The first value, as `tf`: a fixed horizon's lower bound is its value."""
        return float(self.value)

    @property
    def upper(self) -> float:
        """The first value, as `tf`: a fixed horizon's upper bound is its value."""
        return float(self.value)


def check_horizon_value(value: float, name: str) -> float:
    """`value` as a float if it is finite and > 0, else `OCPDefinitionError` naming `name`."""
    _finite_positive(value, name)
    return float(value)


def horizon_key(horizon: FixedTime | FreeTime | ParametricTime) -> object:
    """What of a horizon determines the NLP: a fixed value, "free", or the parameter's name."""
    if isinstance(horizon, ParametricTime):
        return ("parametric", horizon.name)
    return "free" if horizon.free else horizon


def _number(value: float, name: str) -> float:
    """`value` as a float; strings and booleans are not numbers here."""
    if isinstance(value, (str, bytes, bool)) or value is None:
        raise OCPDefinitionError(f"`{name}` must be a number, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise OCPDefinitionError(f"`{name}` must be a number, got {value!r}") from None


def _finite_positive(value: float, name: str) -> None:
    v = _number(value, name)
    if not math.isfinite(v) or v <= 0:
        raise OCPDefinitionError(f"`{name}` must be finite and > 0, got {value!r}")


def as_horizon(horizon: float | FixedTime | FreeTime | ParametricTime
               ) -> FixedTime | FreeTime | ParametricTime:
    """Turn the `horizon` argument of `OCP` into a `FixedTime`, `FreeTime` or `ParametricTime`."""
    if isinstance(horizon, (FixedTime, FreeTime, ParametricTime)):
        return horizon
    if isinstance(horizon, bool) or not isinstance(horizon, (int, float)):
        raise OCPDefinitionError(
            f"`horizon` must be a float (fixed final time), FreeTime(guess) or "
            f"ParametricTime(name, value), got {horizon!r}"
        )
    return FixedTime(float(horizon))
