"""Argument checks shared by every module: one place that words the error messages."""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import DimensionError, OCPDefinitionError, OptionError

__all__ = [
    "as_vector",
    "as_matrix",
    "check_name",
    "check_positive",
    "check_int",
    "check_options",
    "closest",
    "check_bool",
    "check_jit",
    "check_seed",
    "check_bounds_pair",
    "call_user",
]


def closest(name: str, valid: Iterable[str], n: int = 3) -> list[str]:
    """Return up to `n` entries of `valid` that look like `name` (case first, then spelling)."""
    valid = list(valid)
    same_case = [v for v in valid if v.lower() == str(name).lower()]
    rest = difflib.get_close_matches(str(name), valid, n=n, cutoff=0.5)
    return (same_case + [v for v in rest if v not in same_case])[:n]


def as_vector(
    value: ArrayLike, n: int, name: str, *, allow_nan: bool = False
) -> NDArray[np.float64]:
    """Return `value` as a float vector of length `n`, or raise `DimensionError`.

    A scalar is accepted when ``n == 1``.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DimensionError(f"`{name}` must be numeric, got {value!r}") from exc
    if arr.ndim == 0 and n == 1:
        arr = arr.reshape(1)
    if arr.ndim == 2 and 1 in arr.shape:
        arr = arr.reshape(-1)
    if arr.ndim != 1 or arr.shape[0] != n:
        raise DimensionError(
            f"`{name}` must have shape ({n},), got shape {np.shape(value)}"
        )
    if not allow_nan and not np.all(np.isfinite(arr)):
        raise DimensionError(f"`{name}` must be finite, got {arr.tolist()}")
    return arr


def as_matrix(
    value: ArrayLike, shape: tuple[int, int], name: str
) -> NDArray[np.float64]:
    """Return `value` as a float matrix of `shape`, or raise `DimensionError`."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DimensionError(f"`{name}` must be numeric, got {value!r}") from exc
    if arr.shape != tuple(shape):
        raise DimensionError(f"`{name}` must have shape {tuple(shape)}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise DimensionError(f"`{name}` must be finite")
    return arr


def check_name(name: str, valid: Sequence[str], what: str) -> int:
    """Return the index of `name` in `valid`, or raise `OCPDefinitionError` naming it."""
    if not isinstance(name, str):
        raise OCPDefinitionError(f"a {what} name must be a string, got {name!r}; valid names: "
                                 f"{', '.join(map(str, valid)) or 'none'}")
    try:
        return list(valid).index(name)
    except ValueError:
        hint = closest(name, valid)
        extra = f" (did you mean {', '.join(map(repr, hint))}?)" if hint else ""
        raise OCPDefinitionError(
            f"unknown {what} {name!r}{extra}; valid names: {', '.join(valid) or 'none'}"
        ) from None


def check_positive(value: float, name: str, *, strict: bool = True) -> float:
    """Return `value` as a float if it is finite and positive (or >= 0)."""
    if isinstance(value, (str, bytes, bool, np.bool_)):
        raise ValueError(f"`{name}` must be a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"`{name}` must be a number, got {value!r}") from exc
    ok = v > 0 if strict else v >= 0
    if not np.isfinite(v) or not ok:
        rel = "> 0" if strict else ">= 0"
        raise ValueError(f"`{name}` must be finite and {rel}, got {value!r}")
    return v


def check_int(value: int, name: str, minimum: int = 1, maximum: int | None = None) -> int:
    """Return `value` if it is an integer >= `minimum` (and <= `maximum`, when given: a size
    past it would take more memory or time than a solve can have, so it is refused here
    instead of ending minutes later in an allocation error).
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"`{name}` must be an integer, got {value!r}")
    if value < minimum:
        raise ValueError(f"`{name}` must be >= {minimum}, got {value}")
    if maximum is not None and value > maximum:
        raise ValueError(
            f"`{name}` must be <= {maximum:,} (a larger size would need more memory and time "
            f"than a solve can take), got {value:,}"
        )
    return int(value)


#: The largest number of intervals, of integrator steps (intervals x substeps) and of sampled
#: points a transcription or a fine grid may have: at a few hundred bytes of expression graph
#: and of solver memory per step, 10 million steps already take gigabytes.
MAX_INTERVALS = 1_000_000
MAX_STEPS = 10_000_000


def check_options(given: dict, valid: Iterable[str], what: str) -> None:
    """Raise `OptionError` if `given` has a key that is not in `valid`."""
    valid = list(valid)
    for key in given:
        if key not in valid:
            hint = closest(key, valid)
            extra = f"; did you mean {', '.join(map(repr, hint))}?" if hint else ""
            raise OptionError(
                f"unknown {what} {key!r}{extra} (valid: {', '.join(sorted(valid))})"
                if len(valid) <= 40
                else f"unknown {what} {key!r}{extra}"
            )


def check_bool(value: bool, name: str) -> bool:
    """Return `value` if it is True or False (numpy's too), else raise `TypeError` naming it."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"`{name}` must be True or False, got {value!r}")
    return bool(value)


def check_jit(value: bool | str, name: str = "jit") -> bool | str:
    """Return `value` if it is True, False (numpy's too) or ``"auto"``, else raise
    `OptionError` (a `TypeError`) naming it.
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, str) and value == "auto":
        return "auto"
    raise OptionError(f"`{name}` must be True, False or 'auto', got {value!r}")


def check_seed(seed: int | None, name: str = "seed") -> int | None:
    """Return `seed` if it is None or an integer >= 0 (what ``numpy.random.default_rng`` takes)."""
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"`{name}` must be an integer >= 0 or None, got {seed!r}")
    if seed < 0:
        raise ValueError(f"`{name}` must be an integer >= 0, got {seed}")
    return int(seed)


def check_bounds_pair(lower: object, upper: object, name: str,
                      error: type[Exception] = OCPDefinitionError,
                      words: tuple[str, str] = ("lower bound", "upper bound"),
                      ) -> tuple[float, float]:
    """Return ``(lower, upper)`` as floats: numbers, not NaN, ``lower <= upper``, and not
    both infinite on the same side (``(inf, inf)`` admits no value).
    """
    vals = []
    for v in (lower, upper):
        if isinstance(v, (str, bytes, bool, np.bool_)) or v is None:
            raise error(f"`{name}` bounds must be numbers, got {lower!r}, {upper!r}")
        try:
            vals.append(float(v))  # type: ignore[arg-type]  # any object: errors below
        except (TypeError, ValueError):
            raise error(f"`{name}` bounds must be numbers, got {lower!r}, {upper!r}") from None
    lo, hi = vals
    if np.isnan(lo) or np.isnan(hi):
        raise error(f"`{name}` bounds must not be NaN, got ({lo}, {hi})")
    if lo > hi:
        raise error(f"`{name}`: {words[0]} {lo} > {words[1]} {hi}")
    if lo == np.inf or hi == -np.inf:
        raise error(f"`{name}` bounds ({lo}, {hi}) admit no finite value")
    return lo, hi


_CHAINED = ("truth value", "SXElem symbolic expression", "MXElem symbolic expression")


def call_user(fn: object, args: tuple, name: str, signature: str) -> object:
    """Call the user's function `fn(*args)`, turning the two classic mistakes into errors
    that name the argument: a wrong number of parameters, and a chained comparison
    (``-1 <= x <= 1``, which Python evaluates as ``(-1 <= x) and (x <= 1)``).

    Parameters
    ----------
    fn : callable
        The user's function.
    args : tuple
        What to call it with (CasADi symbols or views of them).
    name : str
        The argument `fn` was given as (``"ode"``, ``"running"``).
    signature : str
        What `fn` should accept, for the message (``"(x, u, p)"``).
    """
    import inspect

    if not callable(fn):
        raise OCPDefinitionError(
            f"`{name}` must be a function {signature}, got {type(fn).__name__}")
    try:
        inspect.signature(fn).bind(*args)
    except TypeError:
        raise OCPDefinitionError(
            f"`{name}` must accept {len(args)} arguments {signature}, got a function of "
            f"signature {inspect.signature(fn)}"
        ) from None
    except ValueError:  # no signature (a builtin): let the call tell
        pass
    try:
        return fn(*args)
    except RuntimeError as exc:  # NotImplementedError too: casadi's "wrong arguments"
        if isinstance(exc, NotImplementedError) and "Wrong number or type" in str(exc):
            raise OCPDefinitionError(
                f"`{name}` combines expressions casadi cannot combine (MX with the given SX "
                f"views, or a nested list): {str(exc).splitlines()[0]}"
            ) from None
        if any(k in str(exc) for k in _CHAINED):
            raise OCPDefinitionError(
                f"`{name}` compares a symbolic expression in a way that needs its value: "
                "a chained comparison such as `-1 <= x <= 1` or an `if` on an expression. "
                "Write two relations, `[x >= -1, x <= 1]`, or use casadi.if_else"
            ) from None
        raise
    except (ArithmeticError, LookupError, AttributeError, AssertionError) as exc:
        # the user's own code failed on the symbolic views: say which function, keep the
        # original as the cause (ocpkit's errors, TypeError and ValueError pass unchanged)
        raise OCPDefinitionError(
            f"`{name}` raised {type(exc).__name__} when called with the symbolic "
            f"{signature}: {exc}") from exc
