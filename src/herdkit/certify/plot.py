"""Drawing a certificate: the certified set (polygon or ellipse) and its equilibrium on matplotlib axes."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["certificate_outline", "plot_certificate"]


def certificate_outline(cert: Any, n: int = 400) -> np.ndarray:
    """The boundary (m, 2) of a certificate's set, closed (the first point repeated at the end).

    A polygon's vertices as they are; an ellipse {(x − c)ᵀ A (x − c) ≤ 1} as ``n`` points
    c + A^(−1/2) (cos t, sin t).
    """
    from .ellipse import EllipseCertificate
    from .polygon import PolygonCertificate

    if isinstance(cert, PolygonCertificate):
        V = np.asarray(cert.vertices, dtype=float)
    elif isinstance(cert, EllipseCertificate):
        w, Q = np.linalg.eigh(np.asarray(cert.A, dtype=float))
        t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
        V = np.asarray(cert.center, dtype=float) + (Q @ (np.vstack([np.cos(t), np.sin(t)]) / np.sqrt(w)[:, None])).T
    else:
        raise TypeError(f"`cert` must be an EllipseCertificate or a PolygonCertificate, got {type(cert).__name__}.")
    return np.vstack([V, V[:1]])


def plot_certificate(cert: Any, ax: Any = None, *, label: str | None = None, fill: bool = False, **style: Any):
    """Draw the certified set's boundary (and its equilibrium, a dot) on ``ax`` (a new figure when None).

    ``style``: matplotlib line options (colour, width, ...); ``fill`` shades the set.
    Returns the axes. The figure is not attached to pyplot.
    """
    from ..plotting import new_axes

    _, ax = new_axes(ax)
    V = certificate_outline(cert)
    if label is None:
        kind = "polygon" if hasattr(cert, "vertices") else "ellipse"
        label = f"certified {kind} (area {cert.area:.4g})" if cert.certified else f"{kind}, not certified"
    line, = ax.plot(V[:, 0], V[:, 1], label=label, **style)
    if fill:
        ax.fill(V[:, 0], V[:, 1], color=line.get_color(), alpha=0.15, lw=0)
    c = cert.equilibrium.center
    ax.plot([c[0]], [c[1]], "o", ms=4, color=line.get_color())
    ax.set_aspect("equal")
    return ax
