"""Checks of a Solution archive's contents against its own metadata, before a `Solution`
is made from it (`Solution.load`).

An archive is data from outside: an ``x`` of the wrong shape, ``"success": "false"`` (a
non-empty string, true in Python) or a NaN trajectory marked successful used to load as a
good solution. Every field is checked for its type, every array for its shape against the
names in the metadata, and a successful solution for finite values; a failure raises
``ValueError`` naming the archive and the field, expected against actual.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, NoReturn

import numpy as np

__all__ = ["check_archive"]

_NUMBER = (int, float)


def _fail(path: str, what: str) -> NoReturn:
    raise ValueError(f"`path` {path!r} is not a valid Solution archive: {what}")


def _names(meta: Mapping, key: str, path: str) -> list[str]:
    names = meta.get(key)
    if not isinstance(names, list) or not all(isinstance(n, str) and n.isidentifier()
                                              for n in names):
        _fail(path, f"'{key}' must be a list of identifiers, got {names!r}")
    if len(set(names)) != len(names):
        _fail(path, f"'{key}' has duplicate names: {names}")
    return names


def _array(value: np.ndarray, key: str, shape: tuple, path: str) -> None:
    if value.dtype.kind not in "fiu":
        _fail(path, f"'{key}' must hold numbers, got dtype {value.dtype}")
    if value.shape != shape:
        _fail(path, f"'{key}' must have shape {shape} (from its metadata), got {value.shape}")


def check_archive(meta: Any, t: np.ndarray, x: np.ndarray, u: np.ndarray, path: str) -> None:
    """Raise ``ValueError`` unless `meta` and the arrays `t` (K,), `x` (K, nx) and `u`
    (K - 1, nu) or (K, nu) agree, have the right types, and a successful solution is finite.
    """
    if not isinstance(meta, Mapping):
        _fail(path, f"its metadata must be a JSON object, got {type(meta).__name__}")
    for key, kinds, label in (("success", (bool,), "true or false"),
                              ("status", (str,), "a string"), ("message", (str,), "a string"),
                              ("tf", _NUMBER, "a number"), ("cost", _NUMBER, "a number"),
                              ("stats", (dict,), "an object"), ("params", (dict,), "an object"),
                              ("violations", (list,), "a list")):
        value = meta.get(key)
        if not isinstance(value, kinds) or (kinds is _NUMBER and isinstance(value, bool)):
            _fail(path, f"'{key}' must be {label}, got {value!r}")
    states = _names(meta, "state_names", path)
    controls = _names(meta, "control_names", path)
    for item in meta["violations"]:
        if (not isinstance(item, list) or len(item) != 2 or not isinstance(item[0], str)
                or isinstance(item[1], bool) or not isinstance(item[1], _NUMBER)):
            _fail(path, f"'violations' entries must be [name, amount], got {item!r}")
    if t.ndim != 1 or t.size < 1:
        _fail(path, f"'t' must be a non-empty 1-D array, got shape {t.shape}")
    K = t.size
    _array(t, "t", (K,), path)
    _array(x, "x", (K, len(states)), path)
    u_rows = u.shape[0] if u.ndim == 2 and u.shape[0] in (K - 1, K) else K - 1
    _array(u, "u", (u_rows, len(controls)), path)
    if np.isfinite(t).all() and np.any(np.diff(t) < 0):
        _fail(path, "'t' must be non-decreasing")
    if meta["success"]:
        bad = [k for k, v in (("t", t), ("x", x), ("u", u)) if not np.isfinite(v).all()]
        if not math.isfinite(float(meta["tf"])) or not math.isfinite(float(meta["cost"])):
            bad += [k for k in ("tf", "cost") if not math.isfinite(float(meta[k]))]
        if bad:
            _fail(path, f"it says success, but {', '.join(map(repr, bad))} hold NaN or inf "
                  "(a NaN or inf is never a success)")
