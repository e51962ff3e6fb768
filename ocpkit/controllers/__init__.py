"""How to track a plan: the Controller protocol, LQR, gain-scheduled LQR, TVLQR, MPC, simulation."""

from .base import Controller
from .lqr import LQR
from .mpc import MPC, MPCFailure
from .scheduled import SCHEDULES, GainScheduledLQR
from .simulate import Simulation, simulate
from .tvlqr import TVLQR

__all__ = ["Controller", "LQR", "MPC", "MPCFailure", "GainScheduledLQR", "SCHEDULES", "Simulation",
           "simulate", "TVLQR"]
