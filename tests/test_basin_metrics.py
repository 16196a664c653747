"""herdkit.basin_metrics (fractions, basin entropy, uncertainty exponent, box-counting dimension),
herdkit.roa.metrics.basin_stability and ``herdkit basin --metrics``.

The reference values are closed forms (a straight boundary, a disk, an i.i.d. random map, a
Weierstrass graph of known dimension) or hand computations typed out here; the real follower map
of the paper's worked example is checked against its own cell counts and a smooth piece of its boundary.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import herdkit as hk
from herdkit.cli import main
from herdkit.roa.metrics import basin_entropy, basin_metrics, basin_stability

SPIRAL = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)  # the paper's worked example
W1 = dict(kappa=1.0, psi0=0.0, extent=(-2.0, 2.0, -2.0, 2.0), t_final=100.0)  # Fig 3's follower map


def entropy(*p):
    return -sum(q * math.log(q) for q in p if q > 0)


# ----------------------------------------------------------------------------- closed forms


def test_straight_boundary_uncertain_fraction_is_the_exact_count():
    n, c = 128, 65
    labels = np.zeros((n, n), dtype=np.int32)
    labels[:, c:] = 1
    m = basin_metrics(labels)
    # default scales: shifts 1..16 (the largest power of two <= n/8), cells at least 16 from the edge: 96 x 96
    assert m.shifts == [1, 2, 4, 8, 16] and m.uncertainty_cells == 96 * 96
    # a cell of column j is k-uncertain iff c - k <= j <= c + k - 1: 2k columns of the 96-row core
    assert m.uncertain_fraction == [2 * k * 96 / 96**2 for k in (1, 2, 4, 8, 16)]
    assert abs(m.uncertainty_exponent - 1.0) < 1e-12
    lo, hi = m.uncertainty_exponent_interval
    assert lo <= 1.0 <= hi and hi - lo < 1e-9  # an exact power law: zero residuals
    # boundary cells (the right neighbour differs): column 64, in one column of s x s boxes: n / s boxes
    assert m.box_sizes == [2, 4, 8, 16] and m.box_counts == [64, 32, 16, 8]
    assert abs(m.boundary_dimension - 1.0) < 1e-12
    # the same boundary along rows: the same numbers
    t = basin_metrics(labels.T.copy())
    assert t.uncertain_fraction == m.uncertain_fraction and t.box_counts == m.box_counts
    assert basin_metrics(labels.astype(bool)).uncertain_fraction == m.uncertain_fraction  # a bool map is 0/1
    # fractions: 63 of 128 columns are label 1
    assert m.fractions == {0: 65 / 128, 1: 63 / 128}
    assert m.fraction is None and m.basin_label is None  # a bare array has no basin label


def test_tilted_straight_boundary_has_alpha_one():
    n = 256
    i, j = np.indices((n, n))
    labels = (j - 0.37 * i > 90.5).astype(np.int32)  # a straight line of slope 1/0.37 across the map
    m = basin_metrics(labels)
    # f(k) = (share of cells within k cells, along a row or column, of the line) ∝ k for a line
    assert abs(m.uncertainty_exponent - 1.0) < 0.01
    lo, hi = m.boundary_dimension_interval
    assert abs(m.boundary_dimension - 1.0) < 0.01 and lo < 1.0 < hi  # observed 0.998 [0.991, 1.006]


def test_disk_fraction_within_its_bounds_and_smooth_boundary():
    n, r = 256, 0.6
    h = 2.0 / n
    x = -1.0 + (np.arange(n) + 0.5) * h  # cell centres on [-1, 1]^2
    X, Y = np.meshgrid(x, x)
    labels = np.where(X**2 + Y**2 < r * r, 0, -2).astype(np.int32)  # basin 0 inside, escaped outside
    m = basin_metrics(labels)
    exact = math.pi * r * r / 4.0  # disk area / extent area
    p, se = m.fractions[0], m.fraction_stderrs[0]
    assert se == math.sqrt(p * (1 - p) / n**2)
    # the grid's (deterministic) error: the cells cut by the circle lie in the annulus r ± h/√2, area 2√2 π r h
    assert abs(p - exact) <= 2 * math.sqrt(2) * math.pi * r * h / 4.0
    # and within two binomial standard errors (a grid does better than random starts for a smooth boundary)
    assert abs(p - exact) <= 2 * se
    assert m.fractions[-2] == 1 - p
    # shifts up to 32 cells = 0.4 r: the curvature shows (observed 0.973 [0.932, 1.015]); up to 8 cells: 1.000
    lo, hi = m.uncertainty_exponent_interval
    assert lo < 1.0 < hi and abs(m.uncertainty_exponent - 1.0) < 0.03 and not m.fractal_by_log2
    assert abs(basin_metrics(labels, max_shift=8).uncertainty_exponent - 1.0) < 1e-3
    lo, hi = m.boundary_dimension_interval
    assert lo < 1.0 < hi and abs(m.boundary_dimension - 1.0) < 0.03  # observed 0.976 [0.914, 1.038]


def test_basin_entropy_of_a_tiny_map_by_hand():
    labels = np.array([[0, 0, 1, 1],
                       [0, 1, 1, 1],
                       [0, 0, -1, -2],
                       [0, 0, -2, -2]])
    e = basin_entropy(labels, box=2)
    # boxes (2 x 2): {0,0,0,1} -> p = 3/4, 1/4; {1,1,1,1} -> 0; {0,0,0,0} -> 0; {-1,-2,-2,-2} -> 3/4, 1/4
    s = 0.75 * math.log(4 / 3) + 0.25 * math.log(4)  # 0.562335...
    assert abs(s - 0.5623351446188083) < 1e-15
    assert e["boxes"] == 4 and e["boundary_boxes"] == 2 and e["cells"] == 16
    assert abs(e["basin_entropy"] - 2 * s / 4) < 1e-15
    assert abs(e["boundary_basin_entropy"] - s) < 1e-15  # (s + s) / N_b, N_b = 2
    assert e["fractal_by_log2"] is False
    # three labels evenly in one box of 3 x 3 cells (rows 0-2, cols 0-2); the second box is uniform
    three = np.array([[0, 1, 2, 5, 5, 5], [1, 2, 0, 5, 5, 5], [2, 0, 1, 5, 5, 5]] * 2)
    e3 = basin_entropy(three, box=3)
    assert e3["boxes"] == 4 and e3["boundary_boxes"] == 2
    assert abs(e3["boundary_basin_entropy"] - math.log(3)) < 1e-15 and e3["fractal_by_log2"]
    assert abs(e3["basin_entropy"] - math.log(3) / 2) < 1e-15


def test_basin_entropy_of_a_straight_boundary_by_hand():
    labels = np.zeros((64, 64), dtype=np.int32)
    labels[:, 33:] = 1
    m = basin_metrics(labels)  # boxes of 5 x 5 cells: 12 x 12 full boxes, columns 0..59 used
    assert m.entropy_boxes == 144 and m.entropy_cells == 3600
    # the boundary is inside the box column 30..34: 3 columns of 0 and 2 of 1 in each of its 12 boxes
    s = entropy(3 / 5, 2 / 5)
    assert m.boundary_boxes == 12
    assert abs(m.basin_entropy - 12 * s / 144) < 1e-15
    assert abs(m.boundary_basin_entropy - s) < 1e-15


def test_random_map_is_uncertain_at_every_scale():
    rng = np.random.default_rng(7)
    labels = rng.integers(0, 2, size=(256, 256)).astype(np.int32)  # i.i.d. labels 0/1, probability 1/2 each
    m = basin_metrics(labels)
    # a cell is k-certain iff its four shifted cells all share its label: probability (1/2)^4 at every k
    for f in m.uncertain_fraction:
        assert abs(f - 15 / 16) < 0.006  # ~5 binomial standard errors over the 192^2 cells
    assert abs(m.uncertainty_exponent) < 0.01
    lo, hi = m.uncertainty_exponent_interval
    assert lo < 0 < hi
    # basin entropy: E[H(B / 25)], B ~ Binomial(25, 1/2), for the 51^2 boxes of 5 x 5 cells
    expected = sum(math.comb(25, b) / 2**25 * entropy(b / 25, 1 - b / 25) for b in range(26))
    assert abs(m.basin_entropy - expected) < 0.003
    assert m.boundary_basin_entropy < math.log(2)  # two labels: S_bb never exceeds log 2
    three = basin_metrics(rng.integers(0, 3, size=(128, 128)).astype(np.int32))
    assert math.log(2) < three.boundary_basin_entropy < math.log(3) and three.fractal_by_log2


def weierstrass_map(dimension, n=512):
    """The region below the graph of W(x) = Σ_j a^j cos(2π 2^j x), a = 2^(D−2), on n^2 cells of [0, 1]^2."""
    a = 2.0 ** (dimension - 2.0)
    x = (np.arange(n) + 0.5) / n
    w = sum(a**j * np.cos(2 * np.pi * 2.0**j * x) for j in range(13))  # 2^12 > 8 n: finer than the cells
    w = 0.5 + 0.45 * w / np.max(np.abs(w))
    return ((np.arange(n)[:, None] + 0.5) / n < w[None, :]).astype(np.int32)


def test_weierstrass_boundary_has_a_fractal_exponent():
    """The Weierstrass graph has box dimension D = 2 + log a / log 2 (Kaplan, Mallet-Paret, Yorke 1984), so the
    region below it has the uncertainty exponent α = 2 − D (Grebogi et al.: D = 2 − α)."""
    alphas, boxes = [], []
    for dimension in (1.3, 1.5, 1.7):
        m = basin_metrics(weierstrass_map(dimension))
        assert m.uncertainty_exponent_interval[1] < 0.75  # clearly below 1 (a smooth boundary has 1)
        # observed 2 - alpha = 1.32, 1.46, 1.61: the rougher the graph, the more 512 cells fall short of it
        assert abs((2 - m.uncertainty_exponent) - dimension) < 0.1
        alphas.append(m.uncertainty_exponent)
        boxes.append(m.boundary_dimension)
    assert alphas[0] > alphas[1] > alphas[2]
    # box counting over boxes of 2-64 cells sees a dimension above 1 but short of D (observed 1.14, 1.24, 1.36):
    # the graph rises by a few cells per column, so small boxes see its staircase; the test asks for > 1 and the order
    assert 1.08 < boxes[0] < boxes[1] < boxes[2] < 1.4


def test_undecided_cells_are_their_own_label_never_the_basin():
    labels = np.zeros((64, 64), dtype=np.int32)
    labels[:, 40:] = -1   # undecided
    labels[:8, :] = -2    # escaped
    m = basin_metrics(labels)
    assert m.fractions[-1] == 24 * 56 / 64**2 and m.fractions[0] == 40 * 56 / 64**2 and m.fractions[-2] == 1 / 8
    assert m.to_dict()["undecided_fraction"] == m.fractions[-1]
    assert set(m.to_dict()["fractions"]) == {"equilibrium_0", "undecided", "escaped"}
    assert m.boundary_boxes > 0  # a boundary with undecided cells counts like any other


# ----------------------------------------------------------------------------- the paper's follower map


@pytest.fixture(scope="module")
def w1():
    return hk.basin(SPIRAL, "follower", grid=128, **W1)


def test_w1_follower_map_metrics(w1):
    m = basin_metrics(w1)
    values, counts = np.unique(w1.labels, return_counts=True)
    assert m.counts == dict(zip(values.tolist(), counts.tolist()))
    assert m.basin_label == w1.basin_label == 0
    assert m.fraction == w1.fraction == counts[values == 0][0] / 128**2
    assert m.fraction_stderr == math.sqrt(m.fraction * (1 - m.fraction) / 128**2)
    assert abs(sum(m.fractions.values()) - 1.0) < 1e-12
    assert -1 not in m.counts  # no undecided cell at t_final = 100
    assert m.integrated_fraction == 1.0 and m.verified_samples is None  # brute force: every cell integrated
    # Observed on the whole map: alpha = 0.71, 95 % interval [0.63, 0.80] (shifts 1-16 cells = 0.03-0.5).
    # Not 1: the basin's spiral arms thin into filaments narrower than the larger shifts (every cell of
    # a filament is uncertain once the shift exceeds its width); at 1024^2 the local exponent between
    # 1 and 2 cells is 0.93. A smooth piece of the same boundary has alpha = 1 (the next test).
    assert 0.6 < m.uncertainty_exponent < 0.85 and m.uncertainty_exponent_interval[1] < 1.0
    # box counting over boxes of 2-16 cells: observed 1.09 [1.03, 1.16] (1.08 [1.05, 1.11] at 1024^2), the arms again
    assert 1.0 < m.boundary_dimension < 1.2
    assert not m.fractal_by_log2  # two labels: S_bb <= log 2


def test_w1_smooth_piece_of_the_boundary_has_alpha_one():
    # a window on the lower edge of the main lobe of Fig 3, away from the thin arms
    res = hk.basin(SPIRAL, "follower", grid=128, kappa=1.0, psi0=0.0, extent=(-0.1, 0.7, -1.0, -0.2), t_final=100.0)
    m = basin_metrics(res)
    assert 0.3 < m.fraction < 0.7  # the boundary crosses the window
    lo, hi = m.uncertainty_exponent_interval
    assert lo <= 1.0 <= hi and abs(m.uncertainty_exponent - 1) < 0.01  # observed 0.9998 [0.9995, 1.0002]
    lo, hi = m.boundary_dimension_interval
    assert lo <= 1.0 <= hi and abs(m.boundary_dimension - 1) < 0.03  # observed 1.004 [0.994, 1.014]


def test_adaptive_map_metrics_carry_its_verification(w1):
    res = hk.adaptive_basin(SPIRAL, "follower", grid=128, coarse=32, **W1)
    m = basin_metrics(res)
    assert m.integrated_fraction == res.info["integrated_fraction"] < 1.0
    assert m.verified_samples == res.info["verified_samples"] > 0 and m.unresolved == res.info["unresolved"]
    assert m.unresolved == 0 and np.array_equal(res.labels, w1.labels)  # the brute-force map, cell for cell
    ref, d = basin_metrics(w1).to_dict(), m.to_dict()  # so the same metrics
    for key in ("fraction", "basin_entropy", "boundary_basin_entropy", "uncertainty_exponent", "boundary_dimension"):
        assert d[key] == ref[key]


def test_basin_stability_agrees_with_the_grid_fraction(w1):
    bs = basin_stability(SPIRAL, "follower", samples=2000, seed=3, **W1)
    assert bs.points.shape == (2000, 2) and bs.basin_label == 0
    assert np.all((bs.points >= -2) & (bs.points <= 2))
    # two independent estimates of one area: random starts (stderr sqrt(p(1-p)/2000) ~ 0.0085) and the 128^2 grid
    # (observed 0.1655 ± 0.0083 against 0.1750)
    assert abs(bs.value - w1.fraction) <= 3 * bs.stderr
    assert bs.stderr == math.sqrt(bs.value * (1 - bs.value) / 2000)
    again = basin_stability(SPIRAL, "follower", samples=50, seed=3, **W1)
    assert np.array_equal(again.points, bs.points[:50]) and np.array_equal(again.labels, bs.labels[:50])
    d = bs.to_dict()
    assert d["basin_stability"] == bs.value and d["samples"] == 2000


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("kwargs, match", [
    (dict(box=1), "`box` must be at least 2"),
    (dict(box=40), "at least 80 cells a side"),
    (dict(max_shift=2), "`max_shift` must be at least 4"),
    (dict(max_shift=32), "at least 128 cells a side"),
    (dict(max_box=64), "at least 256 cells a side"),
    (dict(confidence=1.0), "`confidence` must be a number strictly between 0 and 1"),
    (dict(box=2.5), "`box` must be an integer"),
])
def test_bad_options_are_refused(kwargs, match):
    with pytest.raises((ValueError, TypeError), match=match):
        basin_metrics(np.zeros((64, 64), dtype=int), **kwargs)


def test_too_small_or_wrong_maps_are_refused():
    with pytest.raises(ValueError, match=r"need a `grid` of at least 64 cells a side .*got 32\.$"):
        basin_metrics(np.zeros((32, 32), dtype=int))
    with pytest.raises(ValueError, match="2-D map"):
        basin_metrics(np.zeros((64, 64, 2), dtype=int))
    with pytest.raises(TypeError, match="labels must be integers"):
        basin_metrics(np.zeros((64, 64)))
    with pytest.raises(TypeError, match="BasinResult or a 2-D integer array"):
        basin_metrics("map.npz")
    with pytest.raises(ValueError, match="at least 4 cells a side"):
        basin_entropy(np.zeros((3, 8), dtype=int), box=2)
    with pytest.raises(ValueError, match="`samples` must be at least 1"):
        basin_stability(SPIRAL, samples=0)
    with pytest.raises(TypeError, match="`seed` must be an integer"):
        basin_stability(SPIRAL, samples=10, seed=0.5)


def test_a_map_with_one_label_has_no_exponent():
    m = basin_metrics(np.full((64, 64), 2, dtype=int))
    assert m.uncertainty_exponent is None and m.boundary_dimension is None and m.boundary_basin_entropy is None
    assert m.basin_entropy == 0.0 and len(m.notes) == 2
    json.dumps(m.to_dict())


# ----------------------------------------------------------------------------- command line


def test_cli_metrics_json(capsys):
    argv = ["basin", "--grid", "64", "--adaptive", "--coarse", "32", "--metrics", "--json", "--no-progress"]
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    for key in ("fraction", "fraction_stderr", "fractions", "fraction_stderrs", "basin_entropy",
                "boundary_basin_entropy", "fractal_by_log2", "uncertainty_exponent", "uncertainty_exponent_interval",
                "boundary_dimension", "boundary_dimension_interval", "integrated_fraction", "verified_samples",
                "unresolved"):
        assert key in d, key
    ref = basin_metrics(hk.adaptive_basin(SPIRAL, "follower", grid=64, coarse=32)).to_dict()
    for key in ("fraction_stderr", "basin_entropy", "uncertainty_exponent", "boundary_dimension", "fractions",
                "verified_samples"):
        assert d[key] == ref[key], key
    assert d["fraction"] == d["fractions"]["equilibrium_0"]
    assert main(["basin", "--grid", "64", "--metrics", "--no-progress", "--entropy-box", "4"]) == 0
    out = capsys.readouterr().out
    assert "basin entropy S_b" in out and "uncertainty exponent alpha" in out and "4 x 4-cell boxes" in out


@pytest.mark.parametrize("argv, words", [
    (["--grid", "16", "--metrics"], "need a `--grid` of at least 64 cells a side"),
    (["--grid", "64", "--metrics", "--entropy-box", "40"], "`--entropy-box` = 40 cells"),
    (["--grid", "64", "--entropy-box", "4"], "`--entropy-box` only applies with --metrics"),
])
def test_cli_refuses_a_grid_too_small_for_the_metrics(argv, words, capsys):
    assert main(["basin", *argv, "--no-progress"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1 and words in err and "Traceback" not in err
