"""Reading and writing a `Solution`: one ``.npz`` archive of its arrays and a JSON ``meta``.

A built-in model (`Unicycle`, `DoubleIntegrator`, `PlanarQuadrotor`) is saved by class name
and parameter values, so a loaded solution re-simulates; a user's `Model` holds Python code
that an archive cannot carry: its name is saved, and `Solution.resimulate` on the loaded
solution says to set ``sol.model`` first.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any, get_args, get_type_hints

import numpy as np

from .archive import check_archive

if TYPE_CHECKING:
    from ...dynamics.model import Model

__all__ = ["SUFFIX", "save_solution", "load_solution", "model_spec", "model_from_spec"]

#: The file suffix `Solution.save` writes.
SUFFIX = ".npz"


def model_spec(model: "Model | None") -> dict[str, Any] | None:
    """What an archive records of `model`: class and parameters for a built-in one.

    Returns
    -------
    dict or None
        ``{"class": "PlanarQuadrotor", "name": ..., "params": {...}}`` for a built-in
        model (``"a_max"`` too for `DoubleIntegrator`); ``{"class": None, "name": ...}``
        for a user's model; None without a model.
    """
    from ...dynamics.models import DoubleIntegrator, PlanarQuadrotor, Unicycle

    if model is None:
        return None
    spec: dict[str, Any] = {"class": None, "name": model.name}
    kind = type(model)
    if kind in (Unicycle, DoubleIntegrator, PlanarQuadrotor):
        spec["class"] = kind.__name__
        spec["params"] = dict(model.params)
        if kind is DoubleIntegrator:
            spec["a_max"] = float(model.control_bounds["ax"][1])
    return spec


def model_from_spec(spec: dict[str, Any] | None) -> "Model | None":
    """The built-in model an archive names, or None (no model, or a user's model)."""
    from ...dynamics.models import DoubleIntegrator, PlanarQuadrotor, Unicycle

    if not spec or spec.get("class") is None:
        return None
    if spec["class"] == "Unicycle":
        return Unicycle()
    if spec["class"] == "DoubleIntegrator":
        return DoubleIntegrator(a_max=spec.get("a_max", 0.5))
    if spec["class"] == "PlanarQuadrotor":
        return PlanarQuadrotor(**spec.get("params", {}))
    return None


def _checked_path(path: str | Path) -> Path:
    path = Path(path)
    if path.suffix == "":
        return path.with_name(path.name + SUFFIX)
    if path.suffix != SUFFIX:
        raise ValueError(
            f"`path` must end in {SUFFIX} (a Solution is saved as a numpy .npz archive) or have "
            f"no suffix, got {str(path)!r} (suffix {path.suffix!r})")
    return path


def save_solution(sol: Any, path: str | Path) -> Path:
    """Write `sol` to `path` (see `Solution.save`); return the path written."""
    path = _checked_path(path)
    meta = {
        "tf": sol.tf, "cost": sol.cost, "success": sol.success, "status": sol.status,
        "message": sol.message, "stats": asdict(sol.stats),
        "state_names": list(sol.state_names), "control_names": list(sol.control_names),
        "violations": [[v.name, v.amount] for v in sol.violations],
        "params": {k: np.asarray(v).tolist() for k, v in sol.params.items()},
        "layout": None if sol._layout is None else repr(sol._layout),
        "model": model_spec(sol.model) if sol.model is not None else sol._model_spec,
    }
    arrays = {"t": sol.t, "x": sol.x, "u": sol.u}
    for key in ("_w", "_lam_x", "_lam_g"):
        if getattr(sol, key) is not None:
            arrays[key] = getattr(sol, key)
    if sol.u_points is not None:
        arrays["u_roots"], arrays["u_values"] = sol.u_points
    if sol.x_points is not None:
        arrays["x_roots"], arrays["x_values"] = sol.x_points
    with open(path, "wb") as fh:  # a file object: numpy adds no suffix of its own
        np.savez(fh, meta=json.dumps(meta), **arrays)
    return path


def load_solution(cls: type, path: str | Path, *, stats_type: type | None = None,
                  violation_type: type | None = None) -> Any:
    """Read a solution written by `save_solution` (see `Solution.load`).

    `cls`, `stats_type` and `violation_type` are `Solution`, `SolveStats` and `Violation`,
    given by `Solution.load`, so that this module does not import `solution` back; left
    out, the last two are the types of `cls`'s ``stats`` and ``violations`` fields.
    """
    if stats_type is None or violation_type is None:
        hints = get_type_hints(cls)
        stats_type = stats_type or hints["stats"]
        violation_type = violation_type or get_args(hints["violations"])[0]
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"`path` {str(path)!r} is not a file")
    try:
        data = np.load(path, allow_pickle=False)
    except (ValueError, OSError, zipfile.BadZipFile) as exc:
        raise ValueError(
            f"`path` {str(path)!r} is not a Solution archive (an .npz file written by "
            f"Solution.save): numpy cannot read it ({exc})") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise ValueError(f"`path` {str(path)!r} holds one array (.npy), not a Solution archive "
                         "(an .npz file written by Solution.save)")
    with data:
        missing = [k for k in ("meta", "t", "x", "u") if k not in data]
        if missing:
            raise ValueError(
                f"`path` {str(path)!r} is an .npz archive without {', '.join(map(repr, missing))}: "
                f"not written by Solution.save (it holds {sorted(data.files)})")
        try:
            meta = json.loads(str(data["meta"]))
        except json.JSONDecodeError as exc:
            raise ValueError(
                f"`path` {str(path)!r}: its 'meta' entry is not JSON ({exc})") from None
        extra: dict[str, Any] = {k: data[k].copy() for k in ("_w", "_lam_x", "_lam_g") if k in data}
        if "u_roots" in data:
            extra["u_points"] = (data["u_roots"].copy(), data["u_values"].copy())
        if "x_roots" in data:
            extra["x_points"] = (data["x_roots"].copy(), data["x_values"].copy())
        t, x, u = data["t"].copy(), data["x"].copy(), data["u"].copy()
    check_archive(meta, t, x, u, str(path))
    spec = meta.get("model")
    try:
        stats = stats_type(**meta["stats"])
    except TypeError as exc:
        raise ValueError(f"`path` {str(path)!r} is not a valid Solution archive: its 'stats' "
                         f"do not fit {stats_type.__name__} ({exc})") from None
    return cls(
        t=t, x=x, u=u, tf=float(meta["tf"]), cost=float(meta["cost"]),
        success=bool(meta["success"]), status=meta["status"], message=meta["message"],
        stats=stats, state_names=tuple(meta["state_names"]),
        control_names=tuple(meta["control_names"]),
        violations=[violation_type(n, float(a)) for n, a in meta["violations"]],
        params=meta["params"], model=model_from_spec(spec), _model_spec=spec,
        _layout=_parse_layout(meta.get("layout")), **extra,
    )


def _parse_layout(text: str | None) -> tuple | None:
    """Read back a layout tuple written by `Solution.save` (literals only)."""
    if text is None:
        return None
    import ast

    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return None
