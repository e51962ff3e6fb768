"""Models the bench library's problems share (the brachistochrone's, in one and two phases)."""

from __future__ import annotations

import casadi as ca

from ..dynamics.model import Model

__all__ = ["brachistochrone_model"]


def brachistochrone_model() -> Model:
    """A bead sliding without friction: states ``(x, y, v)``, control the path angle ``theta``
    from the downward vertical, ``g = 9.80665``.
    """
    return Model(
        states=["x", "y", "v"],
        controls=["theta"],
        params={"g": 9.80665},
        ode=lambda x, u, p: ca.vertcat(
            x["v"] * ca.sin(u["theta"]),
            -x["v"] * ca.cos(u["theta"]),
            p["g"] * ca.cos(u["theta"]),
        ),
        name="brachistochrone",
    )
