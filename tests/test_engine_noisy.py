"""Many noisy flocks (herdkit.engine.simulate_noisy_flocks) against independent numerics.

* σ = τ = 0: the fixed-step result converges to the adaptive engine's (simulate_flock, tight tolerances) with
  the scheme's order on the drift (Euler–Maruyama 1, SRA1's and weak2's drift parts 2), observed from three
  step sizes.
* The same stream: flock i of a seed and herdkit.stochastic.simulate_sde with that seed and index i (both
  numpy.random.default_rng(SeedSequence([seed, i])), drawn in the same order) give the same states to rounding,
  under sensor noise, delay, a sensor period, a speed limit and either feedback, for every scheme.
* Statistics: the mean and variance of an evader's position under the circle law over 2000 flocks agree with
  400 independent runs of simulate_sde within 4 standard errors.
* Reproducibility: 1 and 2 workers, and flocks computed in chunks, give identical bits.
* T_h(ε) follows its definition on the kept outputs; collisions freeze; bad input is refused in one sentence.
"""

from __future__ import annotations

import numpy as np
import pytest

import herdkit as hk
import herdkit.stochastic as S
from herdkit.engine import simulate_flock, simulate_noisy_flocks
from herdkit.model import Disturbance, Model, Repulsion

PAPER = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0)
CIRCLE = hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=0.0)
FLOCK = np.array([[0.9, 0.1], [0.3, -0.5], [-0.4, 0.2]])


def random_flocks(m: int, n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    r = 0.8 * np.sqrt(rng.uniform(size=(m, n)))
    a = rng.uniform(0, 2 * np.pi, size=(m, n))
    return np.stack([r * np.cos(a), r * np.sin(a)], -1)


# --------------------------------------------------------------------------- deterministic limit


@pytest.mark.parametrize("scheme, order", [("euler-maruyama", 1.0), ("sra1", 2.0), ("weak2", 2.0)])
@pytest.mark.parametrize("model", [Model.from_params(PAPER), Model().with_(speed_limit=3.0),
                                   Model().with_(feedback="farthest")], ids=["paper", "limited", "farthest"])
def test_deterministic_limit_converges_with_the_schemes_order(scheme, order, model):
    ref = simulate_flock(model, FLOCK, 4.0, t_eval=[4.0], rtol=1e-12, atol=1e-14).final_uv
    errs = []
    for dt in (0.004, 0.002, 0.001):
        r = simulate_noisy_flocks(model, FLOCK[None], 4.0, dt=dt, scheme=scheme)
        assert np.all(r.status == 3)
        errs.append(float(np.max(np.abs(r.final_uv[0] - ref))))
    observed = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(observed - order) < 0.15), (errs, observed)


# --------------------------------------------------------------------------- the same normals as the reference path


CASES = [
    (Model.from_params(PAPER), Disturbance(noise=0.05), "euler-maruyama"),
    (Model.from_params(PAPER), Disturbance(noise=0.05, sensor_noise=0.02, delay=0.37), "sra1"),
    (Model().with_(speed_limit=3.0), Disturbance(noise=0.05, sensor_noise=0.02, delay=0.3), "euler-maruyama"),
    (Model().with_(speed_limit=3.0), Disturbance(noise=0.05, delay=0.234), "sra1"),
    (Model().with_(feedback="farthest"), Disturbance(noise=0.04, sensor_noise=0.03, delay=0.5), "sra1"),
    (Model.from_params(CIRCLE), Disturbance(noise=0.05), "sra1"),
    (Model.from_params(PAPER), Disturbance(sensor_noise=0.05), "euler-maruyama"),
    (Model.from_params(PAPER), Disturbance(noise=0.03, sensor_noise=0.05, sensor_period=0.05, delay=0.13), "sra1"),
    (Model.from_params(CIRCLE), Disturbance(noise=0.03, sensor_noise=0.05), "euler-maruyama"),
    # weak2: its stage at t + h, with a delay of exactly one step (the stage reads the ring's newest entry), a
    # delay between steps, sensor samples held over a period, a speed limit and the farthest feedback
    (Model.from_params(PAPER), Disturbance(noise=0.05, sensor_noise=0.02, sensor_period=0.05), "weak2"),
    (Model.from_params(PAPER), Disturbance(noise=0.05, sensor_noise=0.02, delay=0.01), "weak2"),
    (Model().with_(speed_limit=3.0), Disturbance(noise=0.05, sensor_noise=0.02, delay=0.234), "weak2"),
    (Model().with_(feedback="farthest"), Disturbance(noise=0.04, delay=0.5), "weak2"),
]


@pytest.mark.parametrize("model, dist, scheme", CASES)
def test_same_seed_and_index_same_states_as_simulate_sde(model, dist, scheme):
    flocks = np.stack([FLOCK, FLOCK[::-1] * 0.9, FLOCK * np.array([1.0, -1.0])])
    times = np.linspace(0.0, 3.0, 7)
    r = simulate_noisy_flocks(model, flocks, 3.0, disturbance=dist, dt=0.01, scheme=scheme, seed=7, t_eval=times,
                              first_index=4)
    assert np.array_equal(r.indices, [4, 5, 6])
    for k in range(3):
        tr = S.simulate_sde(model, flocks[k], 3.0, disturbance=dist, dt=0.01, scheme=scheme, seed=7, index=4 + k,
                            t_eval=times)
        assert tr.status.value == "completed"
        np.testing.assert_allclose(r.positions("xy")[k], tr.evaders, rtol=0, atol=1e-12)
        np.testing.assert_allclose(r.theta[k], tr.angle, rtol=0, atol=1e-12)
        assert np.abs(r.positions("xy")[k, -1] - flocks[k]).max() > 0.05  # it moved
    # another index is another stream
    other = S.simulate_sde(model, flocks[0], 3.0, disturbance=dist, dt=0.01, scheme=scheme, seed=7, index=5,
                           t_eval=times)
    assert np.abs(other.evaders[-1] - r.positions("xy")[0, -1]).max() > 1e-4


# --------------------------------------------------------------------------- the default scheme


def test_euler_maruyama_inflates_a_turning_radius_and_sra1_does_not():
    """Far from the pursuer (r = 1000, drift speed k/d² ≈ 1e-6) an evader only turns with the frame at −ω.
    An Euler step of that rotation multiplies its radius by √(1 + ω²h²); SRA1's by (1 + ω⁴h⁴/4)^{1/2}."""
    omega, h, t_final, r_start = 2.0, 0.01, 10.0, 1000.0
    steps = 1000
    em_growth = (1.0 + omega**2 * h**2) ** (steps / 2)  # = e^{ω² h t / 2} to O(h): 1.22136
    assert abs(em_growth - 1.22136) < 1e-5
    start = np.array([[r_start * 0.6, r_start * 0.8]])
    dist = Disturbance(noise=1e-6)
    r = simulate_noisy_flocks(CIRCLE, np.repeat(start[None], 4, axis=0), t_final, disturbance=dist, dt=h, seed=2,
                              scheme="euler-maruyama")
    assert np.all(r.status == 3)
    radius = np.hypot(*r.final_uv[:, 0].T).mean()
    assert abs(radius / r_start / em_growth - 1.0) < 1e-4
    default = simulate_noisy_flocks(CIRCLE, np.repeat(start[None], 4, axis=0), t_final, disturbance=dist, dt=h,
                                    seed=2)
    assert default.scheme == "sra1"
    assert abs(np.hypot(*default.final_uv[:, 0].T).mean() / r_start - 1.0) < 1e-4
    for scheme, expected in (("euler-maruyama", em_growth), (None, 1.0)):
        kw = {} if scheme is None else {"scheme": scheme}
        tr = S.simulate_sde(CIRCLE, start, t_final, disturbance=dist, dt=h, seed=2, t_eval=[t_final], **kw)
        assert abs(float(tr.final_radii[0]) / r_start / expected - 1.0) < 1e-4
        assert tr.info["scheme"] == (scheme or "sra1")


# --------------------------------------------------------------------------- statistics


def test_mean_and_variance_agree_with_independent_reference_runs():
    start = np.array([[0.5, 0.3]])
    dist = Disturbance(noise=0.1)
    r = simulate_noisy_flocks(CIRCLE, np.repeat(start[None], 2000, axis=0), 2.0, disturbance=dist, dt=0.01, seed=3)
    a = r.final_xy()[:, 0, :]
    b = np.array([S.simulate_sde(CIRCLE, start, 2.0, disturbance=dist, dt=0.01, seed=11, index=i,
                                 t_eval=[2.0]).evaders[-1, 0] for i in range(400)])
    for k in range(2):
        x, y = a[:, k], b[:, k]
        se = np.sqrt(x.var(ddof=1) / x.size + y.var(ddof=1) / y.size)
        assert abs(x.mean() - y.mean()) < 4 * se
        sev = np.sqrt((np.mean((x - x.mean()) ** 4) - x.var() ** 2) / x.size
                      + (np.mean((y - y.mean()) ** 4) - y.var() ** 2) / y.size)
        assert abs(x.var(ddof=1) - y.var(ddof=1)) < 4 * sev
    # the noise did spread the flocks (a test that would pass with σ = 0 would prove nothing)
    assert a.std(axis=0).min() > 0.02


# --------------------------------------------------------------------------- reproducibility


def test_workers_and_chunks_do_not_change_any_flock():
    fl = random_flocks(20, 8, seed=1)
    d = Disturbance(noise=0.05, sensor_noise=0.02, delay=0.2)
    kw = dict(disturbance=d, dt=0.01, seed=5, epsilon=0.2, scheme="sra1")
    one = simulate_noisy_flocks(PAPER, fl, 5.0, workers=1, **kw)
    two = simulate_noisy_flocks(PAPER, fl, 5.0, workers=2, **kw)
    lo = simulate_noisy_flocks(PAPER, fl[:10], 5.0, workers=2, **kw)
    hi = simulate_noisy_flocks(PAPER, fl[10:], 5.0, workers=2, first_index=10, **kw)
    made = simulate_noisy_flocks(PAPER, lambda i: fl[i], 5.0, n_flocks=20, **kw)
    for other in (two, made):
        assert np.array_equal(one.final_uv, other.final_uv)
        assert np.array_equal(one.herded_time, other.herded_time, equal_nan=True)
        assert np.array_equal(one.status, other.status)
    assert np.array_equal(one.final_uv, np.concatenate([lo.final_uv, hi.final_uv]))
    assert np.array_equal(one.indices, np.concatenate([lo.indices, hi.indices]))
    # different flocks draw different noise
    same = simulate_noisy_flocks(PAPER, np.repeat(fl[:1], 2, axis=0), 5.0, **kw)
    assert not np.array_equal(same.final_uv[0], same.final_uv[1])


# --------------------------------------------------------------------------- herded time, events


def herded_by_definition(uv: np.ndarray, t: np.ndarray, target: np.ndarray, eps: float) -> float:
    """T_h typed out: the first time after the last time some evader is outside ε of the target; NaN if outside
    at the end, 0 if never outside."""
    inside = np.all(np.hypot(uv[..., 0] - target[0], uv[..., 1] - target[1]) <= eps, axis=1)
    bad = np.flatnonzero(~inside)
    if bad.size == 0:
        return 0.0
    return float(t[bad[-1] + 1]) if bad[-1] + 1 < t.size else np.nan


def test_herded_time_follows_its_definition_on_every_step_whatever_the_outputs():
    fl = random_flocks(30, 5, seed=2)
    eps = 0.08
    kw = dict(disturbance=Disturbance(noise=0.01), dt=0.01, seed=1, epsilon=eps)
    every = simulate_noisy_flocks(PAPER, fl, 20.0, keep_outputs=True, **kw)  # every step kept
    assert every.t.size == 2001 and every.uv.shape == (30, 2001, 5, 2)
    for i in range(30):
        eq = hk.equilibria(PAPER, kappa=float(np.max(np.hypot(fl[i, :, 0], fl[i, :, 1]))))[0]
        assert np.allclose(every.target[i], [eq.u, eq.v])
        expected = herded_by_definition(every.uv[i], every.t, np.array([eq.u, eq.v]), eps)
        assert np.array_equal(every.herded_time[i], expected, equal_nan=True)
    herded = every.herded_time[np.isfinite(every.herded_time)]
    assert herded.size >= 20 and np.all(herded > 0)  # most flocks are herded by t = 20 at this noise
    # outputs only up to t = 5 (or none kept) change no herded time, although many flocks settle after 5
    assert np.sum(herded > 5.0) >= 10
    for short in (simulate_noisy_flocks(PAPER, fl, 20.0, t_eval=[0.0, 5.0], **kw),
                  simulate_noisy_flocks(PAPER, fl, 20.0, **kw)):
        assert np.array_equal(short.herded_time, every.herded_time, equal_nan=True)


def test_a_flock_that_lost_an_evader_to_a_collision_is_never_herded():
    """The second evader starts 0.1 outside the collision distance 0.8, ahead of the pursuer on its path: the
    frame's rotation (speed ωR = 4) carries it into the pursuer faster than the repulsion (1/d² ≈ 1.2) holds it
    off. ε = 3 holds every evader, the frozen one too, all along: without the collision T_h would be 0."""
    fl = np.array([[[0.3, 0.1], [2.0, 0.9], [0.1, -0.2]], [[0.3, 0.1], [0.2, 0.1], [0.1, -0.2]]])
    r = simulate_noisy_flocks(CIRCLE, fl, 3.0, disturbance=Disturbance(noise=0.01), dt=0.01, seed=0,
                              collision_distance=0.8, epsilon=3.0, keep_outputs=True)
    assert r.status.tolist() == [[3, 2, 3], [3, 3, 3]]
    assert 0.0 < r.t_event[0, 1] < 0.1
    k = int(round(r.t_event[0, 1] / 0.01))
    d = np.hypot(r.uv[0, :, 1, 0] - 2.0, r.uv[0, :, 1, 1])
    assert d[k] < 0.8 <= d[k - 1]
    assert np.all(r.uv[0, k:, 1] == r.uv[0, k, 1])  # frozen in the turning frame
    assert np.all(np.hypot(r.uv[..., 0] - r.target[:, None, None, 0], r.uv[..., 1] - r.target[:, None, None, 1])
                  <= 3.0)
    assert np.isnan(r.herded_time[0]) and r.herded_time[1] == 0.0
    # the spiral law's leader collides: the flock stops there, the others LEADER_LOST, never herded
    lost = simulate_noisy_flocks(PAPER, np.array([[[2.0, 0.9], [0.2, 0.1]]]), 3.0,
                                 disturbance=Disturbance(noise=0.01), dt=0.01, seed=0, collision_distance=0.8,
                                 epsilon=3.0)
    assert lost.status[0].tolist() == [2, 6]
    assert lost.t_stop[0] == lost.t_event[0, 0] > 0.0 and np.isnan(lost.herded_time[0])


def test_a_state_that_stops_being_finite_ends_the_flock_step_failed_at_the_last_finite_state():
    """σ_r = 1000: r̃0 = r0 + 1000 ν puts the pursuer at R e^{±1000}: at infinity the drift is NaN."""
    fl = random_flocks(20, 3, seed=4)
    r = simulate_noisy_flocks(PAPER, fl, 2.0, disturbance=Disturbance(sensor_noise=1000.0), dt=0.01, seed=1,
                              epsilon=0.1, keep_outputs=True)
    assert np.all(r.status == 5)
    assert np.all(np.isfinite(r.t_stop)) and np.all(r.t_stop < 2.0)
    assert np.all(r.t_event == r.t_stop[:, None])
    assert np.all(np.isfinite(r.final_uv)) and np.all(np.isfinite(r.uv)) and np.all(np.isnan(r.herded_time))
    for i in range(20):
        k = int(round(r.t_stop[i] / 0.01))
        assert np.all(r.uv[i, k:] == r.final_uv[i])  # the last finite state, repeated after the stop
    # the same flocks without sensor noise run to the end
    calm = simulate_noisy_flocks(PAPER, fl, 2.0, disturbance=Disturbance(noise=0.01), dt=0.01, seed=1)
    assert np.all(calm.status == 3) and np.all(np.isnan(calm.t_stop))


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("kwargs, words", [
    (dict(dt=0.0), "`dt` must be positive"),
    (dict(dt=2.0), "`dt` = 2 is longer than `t_final`"),
    (dict(dt=0.01, disturbance=Disturbance(delay=1.0)), "`delay` = 1 is not shorter than `t_final`"),
    (dict(dt=0.01, disturbance=Disturbance(delay=0.005)), "`delay` = 0.005 is shorter than the step"),
    (dict(dt=0.01, disturbance={"noise": -1.0}), "`noise` must be zero or positive"),
    (dict(dt=0.01, scheme="milstein"), "`scheme` must be one of euler-maruyama, sra1"),
    (dict(dt=0.01, t_eval=[0.5, 0.555]), "`t_eval` must lie on the step grid"),
    (dict(dt=0.01, epsilon=0.0), "`epsilon` must be positive"),
    (dict(dt=0.01, max_memory=200, t_eval=[0.5, 1.0]), "more than max_memory"),
    (dict(dt=0.01, n_flocks=3), "`n_flocks` is for a callable"),
    # the step budget and every allocation are checked up front, never left to NumPy or a long run
    (dict(dt=1e-300), "`dt` = 1e-300 would take 1e+300 steps to `t_final` = 1, more than `max_steps` = 1e+08"),
    (dict(dt=1e-9, t_eval=[0.0, 1.0]), "more than `max_steps` = 1e+08; give a larger `dt`"),
    (dict(dt=1e-5, max_steps=1000), "more than `max_steps` = 1e+03"),
    (dict(dt=1e-7, max_memory=50_000_000), "more than max_memory"),  # 10^7 output times: 80 MB
    # the reference path's grid rules
    (dict(dt=0.3), "`t_final` = 1 is not a multiple of `dt` = 0.3; give a step that divides it"),
    (dict(dt=0.01, disturbance=Disturbance(sensor_noise=0.1, sensor_period=1e-300)),
     "`sensor_period` = 1e-300 is not a multiple of `dt` = 0.01; give a sensor period of a whole number of steps"),
    (dict(dt=0.01, disturbance=Disturbance(sensor_noise=0.1, sensor_period=0.015)),
     "`sensor_period` = 0.015 is not a multiple of `dt` = 0.01"),
])
def test_bad_input_is_refused_in_one_sentence(kwargs, words):
    with pytest.raises((ValueError, TypeError)) as e:
        simulate_noisy_flocks(PAPER, FLOCK[None], 1.0, **kwargs)
    assert words in str(e.value)
    assert str(e.value).count(". ") == 0 or "e.g." in str(e.value)


@pytest.mark.parametrize("call, words", [
    # herdkit.simulate.MAX_PHASE = 2^40 rad of the pursuer's angle ω t_final (ω = 2)
    (lambda: simulate_noisy_flocks(PAPER, FLOCK[None], 1e300, dt=1e299),
     "`t_final` = 1e+300 is beyond what double precision resolves at omega = 2"),
    (lambda: simulate_noisy_flocks(PAPER, FLOCK[None], 2.0**40, dt=2.0**36), "at most 1.1e+12"),
    # an evader at the pursuer's start, where the model is singular, as simulate_sde refuses it
    (lambda: simulate_noisy_flocks(PAPER, np.stack([FLOCK, [[0.1, 0.1], [2.0 + 1e-4, 0.0], [0.2, 0.0]]]), 1.0,
                                   dt=0.01),
     "evader 1 of flock 1 at [2.0001, 0.0] starts at the pursuer's start (R, 0) = (2, 0) (closer than "
     "collision_distance = 0.002)"),
    (lambda: simulate_noisy_flocks(CIRCLE, lambda i: [[2.1, 0.0]], 1.0, dt=0.01, n_flocks=2, first_index=3,
                                   collision_distance=0.5), "evader 0 of flock 3 at [2.1, 0.0] starts at"),
])
def test_runs_beyond_the_angle_precision_and_starts_at_the_pursuer_are_refused(call, words):
    with pytest.raises(ValueError) as e:
        call()
    assert words in str(e.value)
    assert str(e.value).count(". ") == 0


def test_models_it_does_not_take_are_refused():
    with pytest.raises(ValueError, match="repulsion"):
        simulate_noisy_flocks(Model(repulsion=Repulsion(k_e=0.01)), FLOCK[None], 1.0, dt=0.01)
    with pytest.raises(ValueError, match="give `n_flocks`"):
        simulate_noisy_flocks(PAPER, lambda i: FLOCK, 1.0, dt=0.01)
    with pytest.raises(ValueError, match="same number of evaders"):
        simulate_noisy_flocks(PAPER, lambda i: FLOCK[: 2 + i], 1.0, dt=0.01, n_flocks=2)
    with pytest.raises(ValueError, match="shape"):
        simulate_noisy_flocks(PAPER, np.zeros((2, 3, 3)), 1.0, dt=0.01)


# --------------------------------------------------------------------------- custom laws


def inverse_square(d, k):
    return k / (d * d)


def test_a_custom_law_gets_its_own_uncached_noisy_instance():
    from herdkit.engine import _instances
    from herdkit.engine import _noisy as N
    from herdkit.engine.noisy import kernels_of
    from herdkit.model import CustomLaw, Pursuer

    custom = Model(CustomLaw(inverse_square, (1.0,)), Pursuer())
    mod = kernels_of(custom)
    assert mod is not N and mod is kernels_of(Model(CustomLaw(inverse_square, (1.0,)), Pursuer()))
    assert mod._KERNELS is _instances.kernels_for(custom) and not mod._CACHE and N._CACHE


@pytest.mark.slow
def test_a_custom_law_runs_as_the_built_in_one():
    """Slow: the custom law's kernels compile in the process (about half a minute on 2 cores)."""
    from herdkit.model import CustomLaw, Pursuer

    custom = Model(CustomLaw(inverse_square, (1.0,)), Pursuer())
    kw = dict(disturbance=Disturbance(noise=0.05, delay=0.2), dt=0.01, seed=2, scheme="sra1")
    a = simulate_noisy_flocks(custom, random_flocks(4, 5), 3.0, **kw)
    b = simulate_noisy_flocks(PAPER, random_flocks(4, 5), 3.0, **kw)
    np.testing.assert_allclose(a.final_uv, b.final_uv, rtol=0, atol=1e-10)
