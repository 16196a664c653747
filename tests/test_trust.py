"""Every answer right or refused: the defects found by probing herdkit 0.1.0, one test per class.

Each test names the input that used to give a wrong answer, a crash or a hang, and checks
that it now gives the right answer or one sentence naming the option (exit status 2 on the
command line), within a bounded time.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import herdkit as hk
from herdkit.cli import main
from herdkit.engine import Status as EngineStatus
from herdkit.engine import label_circle, label_leaders, simulate_flock

SPIRAL = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
CIRCLE = hk.HerdingParams(k=1.0, omega=1.0, R=2.0, k1=0.0)


def cli(capsys, *argv):
    t0 = time.perf_counter()
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err, time.perf_counter() - t0


def one_sentence(err: str) -> bool:
    return len(err.strip().splitlines()) == 1 and "Traceback" not in err


# ----------------------------------------------------------------------------- wrong results


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"collision_distance": -1.0}, "`collision_distance` must be positive"),
        ({"collision_distance": 0.0}, "`collision_distance` must be positive"),
        ({"settle_tol": -1.0}, "`settle_tol` must be positive"),
        ({"settle_tol": 0.0}, "`settle_tol` must be positive"),
        ({"rtol": 1e-20}, "`rtol` must lie in"),
        ({"max_steps": 0}, "`max_steps` must be at least 1"),
        ({"workers": 0}, "`workers` must be at least 1"),
    ],
)
def test_engine_entries_share_the_validation_of_simulate(kwargs, message):
    """basin(collision_distance=-1) marked cells collided, settle_tol=-1 settled them, settle_tol=0 never settled:
    the engine's public entries now refuse what simulate refuses, with the same message."""
    for call in (
        lambda: label_circle(CIRCLE, [[0.1, 0.1]], targets=(), t_final=1.0, **kwargs),
        lambda: label_leaders(SPIRAL, [[0.5, 0.1]], t_final=1.0, **kwargs),
    ):
        with pytest.raises(ValueError, match=message):
            call()
    simulate_like = {k: v for k, v in kwargs.items() if k in ("collision_distance", "rtol", "max_steps")}
    if simulate_like:
        with pytest.raises(ValueError, match=message):
            hk.simulate(SPIRAL, [[0.5, 0.1]], 1.0, **simulate_like)
    flock_like = {k: v for k, v in kwargs.items() if k in ("collision_distance", "rtol", "workers")}
    if flock_like:
        with pytest.raises(ValueError, match=message):
            simulate_flock(SPIRAL, [[0.5, 0.1]], 1.0, **flock_like)


def test_cli_and_library_give_the_same_rule_in_the_command_s_words(capsys):
    with pytest.raises(ValueError, match="`settle_tol` must be smaller than R = 2"):
        hk.basin(SPIRAL, grid=4, t_final=5.0, settle_tol=3.0)
    code, out, err, _ = cli(capsys, "basin", "--grid", "4", "--t-final", "5", "--settle-tol", "3", "--no-progress")
    assert code == 2 and out == "" and one_sentence(err)
    assert "`--settle-tol` must be smaller than R = 2" in err and "`settle_tol`" not in err
    code, out, err, _ = cli(capsys, "basin", "--grid", "1")
    assert code == 2 and "`--grid` must be at least 2" in err and "`grid`" not in err


# ----------------------------------------------------------------------------- crashes


def test_extreme_speed_law_fails_cleanly_not_inside_its_failure_path(capsys):
    """simulate(k=1e300) used to crash in its own failure path ("list indices must be integers ...")."""
    for params in (hk.HerdingParams(k=1e300), hk.HerdingParams(k=1e300, k1=0.0)):
        traj = hk.simulate(params, [[0.7071, 0.7071]], 60.0)
        assert traj.status is hk.Status.FAILED
        assert traj.message.startswith("The integrator failed after t = 0")
        assert np.isfinite(traj.evaders).all() and traj.t[0] == 0.0
    code, out, err, _ = cli(capsys, "simulate", "--k", "1e300", "--json")
    assert code == 1 and '"status": "failed"' in out and "Traceback" not in err
    code, out, err, _ = cli(capsys, "simulate", "--omega", "1e300")
    assert code == 2 and one_sentence(err) and "`--t-final` = 60 is beyond what double precision resolves" in err


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: hk.equilibria(hk.HerdingParams(k1=1e300)), "double precision"),
        (lambda: hk.equilibria(SPIRAL, kappa=1e300), r"`kappa` = 1e\+300 is beyond what double precision resolves"),
        (lambda: hk.design_omega(hk.HerdingParams(R=1e300), 0.3), "double precision"),
        (lambda: hk.theory_report(hk.HerdingParams(omega=1e-300)), "double precision"),
        (lambda: hk.equilibria(hk.HerdingParams(R=1e-300)), "double precision"),
    ],
)
def test_overflowing_theory_is_refused_in_one_sentence(call, message):
    """Raw OverflowError / ZeroDivisionError tracebacks before."""
    with pytest.raises(ValueError, match=message):
        call()


def test_cli_overflow_and_memory_are_refused(capsys):
    code, out, err, _ = cli(capsys, "design", "--R", "1e300", "--radius", "0.3")
    assert code == 2 and one_sentence(err) and "double precision" in err
    code, out, err, _ = cli(capsys, "equilibrium", "--k1", "1e300")
    assert code == 2 and one_sentence(err)
    # the reference path has a size and memory guard now, checked before the flock is drawn
    code, out, err, seconds = cli(capsys, "simulate", "--random", "100000000", "--t-final", "1")
    assert code == 2 and one_sentence(err) and "more than the reference path takes" in err and "simulate_flock" in err
    code, out, err, seconds2 = cli(capsys, "simulate", "--random", "20000", "--samples", "100000", "--t-final", "1")
    assert code == 2 and one_sentence(err) and "GiB" in err and "simulate_flock" in err
    assert seconds < 5.0 and seconds2 < 5.0


# ----------------------------------------------------------------------------- hangs


def test_work_beyond_any_budget_is_refused_up_front(capsys):
    """Both ran for minutes with nothing on the screen."""
    code, _, err, seconds = cli(capsys, "simulate", "--evader", "1,1", "--t-final", "1e300")
    assert code == 2 and one_sentence(err) and "`--t-final` = 1e+300 is beyond what double precision resolves" in err
    code, _, err, seconds2 = cli(capsys, "basin", "--grid", "8", "--kappa", "1e300")
    assert code == 2 and one_sentence(err) and "`--kappa` = 1e+300 is beyond what double precision resolves" in err
    assert seconds < 5.0 and seconds2 < 5.0


def test_a_run_that_spends_its_step_budget_stops_with_a_clear_status(capsys):
    traj = hk.simulate(SPIRAL, [[1.0, 1.0]], 1e9, max_steps=200)
    assert traj.status is hk.Status.MAX_STEPS and traj.info["steps"] == 200
    assert "max_steps = 200 ran out at t = " in traj.message and traj.t[-1] < 1e9
    assert np.isfinite(traj.evaders).all()
    code, out, err, _ = cli(capsys, "simulate", "--t-final", "1e9", "--max-steps", "200", "--json")
    assert code == 1 and '"status": "max_steps"' in out


def test_follower_horizon_is_bounded_by_the_leader_table():
    with pytest.raises(ValueError, match="`t_final` = 2000 is longer than a leader table covers"):
        hk.basin(SPIRAL, grid=4, t_final=2000.0)


# ----------------------------------------------------------------------------- API consistency


def test_progress_takes_true_false_or_a_callable_everywhere():
    seen = []
    res = hk.basin(SPIRAL, grid=4, t_final=20.0, progress=seen.append)
    assert sum(seen) == 16
    assert hk.basin(SPIRAL, grid=4, t_final=20.0, progress=True).labels.shape == (4, 4)  # was a TypeError
    assert hk.basin(SPIRAL, grid=4, t_final=20.0, progress=False).labels.tolist() == res.labels.tolist()
    times = []
    hk.simulate(SPIRAL, [[0.5, 0.5]], 10.0, progress=times.append)
    assert math.isclose(sum(times), 10.0, rel_tol=1e-12)
    for bad in ("yes", 1, 0.5):
        with pytest.raises(TypeError, match="`progress` must be True"):
            hk.basin(SPIRAL, grid=4, t_final=20.0, progress=bad)
        with pytest.raises(TypeError, match="`progress` must be True"):
            hk.simulate(SPIRAL, [[0.5, 0.5]], 1.0, progress=bad)


def test_defaults_are_the_paper_example_everywhere():
    assert hk.HerdingParams() == hk.HerdingParams(1.0, 2.0, 2.0, 1.0) == hk.HerdingParams(**hk.PAPER_EXAMPLE)
    res = hk.basin(grid=4, t_final=50.0)  # used to fail: the default case needs kappa and k1 > 0
    assert res.case == "follower" and res.kappa == hk.DEFAULT_KAPPA == 1.0 and res.params == hk.HerdingParams()
    # the paper's r* (Fig 8(a) caption: 0.4458) with kappa = 1 by default
    assert f"{hk.equilibria(hk.HerdingParams())[0].r:.4f}" == "0.4458"
    radius = hk.pi_roa_radius(CIRCLE)  # was an AttributeError
    assert radius == hk.pi_roa_radius(hk.leader_ellipse(CIRCLE))
    with pytest.raises(TypeError, match="`n` must be an integer"):
        hk.kappa_sweep(SPIRAL, 16.0)  # 16.0 was taken as one kappa
    d = hk.design_omega(hk.HerdingParams(k1=0.0), 0.1)
    assert d.params.omega == pytest.approx(2.50627, rel=1e-5) and d.params.R == 2.0
    sweep = hk.parameter_sweep(hk.HerdingParams(), omega="2,5")
    assert sweep.columns["r_star"].round(4).tolist() == [0.4458, 0.2434]  # Fig 8 caption, (a) and (b)


def test_simulate_and_simulate_flock_take_the_same_arguments():
    ref = hk.simulate(SPIRAL, [[0.5, 0.1], [0.2, -0.3]], 5.0, t_eval=[0.0, 2.5, 5.0])
    eng = simulate_flock(SPIRAL, [[0.5, 0.1], [0.2, -0.3]], 5.0, t_eval=[0.0, 2.5, 5.0])
    np.testing.assert_allclose(eng.positions("xy"), ref.evaders, atol=1e-6)
    assert eng.t.tolist() == ref.t.tolist() == [0.0, 2.5, 5.0]


def test_status_names_and_count_keys_agree():
    assert {"ESCAPED", "COLLIDED", "MAX_STEPS"} <= set(hk.Status.__members__) & set(EngineStatus.__members__)
    assert "COLLISION" not in hk.Status.__members__
    res = label_circle(CIRCLE, [[0.1, 0.1], [3.0, 0.0]], targets=hk.equilibria(CIRCLE), t_final=200.0)
    basin = hk.basin(CIRCLE, "circle", grid=4, t_final=100.0)
    assert set(res.counts()) == set(basin.counts()) == {"undecided", "escaped", "collided", "equilibrium_0",
                                                        "equilibrium_1"}


@pytest.mark.parametrize("command", ["simulate", "equilibrium", "design", "basin", "roa", "sweep"])
def test_every_help_shows_the_paper_defaults(command, capsys):
    assert main([command, "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for option, value in (("--k", "1"), ("--R", "2"), ("--k1", "1")):
        assert f"{option} " in text and f"(default {value}" in text
    if command != "design":
        assert "(default 2)" in text  # omega
    if command in ("equilibrium", "design", "basin", "roa", "sweep"):
        assert "kappa" in text and "(default 1)" in text


def test_no_progress_bar_before_an_input_error(capsys):
    code, out, err, _ = cli(capsys, "basin", "--grid", "4", "--kappa", "1", "--settle-tol", "5")
    assert code == 2 and one_sentence(err) and "it/s" not in err and "traj" not in err


# ----------------------------------------------------------------------------- extremes, as a property

EXTREMES = st.sampled_from([1e-300, 1e-100, 1e-8, 1.0, 3.0, 1e8, 1e100, 1e300])


@settings(max_examples=60, deadline=None, derandomize=True)
@given(k=EXTREMES, omega=EXTREMES, R=EXTREMES, k1=st.sampled_from([0.0, 1e-300, 1e-5, 1.0, 1e5, 1e300]))
def test_theory_at_extreme_parameters_answers_or_refuses(k, omega, R, k1):
    """Any finite positive parameters: an answer, or one ValueError sentence; never another exception."""
    params = hk.HerdingParams(k=k, omega=omega, R=R, k1=k1)
    for call in (
        lambda: hk.conditions(params),
        lambda: hk.equilibria(params),
        lambda: hk.theory_report(params).to_dict(),
        lambda: hk.design_omega(params, 0.3 * R),
    ):
        t0 = time.perf_counter()
        try:
            result = call()
        except ValueError as exc:
            assert str(exc) and "\n" not in str(exc)
        else:
            assert result is not None
        assert time.perf_counter() - t0 < 10.0
