"""Noise and sensing delay: what disturbs a herding model, defined once for every path.

The stochastic, delayed model (for any :class:`~herdkit.model.Model`):

* **Evader noise** σ_e (``noise``): every evader moves by dx_i = f_i dt + σ_e dW_i, with
  independent planar Wiener processes W_i (additive, isotropic: the same intensity in the
  inertial and the turning frame, since a rotated Wiener process is one).
* **Sensor noise** σ_r (``sensor_noise``): the pursuer's law uses the measured feedback
  radius r̃0 = r0 + σ_r ν, where ν is a standard normal sample drawn every
  ``sensor_period`` time units and held in between (a sampled range sensor). The sensor
  period defaults to the integration step.
* **Sensing delay** τ (``delay``): the law uses the measurement taken τ earlier,
  r_p(t) = R e^{k1 (r̃0(t − τ) − κ)}; before t = τ the measurement of t = 0 (the history
  r0(s) = r0(0) for s ≤ 0). With the ``farthest`` feedback the delayed quantity is
  max_i r_i.
* Under a speed limit the circling rate needs ṙ_p: it is k1 r_p times the delayed radial
  rate of the drift (a noisy radius has no derivative; sensor noise is held, so it adds
  none between samples).
* Under the circle law (k1 = 0) the pursuer ignores the measurement: sensor noise and
  delay change nothing.

With σ_e = σ_r = 0 and τ = 0 the model is the deterministic one, and every entry that
takes a :class:`Disturbance` then runs the deterministic path itself.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from .._validate import nonnegative

__all__ = ["Disturbance", "as_disturbance", "STEP_SNAP"]

STEP_SNAP = 1e-9
"""Relative tolerance of "a whole number of steps": t_final, the sensor period and the delay are
taken as multiples of the step dt when within this share of themselves."""


@dataclass(frozen=True)
class Disturbance:
    """Evader noise σ_e, sensor noise σ_r, sensing delay τ (see the module docstring).

    Parameters
    ----------
    noise : float
        σ_e ≥ 0, the evaders' noise intensity (length / √time).
    sensor_noise : float
        σ_r ≥ 0, the standard deviation of the measured feedback radius (length).
    delay : float
        τ ≥ 0, the sensing delay (time).
    sensor_period : float or None
        Time between sensor samples (> 0); None: every integration step.
    """

    noise: float = 0.0
    sensor_noise: float = 0.0
    delay: float = 0.0
    sensor_period: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "noise", nonnegative("noise", self.noise))
        object.__setattr__(self, "sensor_noise", nonnegative("sensor_noise", self.sensor_noise))
        object.__setattr__(self, "delay", nonnegative("delay", self.delay))
        if self.sensor_period is not None:
            period = nonnegative("sensor_period", self.sensor_period)
            if period == 0.0:
                raise ValueError("`sensor_period` must be positive (or None: every integration step).")
            object.__setattr__(self, "sensor_period", period)

    @property
    def is_deterministic(self) -> bool:
        """No noise and no delay: the deterministic model."""
        return self.noise == 0.0 and self.sensor_noise == 0.0 and self.delay == 0.0

    @property
    def is_stochastic(self) -> bool:
        return self.noise > 0.0 or self.sensor_noise > 0.0

    def check_run(self, t_final: float) -> None:
        """Refuse a delay at least as long as the run (the law would never see a measurement)."""
        if self.delay > 0.0 and self.delay >= t_final:
            raise ValueError(
                f"`delay` = {self.delay:g} is not shorter than `t_final` = {t_final:g}: the pursuer would never use a "
                f"measurement; give a delay below t_final."
            )

    def step_grid(self, t_final: float, dt: float) -> tuple[int, int]:
        """The fixed-step grid of a run to ``t_final`` with step ``dt``: (steps, sensor period in steps).

        The rules every fixed-step path (:func:`herdkit.stochastic.simulate_sde`,
        :func:`herdkit.engine.simulate_noisy_flocks`) applies: ``dt`` divides ``t_final``; the
        sensor period (None: every step) is a whole number of steps, and a period past the end
        samples once (``steps + 1``); a delay is 0 or at least one step. Each is refused in one
        sentence otherwise. ``t_final`` and ``dt`` must already be positive and finite.
        """
        ratio = t_final / dt
        n_steps = int(round(ratio)) if math.isfinite(ratio) else 0
        if n_steps < 1 or abs(n_steps * dt - t_final) > STEP_SNAP * t_final:
            raise ValueError(f"`t_final` = {t_final:g} is not a multiple of `dt` = {dt:g}; give a step that "
                             f"divides it.")
        period = dt if self.sensor_period is None else self.sensor_period
        q = period / dt
        if math.isinf(q) or q > n_steps + 1:  # a period past the end: one sample, at t = 0
            p_steps = n_steps + 1
        else:
            p_steps = int(round(q))
            if p_steps < 1 or abs(p_steps * dt - period) > STEP_SNAP * period:
                raise ValueError(f"`sensor_period` = {period:g} is not a multiple of `dt` = {dt:g}; give a sensor "
                                 f"period of a whole number of steps.")
        if 0.0 < self.delay < dt * (1.0 - STEP_SNAP):
            raise ValueError(f"`delay` = {self.delay:g} is shorter than the step `dt` = {dt:g}; give a delay of 0 "
                             f"or at least one step, or a smaller `dt`.")
        return n_steps, p_steps

    def describe(self) -> str:
        parts = []
        if self.noise:
            parts.append(f"evader noise {self.noise:g}")
        if self.sensor_noise:
            period = "every step" if self.sensor_period is None else f"every {self.sensor_period:g}"
            parts.append(f"sensor noise {self.sensor_noise:g} ({period})")
        if self.delay:
            parts.append(f"delay {self.delay:g}")
        return ", ".join(parts) or "no noise, no delay"

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "Disturbance":
        if not isinstance(data, dict):
            raise TypeError(f"a disturbance must be a table of noise, sensor_noise, delay, sensor_period, got "
                            f"{type(data).__name__}.")
        unknown = set(data) - {"noise", "sensor_noise", "delay", "sensor_period"}
        if unknown:
            raise ValueError(f"unknown disturbance key {sorted(unknown)[0]!r}; its keys are noise, sensor_noise, delay, "
                             f"sensor_period.")
        return cls(**data)


def as_disturbance(obj: Any = None, **values: Any) -> Disturbance:
    """A Disturbance from None (none), a Disturbance, a dict, or keyword values (noise=, sensor_noise=, delay=)."""
    if obj is None:
        return Disturbance(**values)
    if values:
        raise TypeError("give either a Disturbance or its values (noise, sensor_noise, delay), not both.")
    if isinstance(obj, Disturbance):
        return obj
    if isinstance(obj, dict):
        return Disturbance.from_dict(obj)
    raise TypeError(f"`disturbance` must be a herdkit Disturbance or a dict, got {type(obj).__name__}.")

