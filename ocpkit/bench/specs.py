"""Transcription choices as data: specs, their short labels, and the objects they name.

A spec is a JSON-able dict such as ``{"method": "ms", "integrator": "rk4", "N": 50}`` or
``{"method": "dc", "scheme": "radau", "degree": 3, "N": 20}``. `normalize_spec` fills in
the defaults, so equal choices have equal specs (and equal case keys); `make_transcription`
turns a spec into an `ocpkit.ocp` transcription object at run time, in the worker, so an
unsupported combination becomes a failed case with the constructor's error message.

Labels name a method without its mesh: ``ms-euler``, ``ms-rk4x4`` (4 substeps),
``ss-rk4``, ``dc-radau3``, ``dc-legendre5``.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable, Mapping
from typing import Any

from .._validation import check_int

__all__ = [
    "METHODS", "normalize_spec", "method_label", "parse_method", "make_transcription", "grid"]

# method: (class in ocpkit.ocp, defaults of its options, the options that form the label)
METHODS: Mapping[str, tuple[str, Mapping[str, Any]]] = {
    "ms": ("MultipleShooting", {"integrator": "rk4", "substeps": 1}),
    "ss": ("SingleShooting", {"integrator": "rk4", "substeps": 1}),
    "dc": ("DirectCollocation", {"scheme": "radau", "degree": 3}),
}
_LABEL = re.compile(
    r"^(?P<method>ms|ss)(?:-(?P<integrator>[a-z0-9_]+?))?(?:x(?P<substeps>\d+))?$"
    r"|^(?P<dc>dc)(?:-(?P<scheme>[a-z_]+?))?(?P<degree>\d+)?$"
)


def normalize_spec(spec: Mapping[str, Any]) -> dict[str, Any]:
    """A transcription spec with every default filled in.

    Parameters
    ----------
    spec : mapping
        ``method`` (one of `METHODS`) and ``N`` (intervals, >= 1) are required; the other
        keys are the transcription's keyword arguments. Values must be JSON-able.

    Returns
    -------
    dict
        A new dict with the defaults of `METHODS` for keys that were left out.
    """
    if not isinstance(spec, Mapping):
        raise TypeError(f"a transcription spec must be a mapping, got {spec!r}")
    method = spec.get("method")
    if not isinstance(method, str) or method not in METHODS:
        raise ValueError(
            f"`method` of transcription spec {dict(spec)} must be one of "
            f"{', '.join(METHODS)}, got {method!r}"
        )
    if "N" not in spec:
        raise ValueError(f"transcription spec {dict(spec)} has no `N` (number of intervals)")
    out = {"method": method, "N": check_int(spec["N"], "N")}
    out.update(METHODS[method][1])
    out.update({k: v for k, v in spec.items() if k not in ("method", "N")})
    try:
        json.dumps(out, sort_keys=True)
    except TypeError as exc:
        raise TypeError(f"transcription spec {out!r} must hold JSON values only: {exc}") from None
    return out


def method_label(spec: Mapping[str, Any]) -> str:
    """Short name of a spec's method, mesh size aside: ``ms-rk4``, ``dc-radau3``.

    Options outside the label grammar are appended as ``+key=value``.
    """
    spec = normalize_spec(spec)
    method = spec["method"]
    if method == "dc":
        label = f"dc-{spec['scheme']}{spec['degree']}"
        used = {"scheme", "degree"}
    else:
        label = f"{method}-{spec['integrator']}"
        if spec["substeps"] != 1:
            label += f"x{spec['substeps']}"
        used = {"integrator", "substeps"}
    rest = sorted(k for k in spec if k not in used | {"method", "N"})
    return label + "".join(f"+{k}={json.dumps(spec[k])}" for k in rest)


def parse_method(label: str) -> dict[str, Any]:
    """The spec (without ``N``) that a label names: ``"dc-legendre4"`` -> scheme, degree.

    Grammar: ``ms[-INTEGRATOR][xSUBSTEPS]``, ``ss[-INTEGRATOR][xSUBSTEPS]``,
    ``dc[-SCHEME][DEGREE]``; left-out parts take the defaults of `METHODS`.
    """
    match = _LABEL.match(label.strip().lower()) if isinstance(label, str) else None
    if match is None:
        raise ValueError(
            f"`method` {label!r} is not a method label; expected e.g. ms-euler, ms-rk4x4, "
            "ss-rk4, dc-radau3, dc-legendre4"
        )
    if match["dc"]:
        out: dict[str, Any] = {"method": "dc"}
        if match["scheme"]:
            out["scheme"] = match["scheme"]
        if match["degree"]:
            out["degree"] = int(match["degree"])
    else:
        out = {"method": match["method"]}
        if match["integrator"]:
            out["integrator"] = match["integrator"]
        if match["substeps"]:
            out["substeps"] = int(match["substeps"])
    return out


def grid(methods: Iterable[str | Mapping[str, Any]], meshes: Iterable[int]) -> list[dict[str, Any]]:
    """All normalized specs of `methods` (labels or spec dicts without N) times `meshes`."""
    meshes = [check_int(n, "N") for n in meshes]
    out: list[dict[str, Any]] = []
    for m in methods:
        base = parse_method(m) if isinstance(m, str) else dict(m)
        for n in meshes:
            spec = normalize_spec({**base, "N": n})
            if spec not in out:
                out.append(spec)
    return out


def make_transcription(spec: Mapping[str, Any]) -> Any:
    """The `ocpkit.ocp` transcription object a spec names.

    Raises
    ------
    NotImplementedError
        This ocpkit has no class for the method.
    TypeError, ValueError
        From the transcription's constructor, for options it does not take.
    """
    spec = normalize_spec(spec)
    cls_name = METHODS[spec["method"]][0]
    from .. import ocp

    cls = getattr(ocp, cls_name, None)
    if cls is None:
        raise NotImplementedError(f"ocpkit.ocp has no {cls_name} (method {spec['method']!r})")
    # refine is an option of the solve, not of the transcription
    kwargs = {k: v for k, v in spec.items() if k not in ("method", "refine")}
    return cls(**kwargs)
