"""A follower once the leader has settled: the lone-evader field of the circle law with the pursuer's radius R*.

Under the spiral law the pursuer's radius is fed back from the leader (the farthest
evader at the start): r_p = R e^{k1 (r0 − κ)}. Once the leader sits at its equilibrium
r0* (the smallest equilibrium of :func:`herdkit.equilibria` at κ, Theorem 13 of the
paper), the pursuer circles at the fixed radius R* = R e^{k1 (r0* − κ)} at the rate ω,
and every other evader (a follower) moves in the frame turning with it exactly as a
lone evader under the circle law with R = R*. Its equilibria are those of
:func:`herdkit.equilibria.follower_equilibria`: the leader's own (stable) and, when
k/(ω R*³) < 2/(3√3), a saddle; its basin is bounded by the saddle's stable manifold,
like the circle law's.

So a follower's certificate is a circle-law certificate (ellipse or polygon) of the
model :func:`follower_model` returns. R* is the float that :func:`herdkit.equilibria.equilibria`
computes (to a few ulps of the true value); the certificate is exact for that R,
and says nothing about the transient before the leader settles (the brute-force map of
:func:`herdkit.basin` with ``case="follower"`` includes that transient, so it is the
basin of a different question).
"""

from __future__ import annotations

from typing import Any

from ..model import Model, as_model
from . import _arb

__all__ = ["follower_model"]


def follower_model(params: Any, kappa: float | None = None) -> tuple[Model, Any]:
    """(the follower's model once the leader has settled, the leader's equilibrium) for the spiral law at κ.

    The model is ``params``' with k1 = 0 and R = R*, the pursuer's radius at the leader's
    equilibrium (see the module docstring); κ defaults to :data:`herdkit.params.DEFAULT_KAPPA`.
    """
    from .._validate import positive
    from ..equilibria import common_equilibrium
    from ..params import DEFAULT_KAPPA

    model = as_model(params)
    _arb.check_model(model)
    if model.is_circle_law:
        raise ValueError("the follower case needs the spiral law (`k1` > 0); under the circle law every evader "
                         "is a lone evader already.")
    k = positive("kappa", DEFAULT_KAPPA if kappa is None else kappa)
    lead = common_equilibrium(params, k)
    if lead is None:
        raise ValueError(f"the leader has no equilibrium at kappa = {k:g}, so the pursuer does not settle on a "
                         "circle and the followers have no autonomous field.")
    return model.with_(k1=0.0, R=float(lead.pursuer_radius)), lead
