"""How to track a plan: the Controller protocol, LQR, gain-scheduled LQR, closed-loop simulation."""

from .base import Controller
from .lqr import LQR
from .scheduled import SCHEDULES, GainScheduledLQR
from .simulate import Simulation, simulate

__all__ = ["Controller", "LQR", "GainScheduledLQR", "SCHEDULES", "Simulation", "simulate"]
