"""Transcriptions: the `Transcription` contract, shooting and collocation, one interval's
dynamics, the quantities carried across stages, and the registry of transcriptions by name.
"""

from .base import Transcription
from .collocation import DirectCollocation
from .interpolant import Interpolant
from .registry import TRANSCRIPTIONS, Method, transcriptions
from .shooting import MultipleShooting, SingleShooting

__all__ = ["Transcription", "MultipleShooting", "SingleShooting", "DirectCollocation",
           "Interpolant", "Method", "TRANSCRIPTIONS", "transcriptions"]
