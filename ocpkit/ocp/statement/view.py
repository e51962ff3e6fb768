"""A read-only view of a problem's statement, for the layers that build and solve it.

`OCP.statement` is a `StatementView`: the numbers of the statement (fixed states, bounds,
parameter values, the guesses and bounds of design variables), its symbols, its
`ProblemSpec`, and the start vector of a solve from a guess. The session, refinement,
export, the MPC and the phases read the statement through it, never through the OCP's
private fields, and cannot change it (the arrays are read-only views, the mappings
read-only proxies; the OCP's own methods change the statement).

`StatementOwner` is what has a statement and builds and solves it (an `OCP` is one):
importable from below the OCP, so that a module above the statement can check its
argument with `isinstance` without importing the OCP.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from .horizon import horizon_key
from .spec import ProblemSpec
from .terms import build_spec

__all__ = ["StatementView", "StatementOwner"]


def _read_only(a: np.ndarray) -> NDArray[np.float64]:
    view = a.view()
    view.flags.writeable = False
    return view


class StatementView:
    """Read-only view of an `OCP`'s statement (`OCP.statement`).

    It follows the OCP: a number changed on the OCP (``ocp.bound_state``,
    ``ocp.set_parameter``) is seen by the view at once.
    """

    __slots__ = ("_ocp",)

    def __init__(self, ocp: Any) -> None:
        self._ocp = ocp

    def __repr__(self) -> str:
        return f"StatementView({self._ocp.model.name}, version {self.version})"

    # -- what the problem is ----------------------------------------------------------------
    @property
    def model(self) -> Any:
        """The `Model`."""
        return self._ocp.model

    @property
    def horizon(self) -> Any:
        """The horizon (`FixedTime`, `FreeTime` or `ParametricTime`)."""
        return self._ocp.horizon

    @property
    def tf_guess(self) -> float:
        """The horizon's guess [s]: a `ParametricTime`'s current value, else its guess."""
        return self._ocp._tf_guess()

    @property
    def version(self) -> int:
        """The statement's structure version: it grows when the NLP must be rebuilt."""
        return self._ocp._version

    @property
    def origin(self) -> tuple:
        """Which statement a solution solved: ``(id of the OCP, version)``."""
        return (id(self._ocp), self._ocp._version)

    def spec(self, measured_initial: bool = False) -> ProblemSpec:
        """The statement's functions, without numbers (a new `ProblemSpec` each call).

        With ``measured_initial=True`` every state is fixed at node 0 (as the MPC builds).
        """
        return build_spec(self._ocp, measured_initial)

    # -- numbers ----------------------------------------------------------------------------
    @property
    def initial(self) -> Mapping[int, float]:
        """The fixed initial states, ``{state index: value}``."""
        return MappingProxyType(self._ocp._initial)

    @property
    def final(self) -> Mapping[int, float]:
        """The fixed final states, ``{state index: value}``."""
        return MappingProxyType(self._ocp._final)

    @property
    def state_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(lower, upper)``, shapes (nx,), (nx,) (infinite where unbounded)."""
        return _read_only(self._ocp._x_lb), _read_only(self._ocp._x_ub)

    @property
    def control_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(lower, upper)``, shapes (nu,), (nu,)."""
        return _read_only(self._ocp._u_lb), _read_only(self._ocp._u_ub)

    @property
    def bounded_states(self) -> tuple[int, ...]:
        """Indices of the states with a finite bound (part of the NLP's structure)."""
        lo, hi = self._ocp._x_lb, self._ocp._x_ub
        return tuple(int(i) for i in np.nonzero(np.isfinite(lo) | np.isfinite(hi))[0])

    @property
    def parameters(self) -> dict[str, NDArray[np.float64]]:
        """The parameter values by name (copies)."""
        return {k: v.copy() for k, v in self._ocp._param_values.items()}

    @property
    def parameter_values(self) -> NDArray[np.float64]:
        """Every parameter's value, stacked in declaration order, shape (n_par,)."""
        vals = list(self._ocp._param_values.values())
        return np.concatenate(vals) if vals else np.zeros(0)

    @property
    def parameter_symbols(self) -> Mapping[str, ca.SX]:
        """The parameters' symbols by name, in declaration order."""
        return MappingProxyType(self._ocp._params)

    @property
    def variable_guess(self) -> NDArray[np.float64]:
        """The design variables' guesses, stacked, shape (nv,)."""
        return self._ocp._terms.variable_numbers()[0]

    @property
    def variable_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The design variables' ``(lower, upper)``, shapes (nv,), (nv,)."""
        _, lo, hi = self._ocp._terms.variable_numbers()
        return lo, hi

    @property
    def variable_layout(self) -> tuple:
        """``((name, size), ...)`` of the design variables, in their stacking order."""
        return self._ocp._terms.variable_layout()

    def variable_values(self, given: Mapping[str, Any]) -> NDArray[np.float64]:
        """The design variables' guesses with `given` (values by name) in place, (nv,)."""
        terms = self._ocp._terms
        return terms.guess_values(given, terms.variable_numbers()[0])

    # -- symbols ----------------------------------------------------------------------------
    @property
    def state_symbol(self) -> ca.SX:
        """The state symbol the statement's node terms read, shape (nx, 1)."""
        return self._ocp._x_sym

    @property
    def control_symbol(self) -> ca.SX:
        """The control symbol of the node terms, shape (nu, 1)."""
        return self._ocp._u_sym

    @property
    def variable_symbol(self) -> ca.SX:
        """The design variables' symbols, stacked, shape (nv, 1)."""
        return self._ocp._terms.v

    # -- what a built NLP needs -------------------------------------------------------------
    def build_key(self, transcription_key: tuple, solver: Any, options: Mapping[str, Any],
                  jit: bool | str) -> tuple:
        """The cache key of the NLP of this statement for a transcription's `key`, a solver
        and its resolved options: structure only (no numbers but a fixed horizon).
        """
        return (self.version, transcription_key, solver, repr(sorted(options.items())),
                horizon_key(self.horizon), self.bounded_states, jit)

    def bounds_key(self) -> tuple:
        """The numbers an NLP's bounds are assembled from (state, control, horizon and
        design-variable bounds, the fixed initial and final states), as a comparable key:
        a cache of assembled bounds is valid while it is unchanged.
        """
        ocp, horizon = self._ocp, self.horizon
        v_lb, v_ub = self.variable_bounds
        return (ocp._x_lb.tobytes(), ocp._x_ub.tobytes(), ocp._u_lb.tobytes(),
                ocp._u_ub.tobytes(), horizon.lower, horizon.upper,
                tuple(ocp._initial.items()), tuple(ocp._final.items()),
                v_lb.tobytes(), v_ub.tobytes())

    def bounds(self, nlp: Any) -> tuple[np.ndarray, ...]:
        """``(lbx, ubx, lbg, ubg)`` of `nlp` (built from this statement) for its numbers.

        Read-only arrays, kept on `nlp` with the numbers they came from (`bounds_key`): a
        re-solve with the same bounds, boundary values and horizon gets them without
        assembling again.
        """
        ocp, horizon = self._ocp, self.horizon
        key = self.bounds_key()
        calls = getattr(nlp, "_calls", None)  # a phase's view keeps none
        cached = None if calls is None else calls.get("bounds")
        if cached is not None and cached[0] == key:
            return cached[1]
        out = nlp.maps.bounds(self.state_bounds, self.control_bounds,
                              (horizon.lower, horizon.upper), ocp._initial, ocp._final,
                              v_bounds=self.variable_bounds)
        if calls is not None:
            for a in out:
                a.flags.writeable = False
            calls["bounds"] = (key, out)
        return out

    def default_guess(self) -> Any:
        """The OCP's default guess (`OCP.default_guess`)."""
        return self._ocp.default_guess()

    def start(self, nlp: Any, guess: Any) -> tuple[np.ndarray, dict]:
        """The start vector of `nlp` from `guess` (a `Solution`, a dict or None) and the
        multipliers that go with it: what `OCP.solve` starts the solver from.
        """
        return self._ocp._start(nlp, guess)

    def repair_guess(self, guess: Any, spec: ProblemSpec, node_tau: np.ndarray) -> Any:
        """`guess` moved off violated path constraints (as the default start is)."""
        return self._ocp._repair_guess(guess, spec, node_tau)


class StatementOwner(ABC):
    """What has a statement (`statement`, a `StatementView`) and builds and solves it."""

    @property
    @abstractmethod
    def statement(self) -> StatementView:
        """The read-only view of the statement."""

    @abstractmethod
    def build(self, transcription: Any, solver: Any = "auto",
              solver_options: Mapping[str, Any] | None = None, *, jit: bool | str = "auto",
              measured_initial: bool = False, start_time: bool = False) -> Any:
        """Build (or fetch the cached) NLP for a transcription and a solver (a registered
        name or a `Solver`, typed Any here: the solvers are a layer above the statement).
        """

    @abstractmethod
    def solve(self, transcription: Any, solver: Any = "auto",
              solver_options: Mapping[str, Any] | None = None, guess: Any = None, *,
              jit: bool | str = "auto", refine: Any = None) -> Any:
        """Transcribe (once) and solve; a `Solution`. The solver as for `build`."""
