"""herdkit.adaptive_basin: the brute-force map of hk.basin, cell for cell, integrating mostly near the boundary."""

from __future__ import annotations

import json

import numpy as np
import pytest

import herdkit as hk
from herdkit.cli import main
from herdkit.roa.adaptive import INFERRED, _refine, check_adaptive_grid
from herdkit.roa.basin import cell_centres

SPIRAL = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
CIRCLE = hk.HerdingParams(k=1.0, omega=1.0, R=2.0, k1=0.0)
EXTENT = (-2.0, 2.0, -2.0, 2.0)


def _same_as_brute_force(params, case, n, **kw):
    ref = hk.basin(params, case, grid=n, extent=EXTENT, **kw)
    res = hk.adaptive_basin(params, case, grid=n, extent=EXTENT, **kw)
    np.testing.assert_array_equal(res.x, ref.x)
    np.testing.assert_array_equal(res.y, ref.y)
    np.testing.assert_array_equal(res.labels, ref.labels)  # cell for cell
    assert res.basin_label == ref.basin_label and res.fraction == ref.fraction
    m = res.integrated
    # an integrated cell is the brute-force run of that cell
    np.testing.assert_array_equal(res.times[m], ref.times[m].astype(np.float32))  # times kept as float32
    np.testing.assert_array_equal(res.status[m], ref.status[m])
    assert np.all(res.status[~m] == INFERRED) and np.all(np.isnan(res.times[~m]))
    assert res.info["integrated_fraction"] == pytest.approx(m.mean())
    assert res.info["unresolved"] == 0 and not res.unresolved.any()
    return ref, res


def test_follower_w1_equals_brute_force():
    ref, res = _same_as_brute_force(SPIRAL, "follower", 256, kappa=1.0, psi0=0.0, t_final=100.0)
    assert res.info["integrated_fraction"] < 0.4  # the spiral arms are thin: a quarter of the cells
    # 2000 cells (the default verify_samples) drawn from the 256^2 without replacement, the inferred ones count:
    # hypergeometric, mean 2000 x the inferred share, within 5 binomial standard deviations (a wider bound)
    mean = 2000 * (1 - res.info["integrated_fraction"])
    assert abs(res.info["random_samples"] - mean) < 5 * np.sqrt(mean)
    assert res.info["verified_samples"] >= res.info["random_samples"]
    assert res.equilibria == ref.equilibria


def test_farthest_equals_brute_force():
    _same_as_brute_force(SPIRAL, "farthest", 256, t_final=100.0)


def test_circle_equals_brute_force_and_never_infers_undecided_as_basin():
    ref, res = _same_as_brute_force(CIRCLE, "circle", 256, t_final=60.0)
    assert ref.counts()["undecided"] > 0
    assert res.info["undecided_inferred"] > 0  # all-undecided blocks stay undecided
    assert np.all(res.labels[~res.integrated & (ref.labels == -1)] == -1)


def _disc_engine(centre, radius, calls):
    """A labelling function of a known geometry: label 0 in the big disc r < 1.3, −2 outside, and a small
    island of label 1 (a disc of ``radius`` around ``centre``) inside the escaped region; times constant."""
    def engine(pts):
        calls.append(len(pts))
        r = np.hypot(pts[:, 0], pts[:, 1])
        lab = np.where(r < 1.3, 0, -2).astype(np.int32)
        lab[np.hypot(pts[:, 0] - centre[0], pts[:, 1] - centre[1]) < radius] = 1
        n = len(pts)
        return dict(labels=lab, times=np.ones(n), status=np.zeros(n, np.int8), n_steps=np.ones(n, np.int64),
                    n_rhs=np.ones(n, np.int64))
    return engine


def _truth(x, y, centre, radius):
    X, Y = np.meshgrid(x, y)
    lab = np.where(np.hypot(X, Y) < 1.3, 0, -2)
    lab[np.hypot(X - centre[0], Y - centre[1]) < radius] = 1
    return lab


@pytest.mark.parametrize("samples", [0, 3000, 20000])
def test_small_island_is_resolved_or_flagged(samples):
    n = 256
    x, y = cell_centres(EXTENT, n)
    centre, radius = (1.66, -1.70), 0.05  # about 6 cells across, between coarse lattice points (stride 16)
    truth = _truth(x, y, centre, radius)
    out = _refine(_disc_engine(centre, radius, []), x, y, 16, verify_samples=samples, seed=1, max_rounds=50,
                  time_jump=1.0)
    info = out["info"]
    resolved = np.array_equal(out["labels"], truth)
    missed = np.sum((truth == 1) & (out["labels"] != 1))
    if samples == 20000:  # the sample lands on the island: the whole island is traced and resolved
        assert resolved and info["verification_disagreements"] > 0
    if not resolved:  # else it is flagged: only the island can be wrong, within the stated 95 % miss share
        assert np.all((out["labels"] == truth) | (truth == 1))
        assert missed / (~out["integrated"]).sum() <= info["miss_share_95"] or info["unresolved"] > 0
    assert info["miss_share_95"] == (3.0 / info["random_samples"] if samples else 1.0)


def test_island_cut_short_by_the_round_bound_is_unresolved_and_undecided():
    n = 256
    x, y = cell_centres(EXTENT, n)
    centre, radius = (1.25, -1.25), 0.15  # strictly inside a coarse block (stride 32): only the sample sees it
    # seed 1: the sample's first round leaves part of the island pending (seed 0 happens to hit every block of it)
    out = _refine(_disc_engine(centre, radius, []), x, y, 8, verify_samples=20000, seed=1, max_rounds=1,
                  time_jump=None)
    truth = _truth(x, y, centre, radius)
    info = out["info"]
    assert info["verification_disagreements"] > 0 and info["unresolved"] > 0
    assert np.all(out["labels"][out["unresolved"]] == -1)  # never left with a guessed label
    ok = ~out["unresolved"] & out["integrated"]
    np.testing.assert_array_equal(out["labels"][ok], truth[ok])
    # with the default bound the same island is traced completely
    full = _refine(_disc_engine(centre, radius, []), x, y, 8, verify_samples=20000, seed=1, max_rounds=50,
                   time_jump=None)
    assert full["info"]["unresolved"] == 0
    np.testing.assert_array_equal(full["labels"], truth)


def test_unresolved_is_said_in_the_note(monkeypatch):
    from herdkit.roa import adaptive as A

    real = A._refine
    monkeypatch.setattr(A, "_refine", lambda *a, **k: real(*a, **{**k, "max_rounds": 1, "verify_samples": 0}))
    res = hk.adaptive_basin(SPIRAL, "follower", kappa=1.0, grid=64, coarse=8, extent=EXTENT, t_final=100.0,
                            time_jump=None)
    assert res.info["unresolved"] > 0
    assert "unresolved" in res.basin_note and np.all(res.labels[res.unresolved] == -1)
    assert res.summary()["integrated_fraction"] == res.info["integrated_fraction"]


def test_grid_checks():
    assert check_adaptive_grid(1024) == (1024, 64)
    assert check_adaptive_grid(256, 32) == (256, 32)
    for grid, coarse in ((100, 30), (96, 32), (64, 64), (7, None)):
        with pytest.raises(ValueError, match="power-of-two multiple"):
            check_adaptive_grid(grid, coarse)


def test_cli_adaptive_json(capsys):
    code = main(["basin", "--case", "follower", "--kappa", "1", "--grid", "64", "--extent", "-2", "2", "-2", "2",
                 "--adaptive", "--coarse", "16", "--json", "--no-progress"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert 0 < out["integrated_fraction"] < 1 and out["verified_samples"] > 0
    assert out["verification_disagreements"] >= 0 and out["grid"] == 64


def test_cli_adaptive_text(capsys):
    code = main(["basin", "--case", "circle", "--k1", "0", "--omega", "1", "--grid", "32", "--t-final", "60",
                 "--adaptive", "--coarse", "8", "--no-progress"])
    assert code == 0
    out = capsys.readouterr().out
    assert "of cells integrated (coarse 8)" in out and "per integrated trajectory" in out


def test_cli_coarse_needs_adaptive(capsys):
    assert main(["basin", "--grid", "64", "--coarse", "16", "--no-progress"]) == 2
    assert "--adaptive" in capsys.readouterr().err


@pytest.mark.parametrize("grid, coarse", [("100", "30"), ("64", "64"), ("201", None)])
def test_cli_adaptive_grid_refused(capsys, grid, coarse):
    args = ["basin", "--grid", grid, "--adaptive", "--no-progress"] + (["--coarse", coarse] if coarse else [])
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "power-of-two multiple" in err and "Traceback" not in err


MAP_FIELDS = ("labels", "times", "status", "n_steps", "n_rhs", "integrated", "unresolved")


def test_tiled_w1_equals_the_whole_map_cell_for_cell():
    # W1 at 256², coarse 16 (stride 16): the whole map against 4 tiles of 128² with the default halo (4 strides)
    kw = dict(kappa=1.0, psi0=0.0, grid=256, coarse=16, extent=EXTENT, t_final=100.0)
    whole = hk.adaptive_basin(SPIRAL, "follower", **kw)
    tiled = hk.adaptive_basin(SPIRAL, "follower", tile=128, **kw)
    assert whole.info["tile"] == 256 and tiled.info["tile"] == 128 and tiled.info["halo"] == 64
    for name in MAP_FIELDS:
        np.testing.assert_array_equal(getattr(tiled, name), getattr(whole, name), err_msg=name)
    for k in ("integrated_fraction", "random_samples", "verified_samples", "unresolved"):
        assert tiled.info[k] == whole.info[k]


def test_tiles_agree_at_the_seams_on_a_known_island():
    # the island (label 1, inside the escaped region) lies across the seam between tiles at cell 128 of 256
    from herdkit.roa.adaptive import _RESULT_ARRAYS, _refine_tiles

    n = 256
    x, y = cell_centres(EXTENT, n)
    centre, radius = (0.0 + 2.0 / n, -1.70), 0.12  # across column 128 (x = 0), far from the disc r < 1.3
    truth = _truth(x, y, centre, radius)
    opts = dict(verify_samples=20000, seed=3, max_rounds=50, time_jump=1.0)
    maps = {}
    for tile, halo in ((256, 0), (128, 32), (64, 32), (64, 0)):
        out = {name: np.zeros((n, n), dtype=np.float64) for name in _RESULT_ARRAYS}

        def sink(key, rows, cols, arrays, counts):
            for name in _RESULT_ARRAYS:
                out[name][rows, cols] = arrays[name]

        _refine_tiles(_disc_engine(centre, radius, []), x, y, 16, tile=tile, halo=halo, sink=sink, **opts)
        maps[tile, halo] = out
    whole = maps[256, 0]
    np.testing.assert_array_equal(whole["labels"], truth)  # the whole map traces the island
    for key in ((128, 32), (64, 32)):
        for name in MAP_FIELDS:
            np.testing.assert_array_equal(maps[key][name], whole[name], err_msg=f"{name}, tiles {key}")
    # without a halo the neighbour rule is cut at the seams: other cells are integrated
    assert np.any(maps[64, 0]["integrated"] != whole["integrated"])


def test_tile_checks():
    from herdkit.roa.adaptive import check_tiles

    assert check_tiles(16384, 256) == (4096, 256)  # default: tiles of 4096, halo 4 strides of 64
    assert check_tiles(1024, 64) == (1024, 64)  # up to 4096²: the whole map
    with pytest.raises(ValueError, match="`tile` = 100 must be a multiple of the coarse stride 16"):
        check_tiles(1024, 64, tile=100)
    with pytest.raises(ValueError, match="`halo` = 8 must be a multiple"):
        check_tiles(1024, 64, tile=128, halo=8)
    with pytest.raises(ValueError, match="`grid` = 32768 would need about"):
        check_tiles(32768, 512)
    # 32768² at 16 bytes per cell is 16 GiB, twice the 8 GiB bound: a smaller tile cannot help, so none is suggested
    with pytest.raises(ValueError, match=r"use a smaller grid \(the map alone exceeds it, whatever the tiles\)\.$"):
        check_tiles(32768, 512)
    # 20480²: the map is 6.25 GiB, a 20480² window (tile = grid) at 100 bytes per cell is not: a smaller tile helps
    with pytest.raises(ValueError, match=r"use a smaller grid or `tile`\.$"):
        check_tiles(20480, 320, tile=20480)
    assert check_adaptive_grid(16384) == (16384, 256) and check_adaptive_grid(4096) == (4096, 64)


def test_a_verification_sample_too_large_for_memory_is_refused_before_any_work():
    # 16384² map: 16 bytes a cell (4.0 GiB) + a 4609² window at 100 bytes a cell (2.0 GiB) fits 8 GiB; a sample
    # of every cell adds 24 bytes × 2.68e8 = 6.0 GiB, which does not. 2000 samples add 48 kB.
    from herdkit._validate import MAX_MEMORY
    from herdkit.roa.adaptive import RESULT_BYTES_PER_CELL, WINDOW_BYTES_PER_CELL, check_tiles

    n = 16384
    assert n * n * RESULT_BYTES_PER_CELL + 4609**2 * WINDOW_BYTES_PER_CELL <= MAX_MEMORY
    assert check_tiles(n, 256, samples=2000) == (4096, 256)
    with pytest.raises(ValueError, match=r"`verify_samples` = 1000000000 would need about 6\.0 GiB"):
        check_tiles(n, 256, samples=10**9)
    with pytest.raises(ValueError, match="give fewer `verify_samples`"):
        hk.adaptive_basin(SPIRAL, grid=n, verify_samples=10**9)
