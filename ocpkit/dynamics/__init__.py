"""What a system is: symbolic models, discretization, linearization, rollouts, disturbances."""

from .discretization import METHODS, step_function
from .model import Model, Named
from .models import DoubleIntegrator, PlanarQuadrotor, Unicycle
from .rollout import Rollout, rollout
from .wind import WindField

__all__ = [
    "Model",
    "Named",
    "Unicycle",
    "DoubleIntegrator",
    "PlanarQuadrotor",
    "step_function",
    "METHODS",
    "rollout",
    "Rollout",
    "WindField",
]
