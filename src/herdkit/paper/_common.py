"""Shared pieces of the paper's figures: parameter sets, quality levels, small helpers."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..params import HerdingParams

__all__ = ["Quality", "QUALITIES", "quality_of", "SPIRAL", "CIRCLE", "LEADER_START", "FOLLOWER_START", "CIRCLE_STARTS"]

# The paper's spiral-law example (Section 3.2; Figs 2, 3 and 8-10): R = 2, k = 1, k1 = 1, omega = 2 (or 5).
SPIRAL = {"k": 1.0, "R": 2.0, "k1": 1.0}
# The circle law of Section 5 (Figs 4-7) and Fig 11: R = 2, k = 1 (omega: see each figure).
CIRCLE = {"k": 1.0, "R": 2.0, "k1": 0.0}

LEADER_START = (0.7071, 0.7071)
"""Evader 0 of Figs 8-10, as printed (kappa = 0.99999, the paper's kappa = 1)."""
FOLLOWER_START = (-0.3535, 0.3535)
"""The second evader of Fig 10, as printed."""
CIRCLE_STARTS = ((0.5, 0.5), (-0.8, 0.3), (0.2, -0.9))
"""Three evaders of Fig 11. The paper does not give them; herdkit's choice, documented:
radii 0.71, 0.85, 0.92, spread around the target, all inside the basin of (r_s2, psi_s2)."""


@dataclass(frozen=True)
class Quality:
    """How much work a figure may do: output samples per unit time and basin grid size."""

    name: str
    samples_per_time: float
    basin_grid: int
    basin_t_final: float

    def samples(self, t_final: float, minimum: int = 400) -> int:
        return max(minimum, int(math.ceil(self.samples_per_time * t_final)) + 1)


QUALITIES = {
    "quick": Quality("quick", 25.0, 24, 60.0),
    "default": Quality("default", 100.0, 151, 100.0),
    "full": Quality("full", 200.0, 401, 150.0),
}


def quality_of(quality: str | Quality) -> Quality:
    if isinstance(quality, Quality):
        return quality
    try:
        return QUALITIES[quality]
    except KeyError:
        raise ValueError(f"`quality` must be one of {', '.join(QUALITIES)}, got {quality!r}.") from None


def params(base: dict, omega: float) -> HerdingParams:
    return HerdingParams(k=base["k"], omega=float(omega), R=base["R"], k1=base["k1"])
