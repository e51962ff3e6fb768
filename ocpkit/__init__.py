"""ocpkit: optimal control in a few lines of Python, on CasADi.

Subpackages: `ocpkit.dynamics` (models, rollouts), `ocpkit.ocp` (problem statements,
transcriptions, solutions), `ocpkit.controllers` (LQR and tracking), `ocpkit.bench`
(problem library and benchmark studies), `ocpkit.plotting` (figures) and `ocpkit.errors`
(the exceptions).

The names every script uses are also here, at the top level; each is the object of the
subpackage it lives in (imported on first use, so ``import ocpkit`` stays quick):

>>> import ocpkit
>>> ocpkit.OCP is __import__("ocpkit.ocp").ocp.OCP
True
>>> sorted(ocpkit.__all__)[:4]
['DimensionError', 'DirectCollocation', 'DoubleIntegrator', 'FixedTime']
"""

from __future__ import annotations

from importlib import import_module
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: Top-level name -> the module that defines it.
_EXPORTS = MappingProxyType({
    **{n: "ocpkit.dynamics" for n in ("Model", "Unicycle", "DoubleIntegrator",
                                      "PlanarQuadrotor", "rollout", "Rollout", "WindField")},
    **{n: "ocpkit.ocp" for n in ("OCP", "FixedTime", "FreeTime", "MultipleShooting",
                                 "SingleShooting", "DirectCollocation", "Solution")},
    **{n: "ocpkit.controllers" for n in ("LQR", "GainScheduledLQR", "simulate", "Simulation")},
    **{n: "ocpkit.errors" for n in ("DimensionError", "OCPDefinitionError", "SolveError",
                                    "OptionError")},
})

__all__ = ["__version__", *_EXPORTS]

if TYPE_CHECKING:  # what type checkers and IDEs see; at run time `__getattr__` imports
    from .controllers import LQR, GainScheduledLQR, Simulation, simulate
    from .dynamics import (
        DoubleIntegrator,
        Model,
        PlanarQuadrotor,
        Rollout,
        Unicycle,
        WindField,
        rollout,
    )
    from .errors import DimensionError, OCPDefinitionError, OptionError, SolveError
    from .ocp import (
        OCP,
        DirectCollocation,
        FixedTime,
        FreeTime,
        MultipleShooting,
        SingleShooting,
        Solution,
    )


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'ocpkit' has no attribute {name!r}")
    return getattr(import_module(module), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
