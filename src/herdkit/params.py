"""Validated parameters of the herding law, and κ from a flock.

The pursuer follows (paper eq. (3))

    x_p(t) = R e^{k1 (r0(t) - κ)} (cos ωt, sin ωt),

and each evader flees with speed k / d² (eq. (1)). ``k1 = 0`` is the circle law of
the paper's Section 5. κ is not a parameter of the law: it is r0(0), the initial
radius of the farthest evader, and is computed from the flock by :func:`kappa_of`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import real

__all__ = ["HerdingParams", "as_flock", "kappa_of", "leader_of"]


@dataclass(frozen=True)
class HerdingParams:
    """Parameters of the pursuit law.

    Parameters
    ----------
    k : float
        Repulsion strength k > 0: an evader at distance d from the pursuer moves
        away from it with speed k / d².
    omega : float
        Angular velocity ω > 0 of the pursuer about the target (rad per time unit).
    R : float
        Initial distance R > 0 of the pursuer from the target; the pursuer starts at (R, 0).
    k1 : float, default 0.0
        Radial feedback gain k1 ≥ 0 of the spiral law; ``k1 = 0`` is the circle law.
    """

    k: float
    omega: float
    R: float
    k1: float = 0.0

    def __post_init__(self) -> None:
        for name in ("k", "omega", "R", "k1"):
            value = real(name, getattr(self, name))
            object.__setattr__(self, name, value)
        for name in ("k", "omega", "R"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"`{name}` must be positive, got {getattr(self, name)}.")
        if self.k1 < 0.0:
            raise ValueError(f"`k1` must be zero (circle law) or positive (spiral law), got {self.k1}.")

    @property
    def is_circle_law(self) -> bool:
        """True for the circle law (k1 = 0), where the pursuer radius stays R."""
        return self.k1 == 0.0

    def to_dict(self) -> dict[str, float]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "HerdingParams":
        unknown = set(data) - {"k", "omega", "R", "k1"}
        if unknown:
            raise ValueError(f"unknown parameter names {sorted(unknown)}; valid names are k, omega, R, k1.")
        return cls(**data)


def as_flock(evaders: ArrayLike, *, name: str = "evaders") -> NDArray[np.float64]:
    """Validate a flock of initial positions and return it as a float array of shape (n, 2).

    A single point of shape (2,) is accepted as a flock of one.
    """
    try:
        flock = np.array(evaders, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"`{name}` must be an array of (x, y) positions of shape (n, 2).") from None
    if flock.ndim == 1 and flock.shape == (2,):
        flock = flock[None, :]
    if flock.ndim != 2 or flock.shape[1] != 2:
        raise ValueError(f"`{name}` must have shape (n, 2), got shape {flock.shape}.")
    if flock.shape[0] == 0:
        raise ValueError(f"`{name}` is empty; give at least one evader position.")
    if not np.all(np.isfinite(flock)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(flock), axis=1))[0])
        raise ValueError(f"All positions in `{name}` must be finite; evader {bad} is {flock[bad].tolist()}.")
    return flock


def leader_of(evaders: ArrayLike) -> int:
    """Index of the initially farthest evader (the paper's evader 0); ties go to the lowest index."""
    flock = as_flock(evaders)
    return int(np.argmax(np.hypot(flock[:, 0], flock[:, 1])))


def kappa_of(evaders: ArrayLike) -> float:
    """κ = r0(0), the initial radius of the farthest evader."""
    flock = as_flock(evaders)
    return float(np.max(np.hypot(flock[:, 0], flock[:, 1])))
