"""The models of the reference problems: unicycle, planar double integrator, planar quadrotor."""

from __future__ import annotations

from typing import Self

import casadi as ca
import numpy as np

from ..errors import OCPDefinitionError
from .model import Model

__all__ = ["Unicycle", "DoubleIntegrator", "PlanarQuadrotor"]


class Unicycle(Model):
    """Unicycle (TurtleBot): state ``(x, y, th)``, control ``(v, om)``.

    ``x' = v cos th``, ``y' = v sin th``, ``th' = om``. Default control bounds are those of
    reference problem P1: ``0.01 <= v <= 0.5``, ``-1 <= om <= 1``.
    """

    def __init__(self) -> None:
        super().__init__(
            states=["x", "y", "th"],
            controls=["v", "om"],
            ode=lambda x, u, p: ca.vertcat(
                u["v"] * ca.cos(x["th"]), u["v"] * ca.sin(x["th"]), u["om"]
            ),
            control_bounds={"v": (0.01, 0.5), "om": (-1.0, 1.0)},
            name="unicycle",
        )


class DoubleIntegrator(Model):
    """Planar double integrator: state ``(x, y, vx, vy)``, control ``(ax, ay)``.

    Parameters
    ----------
    a_max : float, optional
        Acceleration limit per axis (default 0.5 m/s^2, as in P2), the default control bound.
    """

    def __init__(self, a_max: float = 0.5) -> None:
        super().__init__(
            states=["x", "y", "vx", "vy"],
            controls=["ax", "ay"],
            ode=lambda x, u, p: ca.vertcat(x["vx"], x["vy"], u["ax"], u["ay"]),
            control_bounds={"ax": (-a_max, a_max), "ay": (-a_max, a_max)},
            name="double_integrator",
        )


def _check_quadrotor_params(values: dict) -> None:
    """Mass, arm and inertia divide the dynamics: finite and > 0; gravity and drag finite and
    >= 0 (``m = 0`` gave NaN or inf dynamics that a solve then ran on).
    """
    for name, value in values.items():
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise TypeError(f"PlanarQuadrotor parameter `{name}` must be a number, "
                            f"got {value!r}") from None
        strict = name in ("m", "l", "Iyy")
        if not np.isfinite(v) or (v <= 0 if strict else v < 0):
            rel = "> 0" if strict else ">= 0"
            raise OCPDefinitionError(
                f"PlanarQuadrotor parameter `{name}` must be finite and {rel}, got {value!r}"
            )


class PlanarQuadrotor(Model):
    """Planar quadrotor of reference problem P3.

    State ``(x, vx, y, vy, phi, om)``, control ``(T1, T2)`` (left, right thrust), disturbance
    ``(wx, wy)`` (a wind acceleration). Parameters ``g, m, l, Iyy, Cd_v, Cd_phi`` default to
    the spec's values; thrust bounds ``0 <= Ti <= 0.75 m g``.

    Parameters
    ----------
    **params : float
        Parameter values overriding the defaults.
    """

    DEFAULTS = {"g": 9.807, "m": 2.5, "l": 1.0, "Iyy": 1.0, "Cd_v": 0.25, "Cd_phi": 0.02255}

    def __init__(self, **params: float) -> None:
        values = dict(self.DEFAULTS)
        unknown = set(params) - set(values)
        if unknown:
            raise TypeError(
                f"unknown PlanarQuadrotor parameter(s) {sorted(unknown)}; "
                f"valid: {', '.join(values)}"
            )
        values.update(params)
        _check_quadrotor_params(values)
        t_max = 0.75 * values["m"] * values["g"]
        super().__init__(
            states=["x", "vx", "y", "vy", "phi", "om"],
            controls=["T1", "T2"],
            params=values,
            disturbances=["wx", "wy"],
            ode=self._ode_expr,
            control_bounds={"T1": (0.0, t_max), "T2": (0.0, t_max)},
            name="planar_quadrotor",
        )

    @staticmethod
    def _ode_expr(x, u, p, d):
        thrust = u["T1"] + u["T2"]
        return ca.vertcat(
            x["vx"],
            (-thrust * ca.sin(x["phi"]) - p["Cd_v"] * x["vx"]) / p["m"] + d["wx"],
            x["vy"],
            (thrust * ca.cos(x["phi"]) - p["Cd_v"] * x["vy"]) / p["m"] - p["g"] + d["wy"],
            x["om"],
            ((u["T2"] - u["T1"]) * p["l"] - p["Cd_phi"] * x["om"]) / p["Iyy"],
        )

    def with_params(self, **params: float) -> Self:
        """A copy with other parameter values; the thrust bounds follow ``0.75 m g``."""
        new = super().with_params(**params)
        p = new.params
        _check_quadrotor_params(p)
        t_max = 0.75 * p["m"] * p["g"]
        new.control_bounds = {"T1": (0.0, t_max), "T2": (0.0, t_max)}
        return new

    @property
    def hover_thrust(self) -> float:
        """Thrust per propeller that holds the vehicle still: ``m g / 2``."""
        p = self.params
        return 0.5 * p["m"] * p["g"]
