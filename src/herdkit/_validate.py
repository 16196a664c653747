"""Argument checks shared by the API: one sentence naming the argument and what is valid."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["real", "positive"]


def real(name: str, value: Any) -> float:
    """``value`` as a finite float; TypeError for non-numbers (and bools), ValueError for NaN/inf."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"`{name}` must be a real number, got {type(value).__name__}.")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"`{name}` must be finite, got {value}.")
    return value


def positive(name: str, value: Any) -> float:
    """``value`` as a positive finite float."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"`{name}` must be a real number, got {type(value).__name__}.")
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"`{name}` must be positive and finite, got {value}.")
    return value
