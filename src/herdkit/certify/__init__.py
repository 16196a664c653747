"""Certified regions of attraction: computer-assisted proofs in rigorous (ball) arithmetic.

* :mod:`._arb` — enclosures of a lone evader's turning-frame field and its Jacobian over
  boxes, evaluated from the model layer's own formulas in python-flint's ``arb`` balls;
* :mod:`.equilibrium` — equilibria proved to exist, uniquely, in a box (Krawczyk test),
  and classified (stable, saddle) from the Jacobian's enclosure;
* :mod:`.ellipse` — Lyapunov ellipses proved inside the basin by branch and bound over
  boxes, and the largest such ellipse of a given shape;
* :mod:`.polygon` — polygons hugging the exact basin of the circle law, or trapping the spiral
  leader around the circle r = κ, proved positively invariant, with one equilibrium and no
  cycle (Poincaré–Bendixson, Bendixson–Dulac);
* :mod:`.follower` — a follower once the leader has settled, as a lone evader of the circle law at R*;
* :mod:`.plot` — the certified set drawn on matplotlib axes;
* :mod:`.certificate` — certificates as JSON files of exact numbers, re-verified from the
  file alone.
"""

from .certificate import CheckResult, check_certificate, read_certificate, write_certificate
from .ellipse import EllipseCertificate, certify_ellipse, disc_radius, largest_certified_ellipse
from .equilibrium import EquilibriumEnclosure, enclose_equilibrium, equilibrium_enclosures, krawczyk
from .follower import follower_model
from .plot import certificate_outline, plot_certificate
from .polygon import PolygonCertificate, basin_polygon, certify_polygon, spiral_polygon

__all__ = [
    "EquilibriumEnclosure",
    "enclose_equilibrium",
    "equilibrium_enclosures",
    "krawczyk",
    "EllipseCertificate",
    "certify_ellipse",
    "largest_certified_ellipse",
    "disc_radius",
    "PolygonCertificate",
    "certify_polygon",
    "basin_polygon",
    "spiral_polygon",
    "follower_model",
    "plot_certificate",
    "certificate_outline",
    "CheckResult",
    "check_certificate",
    "read_certificate",
    "write_certificate",
]
