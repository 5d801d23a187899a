"""Sensing (issue 9): noisy, delayed, dropped measurements of the truth (docs/sensing.md)."""

from quadcbf.sensing.model import Sensors
from quadcbf.sensing.model import ticks

__all__ = ["Sensors", "ticks"]
