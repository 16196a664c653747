"""Metrics of a basin map: fractions, basin entropy, the uncertainty exponent, the boundary's dimension.

:func:`basin_metrics` measures a map of :func:`herdkit.basin` or :func:`herdkit.adaptive_basin`
(or any 2-D integer array of labels) on its own cells; :func:`basin_stability` is the separate
Monte Carlo estimate of Menck et al. from uniform random starts labelled by the engine.

Every distinct label is an outcome of its own: each equilibrium index, undecided (−1),
escaped (−2) and collided (−3). Undecided cells are counted apart and are never part of a basin;
a boundary between, say, the basin and undecided cells counts as a boundary like any other.

**Fractions.** For each label, the share p = m / M of the M cells carrying it and the binomial
standard error √(p(1 − p)/M): the standard error of the same share measured on M independent
uniform random starts (basin stability, Menck et al. 2013). A regular grid is not a random
sample; its error is deterministic (for a smooth boundary of length L it is at most about
√2 · L · h / area for cells of size h) and usually smaller, so read the standard error as the
precision of a random sample of the same size.

**Basin entropy** (Daza, Wagemakers, Georgeot, Guéry-Odelin, Sanjuán, Sci. Rep. 6:31416, 2016).
The map is cut into N boxes of ε × ε cells (ε = ``box``; the cells beyond the last full box
along each side are left out, ``entropy_cells`` says how many were used). In box i, p_ij is the
share of its cells with label j and S_i = Σ_j p_ij log(1/p_ij) (natural log). The basin entropy
is S_b = (1/N) Σ_i S_i, and the boundary basin entropy S_bb = (1/N_b) Σ_i S_i over the N_b boxes
that hold more than one label. S_bb > log 2 is Daza et al.'s sufficient condition for a fractal
boundary (``fractal_by_log2``); S_bb ≤ log 2 does not prove the boundary smooth.

**Uncertainty exponent** (Grebogi, McDonald, Ott, Yorke, Phys. Lett. A 99:415, 1983). A start is
ε-uncertain when a perturbation of size ε changes its label; the uncertain share scales as
f(ε) ~ ε^α, α = 1 for a smooth boundary and α < 1 for a fractal one, whose dimension is
D = 2 − α. On the grid, a cell is k-uncertain when one of the four cells k cells away along a
row or column has another label; f(k) is the share of k-uncertain cells among the cells at least
k_max from the map's edge (the same cells for every k), for k = 1, 2, 4, …, k_max. α is the
least-squares slope of log f against log k, with the two-sided t interval of the slope
(n − 2 degrees of freedom for n scales).

**Box-counting dimension of the boundary.** A boundary cell is one whose upper or right neighbour
has another label (each edge between two labels marks one cell). For box sizes s = 2, 4, …, s_max
cells, B(s) counts the aligned s × s boxes that hold a boundary cell; the dimension is minus the
least-squares slope of log B against log s, with the same t interval. (Size 1, the cells
themselves, is left out: at that scale the raster's staircase is measured, not the boundary.)
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._progress import Progress, reporter
from .._validate import MAX_MEMORY, integer
from ..params import HerdingParams, check_collision_distance
from .basin import BYTES_PER_CELL, DEFAULT_ATOL, DEFAULT_RTOL, DEFAULT_T_FINAL, COLLIDED, ESCAPED, UNDECIDED, BasinResult

__all__ = ["basin_metrics", "BasinMetrics", "basin_entropy", "basin_stability", "BasinStability", "check_metrics_grid",
           "uncertain_fractions", "boundary_cells", "box_counts", "label_name", "DEFAULT_BOX", "DEFAULT_CONFIDENCE"]

DEFAULT_BOX = 5
"""Side ε of the basin-entropy boxes in cells (Daza et al. 2016 use ε = 5)."""
DEFAULT_CONFIDENCE = 0.95
"""Confidence level of the intervals of the fitted exponents."""


def label_name(label: int) -> str:
    """The name of a label in counts and JSON: ``equilibrium_j``, ``undecided``, ``escaped`` or ``collided``."""
    names = {UNDECIDED: "undecided", ESCAPED: "escaped", COLLIDED: "collided"}
    if label >= 0:
        return f"equilibrium_{label}"
    return names.get(label, f"label_{label}")


def _powers(lo: int, hi: int) -> list[int]:
    out, k = [], lo
    while k <= hi:
        out.append(k)
        k *= 2
    return out


def _default_scale(n: int) -> int:
    """The largest power of two ≤ n / 8."""
    k = 1
    while 2 * k <= n // 8:
        k *= 2
    return k


def _check_box(n: int, box: Any) -> int:
    box = integer("box", box, minimum=2, what=" (cells a side of an entropy box)")
    if n < 2 * box:
        raise ValueError(f"the basin entropy's boxes of `box` = {box} cells need a `grid` of at least {2 * box} "
                         f"cells a side (two boxes), got {n}; use a smaller box or a larger grid.")
    return box


def check_metrics_grid(shape: Any, *, box: Any = DEFAULT_BOX, max_shift: Any = None,
                       max_box: Any = None) -> tuple[int, int, int]:
    """``(box, max_shift, max_box)`` for a map of ``shape`` (rows, cols), or one sentence why the grid is too small.

    The limits: ``box`` ≥ 2 with at least two boxes along each side; shifts 1, 2, 4, … up to
    ``max_shift`` (default the largest power of two ≤ n/8, n the shorter side) with at least
    three scales and ``max_shift`` ≤ n/4; box sizes 2, 4, … up to ``max_box`` (same default)
    with at least three sizes and ``max_box`` ≤ n/4. The default scales need n ≥ 64.
    """
    rows, cols = (int(s) for s in shape)
    n = min(rows, cols)
    box = integer("box", box, minimum=2, what=" (cells a side of an entropy box)")
    if max_shift is not None:
        max_shift = integer("max_shift", max_shift, minimum=4, what=" (shifts 1, 2, 4, …: at least three scales)")
    if max_box is not None:
        max_box = integer("max_box", max_box, minimum=8, what=" (box sizes 2, 4, 8, …: at least three sizes)")
    needs = {f"two entropy boxes of `box` = {box} cells a side": 2 * box,
             ("uncertainty shifts 1, 2, 4 within an eighth of the map" if max_shift is None
              else f"shifts up to `max_shift` = {max_shift} within a quarter of the map"): 4 * (max_shift or 8),
             ("box-counting boxes of 2, 4, 8 cells within an eighth of the map" if max_box is None
              else f"box-counting boxes up to `max_box` = {max_box} within a quarter of the map"): 4 * (max_box or 16)}
    need = max(needs.values())
    if n < need:
        why = ", ".join(k for k, v in needs.items() if v > n)
        raise ValueError(f"the basin metrics need a `grid` of at least {need} cells a side ({why}), got {n}.")
    max_shift = _default_scale(n) if max_shift is None else max_shift
    max_box = _default_scale(n) if max_box is None else max_box
    return box, max_shift, max_box


def _labels_of(result: Any) -> np.ndarray:
    lab = result.labels if isinstance(result, BasinResult) else result
    if isinstance(lab, (list, tuple)) or (not isinstance(lab, np.ndarray) and hasattr(lab, "__array__")):
        lab = np.asarray(lab)  # a nested list, or an array-like such as a Zarr array
    if not isinstance(lab, np.ndarray):
        raise TypeError(f"`result` must be a BasinResult or a 2-D integer array of labels, got {type(result).__name__}.")
    if lab.ndim != 2:
        raise ValueError(f"`result` must be a 2-D map of labels, got an array of shape {lab.shape}.")
    if lab.dtype == bool:
        return lab.astype(np.int8)
    if not np.issubdtype(lab.dtype, np.integer):
        raise TypeError(f"`result` labels must be integers, got dtype {lab.dtype}.")
    return lab


def _t_quantile(confidence: float, dof: int) -> float:
    from scipy.stats import t

    return float(t.ppf(0.5 + confidence / 2, dof))


def _fit_slope(x: np.ndarray, y: np.ndarray, confidence: float) -> tuple[float, float, tuple[float, float]]:
    """Least-squares slope of y on x, its standard error and its two-sided t interval."""
    n = x.size
    xm = x - x.mean()
    sxx = float(np.sum(xm * xm))
    slope = float(np.sum(xm * (y - y.mean())) / sxx)
    resid = y - (y.mean() + slope * xm)
    se = math.sqrt(max(float(np.sum(resid * resid)), 0.0) / (n - 2) / sxx)
    half = _t_quantile(confidence, n - 2) * se
    return slope, se, (slope - half, slope + half)


def _box_entropy(lab: np.ndarray, box: int) -> tuple[float, float | None, int, int, int]:
    """(S_b, S_bb, boxes, boundary boxes, cells used) with boxes of ``box`` × ``box`` cells."""
    nr, nc = lab.shape[0] // box, lab.shape[1] // box
    cut = lab[:nr * box, :nc * box]
    entropy = np.zeros((nr, nc))
    mixed = np.zeros((nr, nc), dtype=bool)
    for value in np.unique(cut):
        p = (cut == value).reshape(nr, box, nc, box).sum(axis=(1, 3)) / (box * box)
        has = (p > 0) & (p < 1)
        entropy[has] -= p[has] * np.log(p[has])
        mixed |= has
    n_b = int(mixed.sum())
    s_b = float(np.mean(entropy))
    s_bb = float(np.mean(entropy[mixed])) if n_b else None
    return s_b, s_bb, nr * nc, n_b, nr * nc * box * box


def basin_entropy(result: BasinResult | np.ndarray, *, box: int = DEFAULT_BOX) -> dict[str, Any]:
    """S_b and S_bb of a map with boxes of ``box`` × ``box`` cells (Daza et al. 2016; module docstring).

    Needs only two boxes along each side (:func:`basin_metrics` needs 64 cells a side for its scales).
    Returns a dict: ``basin_entropy``, ``boundary_basin_entropy`` (None when no box holds two labels),
    ``boxes`` (N), ``boundary_boxes`` (N_b), ``cells`` (inside the full boxes) and ``fractal_by_log2``.
    """
    lab = _labels_of(result)
    box = _check_box(min(lab.shape), box)
    s_b, s_bb, n_boxes, n_b, used = _box_entropy(lab, box)
    return {"basin_entropy": s_b, "boundary_basin_entropy": s_bb, "boxes": n_boxes, "boundary_boxes": n_b,
            "cells": used, "fractal_by_log2": s_bb is not None and s_bb > math.log(2)}


def uncertain_fractions(labels: np.ndarray, shifts: list[int]) -> tuple[np.ndarray, int]:
    """f(k) for each shift k (module docstring) and the number of cells it is measured on."""
    lab = np.asarray(labels)
    K = max(shifts)
    nr, nc = lab.shape
    core = lab[K:nr - K, K:nc - K]
    out = []
    for k in shifts:
        u = lab[K - k:nr - K - k, K:nc - K] != core
        u |= lab[K + k:nr - K + k, K:nc - K] != core
        u |= lab[K:nr - K, K - k:nc - K - k] != core
        u |= lab[K:nr - K, K + k:nc - K + k] != core
        out.append(float(np.mean(u)))
    return np.array(out), int(core.size)


def boundary_cells(labels: np.ndarray) -> np.ndarray:
    """Bool map: the cells whose upper (next row) or right (next column) neighbour has another label.

    Each edge between two labels marks one cell, so a straight boundary is one cell thick.
    """
    lab = np.asarray(labels)
    b = np.zeros(lab.shape, dtype=bool)
    b[:-1] |= lab[1:] != lab[:-1]
    b[:, :-1] |= lab[:, 1:] != lab[:, :-1]
    return b


def box_counts(labels: np.ndarray, sizes: list[int]) -> np.ndarray:
    """B(s): aligned s × s boxes holding a boundary cell, for each size s (full boxes only)."""
    b = boundary_cells(labels)
    out = []
    for s in sizes:
        nr, nc = b.shape[0] // s, b.shape[1] // s
        out.append(int(b[:nr * s, :nc * s].reshape(nr, s, nc, s).any(axis=(1, 3)).sum()))
    return np.array(out)


@dataclass
class BasinMetrics:
    """The metrics of one basin map (see the module docstring for every definition).

    Attributes
    ----------
    shape : (rows, cols)
    basin_label : int or None
        The map's basin label (None for a bare array or a map without one).
    counts, fractions, fraction_stderrs : dict label → value
        Cells per label, their share and its binomial standard error √(p(1 − p)/M).
    fraction, fraction_stderr : float or None
        The basin label's share and standard error (None without a basin label).
    basin_entropy, boundary_basin_entropy : float; float or None
        S_b and S_bb with boxes of ``box`` × ``box`` cells (S_bb None when no box is mixed).
    entropy_boxes, boundary_boxes, entropy_cells : int
        N, N_b and the cells inside the full boxes.
    fractal_by_log2 : bool
        S_bb > log 2 (a sufficient condition for a fractal boundary).
    shifts, uncertain_fraction : list
        k = 1, 2, 4, … cells and f(k); ``uncertainty_cells`` the cells f is measured on.
    uncertainty_exponent, uncertainty_exponent_stderr, uncertainty_exponent_interval
        α, its standard error and its t interval at ``confidence`` (None when some f(k) = 0:
        no boundary seen at that scale).
    box_sizes, box_counts : list
        s = 2, 4, … cells and B(s).
    boundary_dimension, boundary_dimension_stderr, boundary_dimension_interval
        The box-counting dimension (None when no box holds a boundary).
    integrated_fraction, verified_samples, unresolved, verification_disagreements
        Adaptive maps: from ``info``; a brute-force map has integrated_fraction 1 and None for the rest.
    """

    shape: tuple[int, int]
    basin_label: int | None
    counts: dict
    fractions: dict
    fraction_stderrs: dict
    fraction: float | None
    fraction_stderr: float | None
    box: int
    basin_entropy: float
    boundary_basin_entropy: float | None
    entropy_boxes: int
    boundary_boxes: int
    entropy_cells: int
    shifts: list
    uncertain_fraction: list
    uncertainty_cells: int
    uncertainty_exponent: float | None
    uncertainty_exponent_stderr: float | None
    uncertainty_exponent_interval: tuple[float, float] | None
    box_sizes: list
    box_counts: list
    boundary_dimension: float | None
    boundary_dimension_stderr: float | None
    boundary_dimension_interval: tuple[float, float] | None
    confidence: float
    integrated_fraction: float | None = None
    verified_samples: int | None = None
    unresolved: int | None = None
    verification_disagreements: int | None = None
    notes: list = field(default_factory=list)

    @property
    def fractal_by_log2(self) -> bool:
        return self.boundary_basin_entropy is not None and self.boundary_basin_entropy > math.log(2)

    @property
    def uncertainty_dimension(self) -> float | None:
        """D = 2 − α (None without α)."""
        return None if self.uncertainty_exponent is None else 2.0 - self.uncertainty_exponent

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict; per-label values are keyed by :func:`label_name`."""
        def per_label(d):
            # equilibria in order, then undecided, escaped, collided
            return {label_name(k): v for k, v in sorted(d.items(), key=lambda kv: (kv[0] < 0, abs(kv[0])))}

        def pair(iv):
            return None if iv is None else [float(iv[0]), float(iv[1])]

        d_iv = self.uncertainty_exponent_interval
        return {
            "cells": int(self.shape[0] * self.shape[1]),
            "basin_label": self.basin_label,
            "fraction": self.fraction,
            "fraction_stderr": self.fraction_stderr,
            "fractions": per_label(self.fractions),
            "fraction_stderrs": per_label(self.fraction_stderrs),
            "label_counts": per_label(self.counts),
            "undecided_fraction": self.fractions.get(UNDECIDED, 0.0),
            "entropy_box": self.box,
            "basin_entropy": self.basin_entropy,
            "boundary_basin_entropy": self.boundary_basin_entropy,
            "entropy_boxes": self.entropy_boxes,
            "boundary_boxes": self.boundary_boxes,
            "entropy_cells": self.entropy_cells,
            "fractal_by_log2": self.fractal_by_log2,
            "uncertainty_exponent": self.uncertainty_exponent,
            "uncertainty_exponent_stderr": self.uncertainty_exponent_stderr,
            "uncertainty_exponent_interval": pair(d_iv),
            "uncertainty_dimension": self.uncertainty_dimension,
            "uncertainty_dimension_interval": None if d_iv is None else [2.0 - d_iv[1], 2.0 - d_iv[0]],
            "uncertainty_shifts": list(self.shifts),
            "uncertain_fraction": list(self.uncertain_fraction),
            "uncertainty_cells": self.uncertainty_cells,
            "boundary_dimension": self.boundary_dimension,
            "boundary_dimension_stderr": self.boundary_dimension_stderr,
            "boundary_dimension_interval": pair(self.boundary_dimension_interval),
            "box_sizes": list(self.box_sizes),
            "box_counts": list(self.box_counts),
            "confidence": self.confidence,
            "integrated_fraction": self.integrated_fraction,
            "verified_samples": self.verified_samples,
            "unresolved": self.unresolved,
            "verification_disagreements": self.verification_disagreements,
            "metrics_notes": list(self.notes),
        }

    def text(self, *, adaptive: bool = True) -> list[str]:
        """Human-readable lines (the CLI's ``--metrics`` output); ``adaptive`` False leaves out the adaptive line."""
        pc = f"{self.confidence:.0%}"
        d = self.to_dict()
        shares = ", ".join(f"{k} {d['fractions'][k]:.4g} ± {d['fraction_stderrs'][k]:.2g}" for k in d["fractions"])
        lines = [f"fractions (± binomial standard error over {d['cells']} cells): {shares}"]
        sbb = "none (no box holds two labels)" if self.boundary_basin_entropy is None else \
            f"{self.boundary_basin_entropy:.4g} over {self.boundary_boxes} boundary boxes"
        lines.append(f"basin entropy S_b = {self.basin_entropy:.4g}, boundary basin entropy S_bb = {sbb} "
                     f"({self.box} x {self.box}-cell boxes; S_bb > log 2 = 0.693: "
                     f"{'yes, the boundary is fractal' if self.fractal_by_log2 else 'no'})")
        if self.uncertainty_exponent is None:
            lines.append("uncertainty exponent: none (no uncertain cell at some shift)")
        else:
            lo, hi = self.uncertainty_exponent_interval
            lines.append(f"uncertainty exponent alpha = {self.uncertainty_exponent:.4g} [{lo:.4g}, {hi:.4g}] ({pc}, "
                         f"shifts {self.shifts[0]}-{self.shifts[-1]} cells), so the boundary's dimension 2 - alpha = "
                         f"{self.uncertainty_dimension:.4g}")
        if self.boundary_dimension is None:
            lines.append("box-counting dimension of the boundary: none (no boundary)")
        else:
            lo, hi = self.boundary_dimension_interval
            lines.append(f"box-counting dimension of the boundary = {self.boundary_dimension:.4g} [{lo:.4g}, {hi:.4g}] "
                         f"({pc}, boxes {self.box_sizes[0]}-{self.box_sizes[-1]} cells)")
        if adaptive and self.integrated_fraction is not None and self.verified_samples is not None:
            lines.append(f"adaptive: {self.integrated_fraction:.3%} of cells integrated, {self.verified_samples} "
                         f"verified, {self.unresolved} unresolved")
        lines += [f"note: {n}" for n in self.notes]
        return lines


def basin_metrics(result: BasinResult | np.ndarray, *, box: int = DEFAULT_BOX, max_shift: int | None = None,
                  max_box: int | None = None, confidence: float = DEFAULT_CONFIDENCE) -> BasinMetrics:
    """Fractions, basin entropy, uncertainty exponent and boundary dimension of a basin map.

    Parameters
    ----------
    result : BasinResult, AdaptiveBasinResult or 2-D integer array
        A map of :func:`herdkit.basin` / :func:`herdkit.adaptive_basin`, or labels (rows × cols).
    box : int
        ε, the side of the basin-entropy boxes in cells (default 5, as Daza et al.).
    max_shift : int, optional
        The largest shift k of the uncertainty exponent (shifts 1, 2, 4, … ≤ max_shift);
        default the largest power of two ≤ n/8 (n the shorter side).
    max_box : int, optional
        The largest box of the box counting (sizes 2, 4, 8, … ≤ max_box); same default.
    confidence : float
        Level of the t intervals of α and of the box-counting dimension (default 0.95).

    Returns
    -------
    BasinMetrics
        Definitions in the module docstring; ``to_dict()`` for JSON.

    Raises
    ------
    ValueError
        When the map is too small for the boxes or scales asked for (the default scales need
        64 cells a side), naming the option.

    Examples
    --------
    >>> import numpy as np
    >>> from herdkit.roa.metrics import basin_metrics
    >>> labels = np.zeros((64, 64), dtype=int)
    >>> labels[:, 33:] = 1                       # a straight boundary
    >>> m = basin_metrics(labels)
    >>> round(m.uncertainty_exponent, 9), round(m.boundary_dimension, 9), m.fractions[1]
    (1.0, 1.0, 0.484375)
    """
    lab = _labels_of(result)
    if isinstance(confidence, bool) or not isinstance(confidence, (int, float, np.floating)) \
            or not 0.0 < float(confidence) < 1.0:
        raise ValueError(f"`confidence` must be a number strictly between 0 and 1, got {confidence!r}.")
    confidence = float(confidence)
    box, max_shift, max_box = check_metrics_grid(lab.shape, box=box, max_shift=max_shift, max_box=max_box)
    m = lab.size
    values, counts = np.unique(lab, return_counts=True)
    count = {int(v): int(c) for v, c in zip(values, counts)}
    frac = {v: c / m for v, c in count.items()}
    err = {v: math.sqrt(p * (1.0 - p) / m) for v, p in frac.items()}
    label = result.basin_label if isinstance(result, BasinResult) else None
    notes = []
    if label is None:
        basin_frac = basin_err = None
    else:
        basin_frac = frac.get(label, 0.0)
        basin_err = err.get(label, 0.0)

    s_b, s_bb, n_boxes, n_b, used = _box_entropy(lab, box)

    shifts = _powers(1, max_shift)
    f, core = uncertain_fractions(lab, shifts)
    if np.all(f > 0):
        slope, se, iv = _fit_slope(np.log(shifts), np.log(f), confidence)
        alpha, alpha_se, alpha_iv = slope, se, iv
    else:
        alpha = alpha_se = alpha_iv = None
        notes.append("no uncertain cell at some shift (one label near the shifted cells): no uncertainty exponent")

    sizes = _powers(2, max_box)
    bc = box_counts(lab, sizes)
    if np.all(bc > 0):
        slope, se, iv = _fit_slope(np.log(sizes), np.log(bc.astype(float)), confidence)
        dim, dim_se, dim_iv = -slope, se, (-iv[1], -iv[0])
    else:
        dim = dim_se = dim_iv = None
        notes.append("no boundary: no box-counting dimension")

    integrated = verified = unresolved = disagreements = None
    if isinstance(result, BasinResult):
        info = result.info
        if "integrated_fraction" in info:
            integrated = float(info["integrated_fraction"])
            verified = int(info["verified_samples"])
            unresolved = int(info["unresolved"])
            disagreements = int(info.get("verification_disagreements", 0))
        else:
            integrated = 1.0  # a brute-force map integrates every cell
    return BasinMetrics(
        shape=(int(lab.shape[0]), int(lab.shape[1])), basin_label=label, counts=count, fractions=frac,
        fraction_stderrs=err, fraction=basin_frac, fraction_stderr=basin_err, box=box, basin_entropy=s_b,
        boundary_basin_entropy=s_bb, entropy_boxes=n_boxes, boundary_boxes=n_b, entropy_cells=used,
        shifts=shifts, uncertain_fraction=[float(v) for v in f], uncertainty_cells=core,
        uncertainty_exponent=alpha, uncertainty_exponent_stderr=alpha_se, uncertainty_exponent_interval=alpha_iv,
        box_sizes=sizes, box_counts=[int(v) for v in bc], boundary_dimension=dim, boundary_dimension_stderr=dim_se,
        boundary_dimension_interval=dim_iv, confidence=confidence, integrated_fraction=integrated,
        verified_samples=verified, unresolved=unresolved, verification_disagreements=disagreements, notes=notes,
    )


# ------------------------------------------------------------------------------------------ basin stability


@dataclass
class BasinStability:
    """Monte Carlo basin stability (Menck, Heitzig, Marwan, Kurths, Nat. Phys. 9:89, 2013).

    Attributes
    ----------
    case, params, kappa, psi0, extent, seed
    points : float (samples, 2)
        The uniform random starts (u, v) in the extent.
    labels : int32 (samples,)
        The engine's label of each start (−1 undecided, −2 escaped, −3 collided).
    basin_label : int or None
        As :attr:`herdkit.BasinResult.basin_label`.
    equilibria : list of dict
    seconds : float
    """

    case: str
    params: Any
    kappa: float | None
    psi0: float | None
    extent: tuple[float, float, float, float]
    seed: int
    points: np.ndarray
    labels: np.ndarray
    basin_label: int | None
    equilibria: list
    seconds: float

    @property
    def samples(self) -> int:
        return int(self.labels.size)

    @property
    def fractions(self) -> dict[int, float]:
        values, counts = np.unique(self.labels, return_counts=True)
        return {int(v): int(c) / self.samples for v, c in zip(values, counts)}

    @property
    def stderrs(self) -> dict[int, float]:
        return {v: math.sqrt(p * (1 - p) / self.samples) for v, p in self.fractions.items()}

    @property
    def value(self) -> float | None:
        """S_B: the share of the random starts that reached ``basin_label`` (None without one)."""
        return None if self.basin_label is None else self.fractions.get(self.basin_label, 0.0)

    @property
    def stderr(self) -> float | None:
        """√(S_B(1 − S_B)/samples) (None without a basin label)."""
        v = self.value
        return None if v is None else math.sqrt(v * (1 - v) / self.samples)

    def to_dict(self) -> dict[str, Any]:
        fr, se = self.fractions, self.stderrs
        return {"case": self.case, "kappa": self.kappa, "psi0": self.psi0, "extent": list(self.extent),
                "seed": self.seed, "samples": self.samples, "basin_label": self.basin_label,
                "basin_stability": self.value, "basin_stability_stderr": self.stderr,
                "fractions": {label_name(k): v for k, v in fr.items()},
                "fraction_stderrs": {label_name(k): v for k, v in se.items()},
                "equilibria": self.equilibria, "seconds": self.seconds}


def basin_stability(
    params: HerdingParams | None = None,
    case: str = "follower",
    *,
    samples: int = 1000,
    seed: int = 0,
    kappa: float | None = None,
    psi0: float = 0.0,
    extent: tuple[float, float, float, float] | None = None,
    t_final: float = DEFAULT_T_FINAL,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
    settle_tol: float | None = None,
    collision_distance: float | None = None,
    workers: int | None = None,
    progress: Progress = None,
) -> BasinStability:
    """Basin stability: the share of uniform random starts in ``extent`` that reach the basin label.

    The starts are labelled by the engine exactly as the cells of :func:`herdkit.basin`
    (same cases, arguments and labels), so S_B estimates the basin fraction of the extent
    with the binomial standard error √(S_B(1 − S_B)/samples) (Menck et al. 2013).

    Parameters
    ----------
    samples : int
        Number of uniform random starts (≥ 1).
    seed : int
        Seed of the starts (numpy's default generator).
    params, case, kappa, psi0, extent, t_final, rtol, atol, settle_tol, collision_distance, workers, progress
        As :func:`herdkit.basin`.

    Returns
    -------
    BasinStability

    Examples
    --------
    >>> import herdkit as hk
    >>> from herdkit.roa.metrics import basin_stability
    >>> bs = basin_stability(hk.HerdingParams(k=1, omega=1, R=2, k1=0.0), "circle", samples=50, t_final=60)
    >>> bs.samples, bs.basin_label
    (50, 0)
    """
    from .basin import basin_setup, check_basin_arguments, label_points

    params = HerdingParams() if params is None else params
    limit = MAX_MEMORY // BYTES_PER_CELL
    samples = integer("samples", samples, minimum=1, maximum=limit, what=" (random starts)")
    seed = integer("seed", seed, minimum=0)
    # grid=2: check_basin_arguments validates a grid too; the starts here are random, not a grid
    _, ext, t_final, rtol, atol, kappa, psi0, tol = check_basin_arguments(
        params, case, kappa=kappa, psi0=psi0, grid=2, extent=extent, t_final=t_final, rtol=rtol, atol=atol,
        settle_tol=settle_tol, collision_distance=collision_distance, workers=workers, progress=progress)
    delta = check_collision_distance(params, collision_distance)
    xmin, xmax, ymin, ymax = ext
    rng = np.random.default_rng(seed)
    # one (samples, 2) draw: the first m starts of a larger sample are the m-start sample of the same seed
    pts = np.array([xmin, ymin]) + rng.random((samples, 2)) * np.array([xmax - xmin, ymax - ymin])
    common = dict(t_final=t_final, rtol=rtol, atol=atol, settle_tol=tol, collision_distance=delta)
    t0 = time.perf_counter()
    # the extent's corners: the follower case's escape radius then bounds every start in the extent
    setup = basin_setup(params, case, kappa=kappa, psi0=psi0, x=np.array([xmin, xmax]), y=np.array([ymin, ymax]),
                        common=common)
    with reporter(progress, total=samples, unit="traj", desc=f"herdkit basin stability ({case})") as bar:
        res = label_points(params, case, setup, pts, dict(common, workers=workers, progress=bar.update))
    eq = [t.to_dict() for t in res.targets] if case != "farthest" else setup["equilibria"]
    return BasinStability(case=case, params=params, kappa=kappa, psi0=psi0, extent=ext, seed=seed, points=pts,
                          labels=np.asarray(res.labels, dtype=np.int32), basin_label=setup["basin_label"],
                          equilibria=eq, seconds=time.perf_counter() - t0)
