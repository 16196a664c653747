"""Linear stability of the equilibria: analytic Jacobians of the paper, numeric ones of the model.

State of a flock in the rotating polar frame: (r0, ψ0, r1, ψ1, ...), the leader
(farthest evader, the paper's evader 0) first. At a common equilibrium (r*, ψ*) with
pursuer radius R* the Jacobian is block lower-triangular (Appendix B):

    J = [[J1, 0, ...], [B, J2, 0, ...], [B, 0, J2, ...], ...],

* J1 — the leader's own 2×2 block (eq. ``jacobian for farthest``, Appendix A); it
  contains the terms from dR*/dr0 = k1 R*;
* J2 — a follower's own block (eq. ``jacobian for other``, Appendix B), the same
  for every follower; equal to J1 when k1 = 0;
* B — how a follower responds to the leader's radius (through the pursuer radius).

With s = sin ψ*, c = cos ψ* (so r* = R* c):

    J2 = [[k/(R* s)³, k/(R* s)²], [−k/(r* R* s)², −2k c/(r* R*² s³)]],
    J1 = J2 + [[−k k1 c/(R*² s³), 0], [−2 k k1/(r* R*² s²), 0]],
    B  =      [[−k k1 c/(R*² s³), 0], [−2 k k1/(r* R*² s²), 0]].

The paper's J1 and J2 agree with these (and with the numerics); its circle-law J
(Section 5.2) has a wrong (2, 1) entry and its trace/determinant steps have slips —
see ``herdkit/paper/errata.md``. Every analytic matrix here is tested against
:func:`numeric_flock_jacobian`, central differences of :func:`herdkit.dynamics.rhs_rpsi`
and :func:`herdkit.dynamics.rhs_uv` (the model's one right-hand side; complex-step
differentiation cannot pass through its ``np.hypot`` and float casts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import refuse_overflow
from .dynamics import rhs_rpsi, rhs_uv
from .equilibria import (
    Condition,
    Equilibrium,
    _check_kappa,
    _check_params,
    conditions,
    equilibrium_report,
)
from .params import HerdingParams

__all__ = [
    "KINDS",
    "leader_jacobian",
    "follower_jacobian",
    "coupling_block",
    "flock_jacobian",
    "numeric_jacobian",
    "numeric_flock_jacobian",
    "circle_law_eigenvalues",
    "jacobian_invariants",
    "classify",
    "Stability",
    "stability",
    "TheoryReport",
    "theory_report",
]

Array = NDArray[np.float64]

KINDS = ("stable", "saddle", "unstable", "center", "degenerate")
"""Values of :attr:`Stability.kind`; ``degenerate`` means a zero eigenvalue (a double root)."""


def _pieces(params: HerdingParams, eq: Equilibrium) -> tuple[float, float, float, float]:
    s, c = math.sin(eq.psi), math.cos(eq.psi)
    return eq.r, eq.pursuer_radius, s, c


@refuse_overflow
def follower_jacobian(params: HerdingParams, eq: Equilibrium) -> Array:
    """J2, a follower's 2×2 Jacobian in (r, ψ) at ``eq`` (eq. ``jacobian for other``, Appendix B).

    [[k/(R* s)³, k/(R* s)²], [−k/(r* R* s)², −2k c/(r* R*² s³)]] with s = sin ψ*,
    c = cos ψ*. For the circle law (R* = R) it is the Jacobian J of Theorem 23 with
    the (2, 1) entry corrected (errata).
    """
    params = _check_params(params)
    r, Rs, s, c = _pieces(params, eq)
    k = params.k
    return np.array(
        [
            [k / (Rs * s) ** 3, k / (Rs * s) ** 2],
            [-k / (r * Rs * s) ** 2, -2.0 * k * c / (r * Rs**2 * s**3)],
        ]
    )


@refuse_overflow
def coupling_block(params: HerdingParams, eq: Equilibrium) -> Array:
    """B = ∂(ṙ_i, ψ̇_i)/∂(r0, ψ0) of a follower at ``eq``: [[−k k1 c/(R*² s³), 0], [−2k k1/(r* R*² s²), 0]].

    The leader acts only through the pursuer radius R e^{k1 (r0 − κ)}, whose
    derivative in r0 is k1 R*; the paper calls B "not relevant" and does not print it.
    Zero for the circle law.
    """
    params = _check_params(params)
    r, Rs, s, c = _pieces(params, eq)
    k, k1 = params.k, params.k1
    return np.array([[-k * k1 * c / (Rs**2 * s**3), 0.0], [-2.0 * k * k1 / (r * Rs**2 * s**2), 0.0]])


@refuse_overflow
def leader_jacobian(params: HerdingParams, eq: Equilibrium) -> Array:
    """J1, the farthest evader's 2×2 Jacobian in (r, ψ) at ``eq`` (eq. ``jacobian for farthest``, Appendix A).

    Written as the paper prints it:
    [[k(1 − R k1 c e^{k1(r*−κ)})/(R* s)³, k/(R* s)²],
    [−k(2 k1 r* + 1)/(r* R* s)², −2k c/(r* R*² s³)]], with R e^{k1(r*−κ)} = R*;
    it equals J2 + B (tested).
    """
    params = _check_params(params)
    r, Rs, s, c = _pieces(params, eq)
    k, k1 = params.k, params.k1
    return np.array(
        [
            [k * (1.0 - Rs * k1 * c) / (Rs * s) ** 3, k / (Rs * s) ** 2],
            [-k * (2.0 * k1 * r + 1.0) / (r * Rs * s) ** 2, -2.0 * k * c / (r * Rs**2 * s**3)],
        ]
    )


@refuse_overflow
def flock_jacobian(
    params: HerdingParams,
    eq: Equilibrium,
    n_evaders: int = 2,
    *,
    followers: Sequence[Equilibrium] | None = None,
) -> Array:
    """The block lower-triangular (2n)×(2n) Jacobian at an equilibrium of the flock (Appendix B).

    State order (r0, ψ0, r1, ψ1, ...), the leader first; the blocks are J1 on the
    leader's diagonal, J2 on every follower's, B in the first block column.

    Parameters
    ----------
    params : HerdingParams
    eq : Equilibrium
        The leader's equilibrium.
    n_evaders : int, default 2
        Flock size when ``followers`` is not given: every follower sits at ``eq``
        (the common equilibrium of Theorem 13).
    followers : sequence of Equilibrium, optional
        Each follower's own equilibrium (from :func:`herdkit.follower_equilibria`,
        e.g. the saddle the paper's Theorem 13 misses); overrides ``n_evaders``.
    """
    params = _check_params(params)
    if followers is None:
        if isinstance(n_evaders, bool) or not isinstance(n_evaders, (int, np.integer)) or n_evaders < 1:
            raise ValueError(f"`n_evaders` must be a positive integer, got {n_evaders!r}.")
        followers = [eq] * (int(n_evaders) - 1)
    followers = list(followers)
    for f in followers:
        if not isinstance(f, Equilibrium):
            raise TypeError(f"`followers` must hold Equilibrium objects, got {type(f).__name__}.")
        if abs(f.pursuer_radius - eq.pursuer_radius) > 1e-9 * eq.pursuer_radius:
            raise ValueError(
                "every follower equilibrium must share the leader's pursuer radius "
                f"{eq.pursuer_radius:.12g}; got {f.pursuer_radius:.12g} (use follower_equilibria(params, leader=eq))."
            )
    n = 1 + len(followers)
    J = np.zeros((2 * n, 2 * n))
    J[:2, :2] = leader_jacobian(params, eq)
    for i, f in enumerate(followers, start=1):
        J[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = follower_jacobian(params, f)
        J[2 * i : 2 * i + 2, :2] = coupling_block(params, f)
    return J


def numeric_jacobian(fun: Callable[[Array], ArrayLike], x: ArrayLike, *, step: ArrayLike | None = None) -> Array:
    """Jacobian of ``fun`` at ``x`` by Richardson-extrapolated central differences (error O(h⁴)).

    Parameters
    ----------
    fun : callable
        Maps a 1-D array of shape (m,) to an array of shape (p,).
    x : array_like, shape (m,)
    step : float or array_like, optional
        Steps h per coordinate; default 1e-3 · max(|x_j|, 1e-3). Differences use
        h and h/2: D = (4 D(h/2) − D(h)) / 3.

    Returns
    -------
    ndarray, shape (p, m)
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise ValueError(f"`x` must be a 1-D array, got shape {x.shape}.")
    h = 1e-3 * np.maximum(np.abs(x), 1e-3) if step is None else np.broadcast_to(np.asarray(step, float), x.shape)
    f0 = np.asarray(fun(x), dtype=float)
    J = np.empty((f0.size, x.size))
    for j in range(x.size):
        e = np.zeros_like(x)

        def central(hj: float) -> Array:
            e[j] = hj
            return (np.asarray(fun(x + e), float) - np.asarray(fun(x - e), float)) / (2.0 * hj)

        J[:, j] = (4.0 * central(h[j] / 2.0) - central(h[j])) / 3.0
    return J


def numeric_flock_jacobian(
    params: HerdingParams,
    kappa: float | None,
    state: ArrayLike,
    *,
    frame: str = "rpsi",
    step: ArrayLike | None = None,
) -> Array:
    """Numeric Jacobian of the model's right-hand side for a flock, leader first.

    Parameters
    ----------
    params : HerdingParams
    kappa : float or None
        κ; needed for the spiral law.
    state : array_like, shape (n, 2)
        Flock state in ``frame``: (r_i, ψ_i) rows for ``"rpsi"`` or (u_i, v_i) for
        ``"uv"``; row 0 is the leader.
    frame : {"rpsi", "uv"}
        Differentiates :func:`herdkit.dynamics.rhs_rpsi` or :func:`~herdkit.dynamics.rhs_uv`.

    Returns
    -------
    ndarray, shape (2n, 2n)
    """
    params = _check_params(params)
    kappa_f = _check_kappa(params, kappa, required=True)
    kappa_v = 0.0 if kappa_f is None else kappa_f
    if frame not in ("rpsi", "uv"):
        raise ValueError(f"`frame` must be 'rpsi' or 'uv', got {frame!r}.")
    s = np.asarray(state, dtype=float)
    if s.ndim != 2 or s.shape[1] != 2:
        raise ValueError(f"`state` must have shape (n, 2), got shape {s.shape}.")
    n = s.shape[0]
    rhs = rhs_rpsi if frame == "rpsi" else rhs_uv

    def fun(x: Array) -> Array:
        return rhs(x.reshape(n, 2), params, kappa_v, 0).ravel()

    return numeric_jacobian(fun, s.ravel(), step=step)


def circle_law_eigenvalues(params: HerdingParams, r: float) -> Array:
    """Eigenvalues of the circle law's Jacobian at radius r by the paper's formula (eq. ``special_eigen_value``).

    λ± = (−k ± √(9k² − 4ω²(R² − r²)³)) / (2 (R² − r²)^{3/2}), complex when the
    radicand is negative. Valid at an equilibrium r (a root of r³ − R² r + k/ω = 0).
    """
    params = _check_params(params)
    k, w, R = params.k, params.omega, params.R
    gap = R * R - r * r
    root = np.sqrt(complex(9.0 * k * k - 4.0 * w * w * gap**3))
    return np.array([(-k + root), (-k - root)]) / (2.0 * gap**1.5)


def jacobian_invariants(params: HerdingParams, eq: Equilibrium) -> dict[str, float]:
    """Trace and determinant of J1 and J2 in closed form, with c = cos ψ*, s = sin ψ*.

    tr J1 = −k (1 + k1 r*)/(R* s)³, det J1 = k² (1 − 3c² + 2 k1 r*)/(R*⁶ s⁶ c²);
    tr J2 = −k/(R* s)³,            det J2 = k² (1 − 3c²)/(R*⁶ s⁶ c²).
    So J2 is stable iff cos² ψ* < 1/3, i.e. r* < R*/√3; J1's trace is always negative.
    """
    params = _check_params(params)
    r, Rs, s, c = _pieces(params, eq)
    k, k1 = params.k, params.k1
    den = Rs**6 * s**6 * c * c
    return {
        "leader_trace": -k * (1.0 + k1 * r) / (Rs * s) ** 3,
        "leader_det": k * k * (1.0 - 3.0 * c * c + 2.0 * k1 * r) / den,
        "follower_trace": -k / (Rs * s) ** 3,
        "follower_det": k * k * (1.0 - 3.0 * c * c) / den,
    }


def classify(eigenvalues: ArrayLike, *, rtol: float = 1e-9) -> tuple[str, str]:
    """(kind, detail) of a set of eigenvalues.

    ``kind``: ``stable`` (all Re λ < 0), ``unstable`` (all > 0), ``saddle`` (both
    signs), ``center`` (all Re λ = 0, none zero), ``degenerate`` (a zero eigenvalue
    with no positive real part, e.g. at a double root). A real part counts as zero
    when |Re λ| ≤ rtol · max |λ|. ``detail``: ``node``/``focus`` for (un)stable sets
    (focus when any eigenvalue is complex), else repeats ``kind``.
    """
    lam = np.asarray(eigenvalues, dtype=complex).ravel()
    scale = float(np.max(np.abs(lam))) if lam.size else 0.0
    tol = rtol * scale
    re = lam.real
    pos, neg = bool(np.any(re > tol)), bool(np.any(re < -tol))
    zero = np.abs(re) <= tol
    complex_pair = bool(np.any(np.abs(lam.imag) > tol))
    if pos and neg:
        return "saddle", "saddle"
    if np.any(np.abs(lam) <= tol):
        return "degenerate", "degenerate"
    if np.any(zero):
        return ("center", "center") if np.all(zero) else ("degenerate", "degenerate")
    kind = "stable" if neg else "unstable"
    return kind, "focus" if complex_pair else "node"


def _sorted_eigs(lam: ArrayLike) -> Array:
    lam = np.asarray(lam, dtype=complex)
    return lam[np.lexsort((-lam.imag, -lam.real))]


@dataclass(frozen=True)
class Stability:
    """Linear stability of one equilibrium.

    Attributes
    ----------
    jacobian, follower_jacobian, coupling : ndarray, shape (2, 2)
        J1, J2 and B in (r, ψ) (analytic; see the module docstring).
    eigenvalues : ndarray of complex
        Of J1: the farthest evader's system (for k1 = 0, every evader's).
    follower_eigenvalues : ndarray of complex
        Of J2 (equal to ``eigenvalues`` for k1 = 0).
    kind, detail : str
        :func:`classify` of ``eigenvalues``.
    rate : float
        −max Re λ of J1: the exponential convergence rate when stable (negative when not).
    follower_kind, follower_rate : str, float
        The same for J2.
    flock_kind, flock_rate : str, float
        For the whole flock (eigenvalues of J1 and J2 together, the block-triangular J):
        whether a flock with followers converges to this common equilibrium.
    """

    jacobian: Array
    follower_jacobian: Array
    coupling: Array
    eigenvalues: Array
    follower_eigenvalues: Array
    kind: str
    detail: str
    rate: float
    follower_kind: str
    follower_rate: float
    flock_kind: str
    flock_rate: float

    def to_dict(self) -> dict[str, Any]:
        pairs = lambda lam: [[float(z.real), float(z.imag)] for z in lam]  # noqa: E731
        return {
            "eigenvalues": pairs(self.eigenvalues),
            "follower_eigenvalues": pairs(self.follower_eigenvalues),
            "kind": self.kind,
            "detail": self.detail,
            "rate": self.rate,
            "follower_kind": self.follower_kind,
            "follower_rate": self.follower_rate,
            "flock_kind": self.flock_kind,
            "flock_rate": self.flock_rate,
            "jacobian": self.jacobian.tolist(),
            "follower_jacobian": self.follower_jacobian.tolist(),
            "coupling": self.coupling.tolist(),
        }


@refuse_overflow
def stability(params: HerdingParams, eq: Equilibrium) -> Stability:
    """Eigenvalues, kind and convergence rate of ``eq`` for the leader, a follower and the flock.

    Parameters
    ----------
    params : HerdingParams
    eq : Equilibrium
        An equilibrium of the leader's system (from :func:`herdkit.equilibria`).

    Returns
    -------
    Stability
    """
    params = _check_params(params)
    if not isinstance(eq, Equilibrium):
        raise TypeError(f"`eq` must be an Equilibrium (from herdkit.equilibria), got {type(eq).__name__}.")
    J1, J2, B = leader_jacobian(params, eq), follower_jacobian(params, eq), coupling_block(params, eq)
    lam1 = _sorted_eigs(np.linalg.eigvals(J1))
    lam2 = lam1.copy() if params.is_circle_law else _sorted_eigs(np.linalg.eigvals(J2))
    kind, detail = classify(lam1)
    fkind, _ = classify(lam2)
    both = np.concatenate([lam1, lam2])
    flock_kind, _ = classify(both)
    if eq.multiplicity > 1:
        # A double root is a saddle-node: det J1 = 0 exactly, whatever rounding leaves.
        kind = detail = "degenerate"
        if params.is_circle_law:
            fkind = "degenerate"
        if flock_kind != "saddle":
            flock_kind = "degenerate"
    return Stability(
        jacobian=J1,
        follower_jacobian=J2,
        coupling=B,
        eigenvalues=lam1,
        follower_eigenvalues=lam2,
        kind=kind,
        detail=detail,
        rate=float(-np.max(lam1.real)),
        follower_kind=fkind,
        follower_rate=float(-np.max(lam2.real)),
        flock_kind=flock_kind,
        flock_rate=float(-np.max(both.real)),
    )


@dataclass(frozen=True)
class TheoryReport:
    """Everything ``herdkit equilibrium`` prints: conditions, equilibria and their stability.

    :meth:`to_dict` is the JSON contract of ``herdkit equilibrium --json``: ``params``, ``kappa``,
    ``conditions`` {name: {value, bound, holds, ...}} and ``equilibria``
    [{r, psi, u, v, pursuer_radius, eigenvalues, follower_eigenvalues, kind, rate, ...}],
    plus ``reason`` (why there are none, else empty).
    """

    params: HerdingParams
    kappa: float | None
    conditions: dict[str, Condition]
    equilibria: tuple[Equilibrium, ...]
    stabilities: tuple[Stability, ...]
    reason: str = ""

    def to_dict(self) -> dict[str, Any]:
        rows = []
        for eq, st in zip(self.equilibria, self.stabilities):
            rows.append({**eq.to_dict(), **st.to_dict()})
        return {
            "params": self.params.to_dict(),
            "kappa": self.kappa,
            "conditions": {name: c.to_dict() for name, c in self.conditions.items()},
            "equilibria": rows,
            "reason": self.reason,
        }


@refuse_overflow
def theory_report(params: HerdingParams, kappa: float | None = None) -> TheoryReport:
    """Conditions, all equilibria and their stability for one parameter set (never refused).

    Parameters
    ----------
    params : HerdingParams
    kappa : float, optional
        κ = r0(0); required for the spiral law, ignored for the circle law.
    """
    rep = equilibrium_report(params, kappa)
    return TheoryReport(
        params=rep.params,
        kappa=rep.kappa,
        conditions=rep.conditions if rep.conditions else conditions(params, kappa),
        equilibria=rep.equilibria,
        stabilities=tuple(stability(rep.params, e) for e in rep.equilibria),
        reason=rep.reason,
    )
