"""herdkit.robust: the minimal fatal shock against the exact circle-law basin; robustness studies."""

from __future__ import annotations

import math

import numpy as np
import pytest

import herdkit as hk
from herdkit.robust import fatal_shock
from herdkit.roa import circle_basin_boundary

CIRCLE = hk.HerdingParams(k=1, omega=1, R=2, k1=0.0)


def ray_exit(polygon: np.ndarray, origin: np.ndarray, angle: float) -> float:
    """Distance from ``origin`` along the ray at ``angle`` to the first polygon edge it crosses."""
    d = np.array([math.cos(angle), math.sin(angle)])
    best = math.inf
    for a, b in zip(polygon[:-1], polygon[1:]):
        e = b - a
        det = -d[0] * e[1] + d[1] * e[0]  # of [[d0, -e0], [d1, -e1]]
        if det == 0.0:
            continue
        w = a - origin
        t = (-w[0] * e[1] + w[1] * e[0]) / det  # Cramer's rule: origin + t d = a + u e
        u = (d[0] * w[1] - d[1] * w[0]) / det
        if t > 0 and 0.0 <= u <= 1.0:
            best = min(best, t)
    return best


def test_fatal_shock_is_the_distance_to_the_exact_circle_basin():
    basin = circle_basin_boundary(CIRCLE)
    assert basin.closed
    resolution = float(np.max(np.hypot(*np.diff(basin.polygon, axis=0).T)))
    tol = 2e-3
    shock = fatal_shock(CIRCLE, directions=12, tol=tol)
    assert shock.equilibrium == pytest.approx(basin.stable, abs=1e-12)
    exact = np.array([ray_exit(basin.polygon, basin.stable, a) for a in shock.angles])
    assert np.all(np.isfinite(exact))
    assert np.all(shock.radius - shock.safe <= tol)
    # the boundary lies in [safe, radius], up to the polygon's resolution
    assert np.all(shock.safe <= exact + resolution) and np.all(shock.radius >= exact - resolution)
    assert np.max(np.abs(shock.radius - exact)) <= tol + resolution
    i = int(np.argmin(exact))
    assert shock.minimum == pytest.approx(exact[i], abs=tol + resolution)
    assert shock.direction == shock.angles[int(np.argmin(shock.radius))]


def test_fatal_shock_directions_as_angles_and_a_harmless_ray():
    shock = fatal_shock(CIRCLE, directions=[0.0, math.pi / 2], tol=0.01, max_displacement=0.5)
    # both rays leave the basin beyond 1.4 (see above): harmless up to 0.5
    assert shock.angles.tolist() == [0.0, math.pi / 2]
    assert np.all(np.isinf(shock.radius)) and shock.safe.tolist() == [0.5, 0.5]
    assert math.isinf(shock.minimum) and shock.to_dict()["minimum"] is None


def test_fatal_shock_spiral_law_brackets():
    shock = fatal_shock(hk.HerdingParams(), 1.0, directions=6, tol=0.01)
    assert shock.kappa == 1.0
    assert np.all(np.isfinite(shock.radius)) and np.all(shock.radius - shock.safe <= 0.01)
    assert np.all(shock.safe > 0)  # a small push is survived (a stable equilibrium)
    eq = hk.equilibria(hk.HerdingParams(), 1.0)[0]
    assert shock.equilibrium == pytest.approx([eq.u, eq.v])


@pytest.mark.parametrize("kwargs,needle", [
    ({"directions": 0}, "`directions`"),
    ({"directions": [np.nan]}, "`directions`"),
    ({"epsilon": -1.0}, "`epsilon`"),
    ({"epsilon": 5.0}, "`epsilon`"),
    ({"t_final": 0.0}, "`t_final`"),
    ({"tol": 0.0}, "`tol`"),
])
def test_fatal_shock_bad_input(kwargs, needle):
    with pytest.raises((ValueError, TypeError)) as err:
        fatal_shock(CIRCLE, **kwargs)
    assert needle in str(err.value)


def test_fatal_shock_without_a_stable_equilibrium():
    with pytest.raises(ValueError, match="no stable equilibrium"):
        fatal_shock(hk.HerdingParams(k=10, omega=1, R=1, k1=0.0))


# --------------------------------------------------------------------------- robustness studies

from herdkit.robust import robustness_study  # noqa: E402

TINY = dict(noise="0,0.05", flock_size=[1, 2], runs=6, t_final=20.0, dt=0.05, seed=3, shock=False)
"""5 rows (the baseline and 2 x 2 points), 6 runs each."""


def _same(a, b):
    assert list(a.columns) == list(b.columns)
    for c in a.columns:
        assert np.array_equal(a.columns[c], b.columns[c], equal_nan=True), c
    for x, y in zip(a.herded_times, b.herded_times):
        assert np.array_equal(x, y, equal_nan=True)


@pytest.fixture(scope="module")
def tiny():
    return robustness_study(**TINY)


def test_study_table_is_the_statistics_of_its_runs(tiny):
    from herdkit.robust import settling_times, success_probability

    assert len(tiny) == 5 and tiny.swept == ["noise", "flock_size"]
    assert tiny.columns["baseline"].tolist() == [True, False, False, False, False]
    assert tiny.columns["noise"].tolist() == [0.0, 0.0, 0.0, 0.05, 0.05]
    assert tiny.columns["flock_size"].tolist() == [1, 1, 2, 1, 2]
    assert np.all(tiny.columns["epsilon"] == 0.05 * 2.0)  # 0.05 R of the paper's R = 2
    for i, ht in enumerate(tiny.herded_times):
        assert ht.shape == (6,)
        chi = success_probability(ht, 20.0)
        km = settling_times(ht, 20.0)
        assert (tiny.columns["chi"][i], tiny.columns["chi_low"][i], tiny.columns["chi_high"][i]) == (
            chi.estimate, chi.low, chi.high)
        assert np.array_equal(tiny.columns["median_time"][i], km.median, equal_nan=True)
    # the baseline is the undisturbed first flock size: the same runs as the grid's (noise 0, n = 1) point
    assert np.array_equal(tiny.herded_times[0], tiny.herded_times[1], equal_nan=True)
    assert tiny.grid("chi").shape == (2, 2)


def test_study_runs_match_the_engine_directly(tiny):
    from functools import partial

    from herdkit.engine import simulate_noisy_flocks
    from herdkit.model import Disturbance
    from herdkit.sweep import random_flock

    res = simulate_noisy_flocks(hk.HerdingParams(), partial(random_flock, 2, 1.0, 3), 20.0,
                                disturbance=Disturbance(noise=0.05), dt=0.05, seed=3, epsilon=0.1, n_flocks=6)
    assert np.array_equal(tiny.herded_times[4], res.herded_time, equal_nan=True)


def test_study_identical_for_workers_executors_and_chunking(tiny):
    _same(tiny, robustness_study(**TINY, workers=2))
    _same(tiny, robustness_study(**TINY, chunk_size=4))
    _same(tiny, robustness_study(**TINY, executor="processes", workers=2, chunk_size=3))


def test_study_interrupted_then_resumed(tiny, tmp_path):
    from _faults import interrupt_after

    store = tmp_path / "store"
    with interrupt_after(3), pytest.raises(KeyboardInterrupt):
        robustness_study(**TINY, chunk_size=3, store=store)  # 10 chunks
    assert len(list((store / "chunks").glob("c*.npz"))) == 3
    res = robustness_study(**TINY, chunk_size=3, store=store, resume=True)
    assert (res.info["run"]["computed"], res.info["run"]["reused"]) == (7, 3)
    _same(tiny, res)


def test_study_baseline_fatal_shock():
    res = robustness_study(hk.HerdingParams(k=1, omega=1, R=2, k1=0.0), noise=0.02, runs=3, t_final=20.0, dt=0.05)
    fs = res.info["fatal_shock"]
    ref = fatal_shock(CIRCLE)
    assert fs["minimum"] == pytest.approx(ref.minimum) and fs["kappa"] is None


@pytest.mark.parametrize("kwargs,needle", [
    ({"noise": -0.1}, "`noise`"),
    ({"sensor_noise": "0,-1"}, "`sensor_noise`"),
    ({"delay": -1.0}, "`delay`"),
    ({"delay": 30.0}, "`delay`"),
    ({"runs": 0}, "`runs`"),
    ({"epsilon": 0.0}, "`epsilon`"),
    ({"dt": 40.0}, "`dt`"),
    ({"flock_size": 0}, "`flock_size`"),
    ({"length": 2.0}, "`length`"),
    ({"method": "exact"}, "`method`"),
    ({"T": 20.5}, "`T` = 20.5 is beyond `t_final` = 20"),
])
def test_study_bad_input(kwargs, needle):
    opts = dict(runs=2, t_final=20.0, dt=0.05, shock=False)
    opts.update(kwargs)
    with pytest.raises((ValueError, TypeError)) as err:
        robustness_study(**opts)
    assert needle in str(err.value)


def test_cli_tiny_study_end_to_end(tmp_path, capsys):
    import json

    from herdkit.cli import main

    out = tmp_path / "out"
    argv = ["study", "robustness", "--noise", "0,0.05", "--runs", "6", "--seed", "3", "--t-final", "20", "--dt",
            "0.05", "--flock-size", "1,2", "--no-shock", "--json", "--no-progress", "--out", str(out)]
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["points"]) == 5 and data["swept"] == ["noise", "flock_size"]
    tiny = robustness_study(**TINY)
    for row, chi, ht in zip(data["points"], tiny.columns["chi"], tiny.herded_times):
        assert row["chi"] == chi and row["runs"] == 6
        assert set(row) >= {"chi_interval", "median_settling_time", "median_interval"}
    for name in ("robustness.csv", "report.html", "settling.png", "chi_noise.png", "chi_flock_size.png", "study.json"):
        assert (out / name).is_file(), name
    html = (out / "report.html").read_text()
    assert "baseline" in html and "data:image/png;base64," in html
    assert (out / "robustness.csv").read_text().splitlines()[0].startswith("noise,sensor_noise,delay,flock_size")


@pytest.mark.parametrize("extra,needle", [
    (["--noise=-1"], "`--noise`"), (["--delay=-0.5"], "`--delay`"), (["--runs", "0"], "`--runs`"),
    (["--epsilon", "0"], "`--epsilon`"), (["--delay", "20"], "`--delay`"), (["--resume"], "`--resume`"),
    (["--dt", "0.05", "--delay", "0.01"], "`--delay`"),
])
def test_cli_bad_input_is_one_sentence_exit_2(extra, needle, capsys):
    from herdkit.cli import main

    argv = ["study", "robustness", "--runs", "2", "--t-final", "20", "--no-progress", *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("herdkit study: error:") and needle in err and "\n" not in err and "Traceback" not in err


@pytest.mark.parametrize("kwargs,needle", [
    # 2 rows (baseline + the point) × (18 bytes a run + 400 bytes a chunk / 50 runs) = 52 bytes a run:
    # 8 GiB / 52 = 165191049.8 runs
    ({"runs": 10**12}, "`runs` = 1000000000000 at 2 grid point(s) would need about 4.84e+04 GiB"),
    ({"runs": 10**12}, "give at most 165191049 runs"),
    # a chunk of 2 runs: 100 bytes × 1e9 evaders × (2 + 2) = 372.5 GiB; 8 GiB / 400 = 21474836 evaders
    ({"runs": 2, "flock_size": 10**9}, "`flock_size` = 1000000000 would need about 373 GiB"),
    ({"runs": 2, "flock_size": 10**9}, "at most 21474836 evaders"),
])
def test_study_scale_is_refused_before_any_chunk(kwargs, needle, monkeypatch):
    import herdkit.engine

    def no_run(*a, **k):
        raise AssertionError("a run started")

    monkeypatch.setattr(herdkit.engine, "simulate_noisy_flocks", no_run)
    with pytest.raises(ValueError) as err:
        robustness_study(t_final=1.0, dt=0.1, shock=False, **kwargs)
    assert needle in str(err.value)


def test_study_work_bound_counts_runs_evaders_and_steps(monkeypatch):
    # 3 runs × (2 + 2 evaders: the baseline and the one grid point, each a flock of 2) × 1/0.01 = 100 steps
    # = 1200 evader-steps: a bound of 1200 plans the study, 1199 refuses it before any run.
    import herdkit.engine
    from herdkit.robust._study import study_job

    job, _ = study_job(noise=0.05, flock_size=2, runs=3, t_final=1.0, dt=0.01, max_evader_steps=1200)
    assert sum(it["stop"] - it["start"] for it in job.items) == 6

    def no_run(*a, **k):
        raise AssertionError("a run started")

    monkeypatch.setattr(herdkit.engine, "simulate_noisy_flocks", no_run)
    with pytest.raises(ValueError) as err:
        robustness_study(noise=0.05, flock_size=2, runs=3, t_final=1.0, dt=0.01, max_evader_steps=1199, shock=False)
    assert "would take 1.2e+03 evader-steps" in str(err.value) and "`max_evader_steps` = 1.2e+03" in str(err.value)


def test_cli_work_bound_exit_2(capsys):
    from herdkit.cli import main

    argv = ["study", "robustness", "--runs", "3", "--flock-size", "2", "--t-final", "1", "--dt", "0.01",
            "--noise", "0.05", "--max-evader-steps", "1199", "--no-progress"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("herdkit study: error:") and "raise `--max-evader-steps`" in err and "\n" not in err


@pytest.mark.parametrize("extra,needle", [
    (["--runs", "1000000000000"], "`--runs` = 1000000000000"), (["--flock-size", "1e9"], "`--flock-size` = 1000000000"),
])
def test_cli_scale_refusals_exit_2(extra, needle, capsys):
    from herdkit.cli import main

    argv = ["study", "robustness", "--runs", "2", "--t-final", "1", "--dt", "0.1", "--no-progress", *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("herdkit study: error:") and needle in err and "\n" not in err


@pytest.mark.parametrize("sub", ["afile/sub", "afile", "afile/a/b"])
def test_cli_out_below_a_file_is_refused_before_any_run(sub, tmp_path, capsys, monkeypatch):
    import herdkit.robust._study as study_mod
    from herdkit.cli import main

    (tmp_path / "afile").write_text("")
    monkeypatch.setattr(study_mod, "run_chunks", lambda *a, **k: (_ for _ in ()).throw(AssertionError("ran")))
    argv = ["study", "robustness", "--runs", "2", "--t-final", "1", "--dt", "0.1", "--no-progress", "--no-shock",
            "--out", str(tmp_path / sub)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "`--out`" in err and "is a file, not a folder" in err and "\n" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_report_is_written_atomically(tiny, tmp_path, monkeypatch):
    import herdkit.robust._report as report

    out = tmp_path / "new" / "report"
    names = [p.name for p in tiny.write_report(out)]
    assert set(names) >= {"robustness.csv", "report.html", "study.json", "settling.png"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new"] and sorted(p.name for p in out.iterdir()) == sorted(names)

    def broken(result):
        raise RuntimeError("figure failed")

    monkeypatch.setattr(report, "settling_figure", broken)
    other = tmp_path / "other"
    with pytest.raises(RuntimeError):
        tiny.write_report(other)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new"]  # no folder, no temporary left
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(RuntimeError):
        tiny.write_report(out)  # an existing report is left as it was
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before and sorted(p.name for p in out.parent.iterdir()) == ["report"]


def test_fatal_shock_horizon_is_reported_and_stable_for_the_circle_law():
    shock = fatal_shock(CIRCLE, directions=4, tol=0.01)
    assert shock.stable and shock.horizon == 200.0 and shock.to_dict()["horizon"] == 200.0
    again = fatal_shock(CIRCLE, directions=4, tol=0.01, t_final=400.0)  # the horizon doubled: the same answer
    np.testing.assert_allclose(again.radius, shock.radius, atol=0.01)


def test_fatal_shock_spiral_law_against_scipy_within_the_stated_horizon():
    # The paper's spiral law at κ = 0.7981: a shocked flock returns ever more slowly the farther it is pushed
    # (returning by t = 6366 from 3.218, by 6488 from 3.225 along this ray), so the horizon grows to its cap and
    # the answer is stated as "no return within ε by t = H". Checked against a DOP853 integration of the
    # turning-frame field typed out here.
    from scipy.integrate import solve_ivp
    from scipy.optimize import fsolve

    k, om, R, k1, kap = 1.0, 2.0, 2.0, 1.0, 0.7980987954642297
    a = 3 * math.pi / 8

    def rhs(t, x):
        u, v = x
        rp = R * math.exp(k1 * (math.hypot(u, v) - kap))
        f = k / ((u - rp) ** 2 + v**2) ** 1.5
        return [f * (u - rp) + om * v, f * v - om * u]

    shock = fatal_shock(hk.HerdingParams(), kap, directions=[a], tol=0.01, t_final=200.0, max_horizon=800.0)
    assert shock.horizon == 800.0 and not shock.stable  # a fatal end at 400 returned by 800; 1600 is past the cap
    eq = fsolve(lambda x: rhs(0, x), shock.equilibrium, xtol=1e-14)
    np.testing.assert_allclose(shock.equilibrium, eq, atol=1e-9)
    H, eps = shock.horizon, shock.epsilon

    def back_by_H(s):
        sol = solve_ivp(rhs, (0, H), eq + s * np.array([math.cos(a), math.sin(a)]), method="DOP853", rtol=1e-10,
                        atol=1e-12)
        return math.hypot(*(sol.y[:, -1] - eq)) <= eps

    assert back_by_H(shock.safe[0] - 0.01) and not back_by_H(shock.radius[0] + 0.01)
