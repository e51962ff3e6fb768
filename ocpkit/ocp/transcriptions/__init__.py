"""Transcriptions: the `Transcription` contract, shooting and collocation, one interval's
dynamics, and the quantities carried across stages.
"""

from .base import Transcription
from .collocation import DirectCollocation
from .shooting import MultipleShooting, SingleShooting

__all__ = ["Transcription", "MultipleShooting", "SingleShooting", "DirectCollocation"]
