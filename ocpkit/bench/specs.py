"""Transcription choices as data: specs, their short labels, and the objects they name.

A spec is a JSON-able dict such as ``{"method": "ms", "integrator": "rk4", "N": 50}`` or
``{"method": "dc", "scheme": "radau", "degree": 3, "N": 20}``. `normalize_spec` fills in
the defaults, so equal choices have equal specs (and equal case keys); `make_transcription`
turns a spec into an `ocpkit.ocp` transcription object at run time, in the worker, so an
unsupported combination becomes a failed case with the constructor's error message.

Labels name a method without its mesh: ``ms-euler``, ``ms-rk4x4`` (4 substeps),
``ss-rk4``, ``dc-radau3``, ``dc-legendre5``. The methods, their defaults and their label
grammars are the transcription registry's (`ocpkit.ocp.transcriptions.registry`).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from types import MappingProxyType
from typing import Any

from .._validation import check_int
from ..ocp.transcriptions.registry import Method, format_label, parse_label, transcriptions

__all__ = ["METHODS", "normalize_spec", "method_label", "parse_method", "make_transcription",
           "grid"]

# method: (class in ocpkit.ocp, defaults of its options), from the transcription registry
METHODS: Mapping[str, tuple[str, Mapping[str, Any]]] = MappingProxyType({
    name: (m.cls.__name__, m.defaults) for name, m in transcriptions().items()
})


def normalize_spec(spec: Mapping[str, Any],
                   methods: Mapping[str, Method] | None = None) -> dict[str, Any]:
    """A transcription spec with every default filled in.

    Parameters
    ----------
    spec : mapping
        ``method`` (a name of the transcription registry,
        `ocpkit.ocp.transcriptions.registry`) and ``N`` (intervals, >= 1) are required;
        the other keys are the transcription's keyword arguments. Values must be JSON-able.
    methods : mapping, optional
        The registry to look names up in (default: the built-ins; see
        `ocpkit.ocp.transcriptions.registry.transcriptions` for more).

    Returns
    -------
    dict
        A new dict with the method's defaults for keys that were left out.
    """
    table = transcriptions() if methods is None else methods
    if not isinstance(spec, Mapping):
        raise TypeError(f"a transcription spec must be a mapping, got {spec!r}")
    method = spec.get("method")
    if not isinstance(method, str) or method not in table:
        raise ValueError(
            f"`method` of transcription spec {dict(spec)} must be one of {', '.join(table)}, "
            f"got {method!r}"
        )
    if "N" not in spec:
        raise ValueError(f"transcription spec {dict(spec)} has no `N` (number of intervals)")
    out = {"method": method, "N": check_int(spec["N"], "N")}
    out.update(table[method].defaults)
    out.update({k: v for k, v in spec.items() if k not in ("method", "N")})
    try:
        json.dumps(out, sort_keys=True)
    except TypeError as exc:
        raise TypeError(f"transcription spec {out!r} must hold JSON values only: {exc}") from None
    return out


def method_label(spec: Mapping[str, Any], methods: Mapping[str, Method] | None = None) -> str:
    """Short name of a spec's method, mesh size aside: ``ms-rk4``, ``dc-radau3``.

    Options outside the label grammar are appended as ``+key=value``.
    """
    return format_label(normalize_spec(spec, methods), methods)


def parse_method(label: str, methods: Mapping[str, Method] | None = None) -> dict[str, Any]:
    """The spec (without ``N``) that a label names: ``"dc-legendre4"`` -> scheme, degree.

    Grammar: ``ms[-INTEGRATOR][xSUBSTEPS]``, ``ss[-INTEGRATOR][xSUBSTEPS]``,
    ``dc[-SCHEME][DEGREE]`` (each method's own, `ocpkit.ocp.transcriptions.registry`);
    left-out parts take the method's defaults.
    """
    out = parse_label(label, methods) if isinstance(label, str) else None
    if out is None:
        raise ValueError(
            f"`method` {label!r} is not a method label; expected e.g. ms-euler, ms-rk4x4, "
            "ss-rk4, dc-radau3, dc-legendre4"
        )
    return out


def grid(methods: Iterable[str | Mapping[str, Any]], meshes: Iterable[int],
         registry: Mapping[str, Method] | None = None) -> list[dict[str, Any]]:
    """All normalized specs of `methods` (labels or spec dicts without N) times `meshes`
    (`registry`: as `normalize_spec`'s `methods`).
    """
    meshes = [check_int(n, "N") for n in meshes]
    out: list[dict[str, Any]] = []
    for m in methods:
        base = parse_method(m, registry) if isinstance(m, str) else dict(m)
        for n in meshes:
            spec = normalize_spec({**base, "N": n}, registry)
            if spec not in out:
                out.append(spec)
    return out


def make_transcription(spec: Mapping[str, Any],
                       methods: Mapping[str, Method] | None = None) -> Any:
    """The `ocpkit.ocp` transcription object a spec names.

    Raises
    ------
    TypeError, ValueError
        From the transcription's constructor, for options it does not take.
    """
    table = transcriptions() if methods is None else methods
    spec = normalize_spec(spec, table)
    kwargs = {k: v for k,
              v in spec.items() if k not in ("method", "refine")}  # refine: a solve option
    return table[spec["method"]].cls(**kwargs)
