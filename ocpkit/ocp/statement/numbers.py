"""The numbers of a statement, declared: boundary values, bounds and parameters.

`NumberDeclarations` holds the methods of `ocpkit.ocp.OCP` that set numbers rather than
terms: `initial_state`, `final_state`, `bound_state`, `bound_control`, `bounds`,
`parameter`, `set_parameter` and `parameters`. A change of numbers re-solves the NLP
already built; only a new set of fixed states or a new parameter changes its structure.
The class is a mixin over the fields `OCP.__init__` sets (``_initial``, ``_final``, the
bound arrays, ``_params``, ``_param_values``, ``_terms``, ``_version``, ``model``,
``horizon``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..._validation import as_vector, check_bounds_pair, check_name
from ...errors import OCPDefinitionError
from .checks import parameter_value
from .horizon import ParametricTime, check_horizon_value

__all__ = ["NumberDeclarations"]


class NumberDeclarations:
    """The declarations of an `OCP` that set numbers: boundary values, bounds, parameters."""

    model: Any
    horizon: Any
    _initial: dict[int, float]
    _final: dict[int, float]
    _x_lb: NDArray[np.float64]
    _x_ub: NDArray[np.float64]
    _u_lb: NDArray[np.float64]
    _u_ub: NDArray[np.float64]
    _params: dict[str, ca.SX]
    _param_values: dict[str, NDArray[np.float64]]
    _terms: Any
    _version: int

    # -- boundary conditions and bounds ---------------------------------------------------
    def _values(self, values: ArrayLike | None, named: Mapping[str, float],
                what: str) -> dict[int, float]:
        names = self.model.state_names
        if values is not None and named:
            raise OCPDefinitionError(f"give `{what}` as a full vector or by name, not both")
        if values is not None:
            vec = as_vector(values, self.model.nx, what)
            return dict(enumerate(vec.tolist()))
        if not named:
            raise OCPDefinitionError(
                f"`{what}` needs a vector of length {self.model.nx} or state names")
        out = {}
        for name, v in named.items():
            out[check_name(name, names, "state")] = float(as_vector(v, 1, f"{what}[{name!r}]")[0])
        return out

    def initial_state(self, values: ArrayLike | None = None, **named: float) -> None:
        """Fix the initial state: a full vector, shape (nx,), or some states by name."""
        new = self._values(values, named, "initial_state")
        if set(new) != set(self._initial):
            self._version += 1
        self._initial = new

    def final_state(self, values: ArrayLike | None = None, **named: float) -> None:
        """Fix the final state: a full vector, shape (nx,), or some states by name (others free)."""
        new = self._values(values, named, "final_state")
        if set(new) != set(self._final):
            self._version += 1
        self._final = new

    @staticmethod
    def _pair(lower: float, upper: float, what: str) -> tuple[float, float]:
        return check_bounds_pair(lower, upper, what)

    def bound_state(self, name: str, lower: float = -np.inf, upper: float = np.inf) -> None:
        """Bound state `name` at every node: ``lower <= x[name] <= upper``."""
        i = check_name(name, self.model.state_names, "state")
        self._x_lb[i], self._x_ub[i] = self._pair(lower, upper, f"bound_state({name!r})")

    def bound_control(self, name: str, lower: float = -np.inf, upper: float = np.inf) -> None:
        """Bound control `name` (overrides the model's default bounds)."""
        i = check_name(name, self.model.control_names, "control")
        self._u_lb[i], self._u_ub[i] = self._pair(lower, upper, f"bound_control({name!r})")

    def bounds(self) -> dict[str, tuple[float, float]]:
        """The finite state and control bounds by name, ``{name: (lower, upper)}`` (an
        infinite side stays ``-inf`` / ``inf``); what `ocpkit.plotting.plot_solution` draws.
        """
        out: dict[str, tuple[float, float]] = {}
        for names, lo, hi in ((self.model.state_names, self._x_lb, self._x_ub),
                              (self.model.control_names, self._u_lb, self._u_ub)):
            for name, a, b in zip(names, lo, hi):
                if np.isfinite(a) or np.isfinite(b):
                    out[name] = (float(a), float(b))
        return out

    # -- parameters -----------------------------------------------------------------------
    def parameter(self, name: str, value: ArrayLike) -> ca.SX:
        """Declare a parameter: a symbol for cost and constraints, re-set without rebuilding.

        Parameters
        ----------
        name : str
            The parameter's name, an identifier (`set_parameter` and the solutions use it).
        value : float or array_like, shape (n,)
            Its first value; its size fixes the symbol's.

        Returns
        -------
        casadi.SX, shape (n, 1)

        Notes
        -----
        A parameter named like one of the model's parameters replaces it in the dynamics:
        `set_parameter` then changes the model's value without a rebuild.
        """
        self._terms.check_new_name(name, "parameter", self._params)
        vec = parameter_value(value, name)
        if name in self.model.param_names:  # replaces the model's parameter in the dynamics
            self._terms.replace_parameter(name, vec.size)
        sym = ca.SX.sym(name, vec.size)
        self._params[name] = sym
        self._param_values[name] = vec
        self._version += 1
        return sym

    def set_parameter(self, name: str, value: ArrayLike) -> None:
        """Set a parameter's value for the next solve (nothing is rebuilt)."""
        check_name(name, list(self._params), "parameter")
        n = self._param_values[name].size
        vec = as_vector(value, n, f"parameter {name!r} value")
        if isinstance(self.horizon, ParametricTime) and name == self.horizon.name:
            check_horizon_value(vec[0], f"set_parameter({name!r}) value")  # a horizon: > 0
        self._param_values[name] = vec

    @property
    def parameters(self) -> dict[str, NDArray[np.float64]]:
        """Current parameter values by name (copies)."""
        return {k: v.copy() for k, v in self._param_values.items()}
