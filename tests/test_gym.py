"""herdkit.gym: the Gymnasium environment herdkit/Herding-v0, its batched form and the spiral-law baseline.

Reference values: the evaders' motion is checked against SciPy's DOP853 integration of the
paper's evader law typed out here (eq. (1): speed k/d^2 directly away from the pursuer), with
the pursuer moving linearly at the commanded velocity; the spiral law is the paper's eq. (3),
x_p = R e^{k1 (r0 - kappa)} (cos wt, sin wt), typed out; the paper's worked example is
k = 1, omega = 2, R = 2, k1 = 1.
"""

from __future__ import annotations

import math
import subprocess
import sys
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from scipy.integrate import solve_ivp

import herdkit.gym as hg
from herdkit.model import CustomLaw, InversePower, Model, Pursuer, Repulsion

ID = "herdkit/Herding-v0"


def run_episode(env, policy, seed):
    obs, info = env.reset(seed=seed)
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        steps += 1
        if terminated or truncated:
            return info, total, steps, terminated, truncated


def paper_law_rhs(t, z, p0, a, k):
    """Paper eq. (1): each evader moves directly away from the pursuer at speed k / d^2; the pursuer is at p0 + t a."""
    x = z.reshape(-1, 2)
    d = x - (p0 + t * a)
    dist = np.sqrt(np.sum(d * d, axis=1))
    return ((k / dist**2)[:, None] * (d / dist[:, None])).ravel()


# ------------------------------------------------------------------ registration and the Gymnasium contract


def test_import_registers_the_single_and_vector_forms():
    env = gymnasium.make(ID)
    assert isinstance(env.unwrapped, hg.HerdingEnv)
    assert isinstance(gymnasium.make("herdkit.gym:" + ID).unwrapped, hg.HerdingEnv)
    vec = gymnasium.make_vec(ID, num_envs=3, vectorization_mode="vector_entry_point", n_evaders=4)
    assert isinstance(vec, hg.HerdingVectorEnv) and vec.observation_space.shape == (3, 12)
    sync = gymnasium.make_vec(ID, num_envs=2, vectorization_mode="sync", n_evaders=4)
    assert sync.single_observation_space.shape == (12,)


def test_check_env_passes():
    with warnings.catch_warnings():
        # check_env's advice (a normalised action box; finite observation bounds) is a recommendation, not a failure
        warnings.simplefilter("ignore", UserWarning)
        check_env(gymnasium.make(ID, n_evaders=3).unwrapped, skip_render_check=True)


def test_spaces_and_the_observation_layout():
    env = hg.HerdingEnv(n_evaders=3)
    assert env.observation_space.shape == (2 * 3 + 4,)
    # default bound 2 omega R = 8 for the paper's example (omega = 2, R = 2)
    assert env.action_space.shape == (2,) and np.all(env.action_space.high == 8.0)
    assert np.all(hg.HerdingEnv(Model(pursuer=Pursuer(speed_limit=5.0))).action_space.high == 5.0)
    flock = np.array([[0.1, 0.2], [-0.3, 0.4], [0.5, -0.6]])
    obs, info = env.reset(seed=0, options={"evaders": flock})
    # evaders relative to the target (the origin), the pursuer at (R, 0) = (2, 0), its velocity 0
    np.testing.assert_array_equal(obs, [0.1, 0.2, -0.3, 0.4, 0.5, -0.6, 2.0, 0.0, 0.0, 0.0])
    assert info["kappa"] == pytest.approx(math.hypot(0.5, 0.6), rel=1e-15)
    a = np.array([1.5, -2.5])
    obs, *_ = env.step(a)
    # the pursuer moved exactly dt a (dt = 0.05) and reports the velocity it moved at
    np.testing.assert_allclose(obs[6:8], [2.0 + 0.05 * 1.5, -0.05 * 2.5], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(obs[8:], a)


def test_seeds_give_the_same_episodes_and_flocks_are_uniform_in_the_spawn_disc():
    def trajectory(seed):
        env = hg.HerdingEnv(n_evaders=5)
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(1)
        out = [obs]
        for _ in range(20):
            out.append(env.step(rng.uniform(-8, 8, 2))[0])
        return np.array(out)

    np.testing.assert_array_equal(trajectory(7), trajectory(7))
    assert not np.array_equal(trajectory(7)[0], trajectory(8)[0])
    env = hg.HerdingEnv(n_evaders=2000, spawn_radius=0.8)
    obs, _ = env.reset(seed=3)
    r2 = np.sum(obs[:4000].reshape(-1, 2) ** 2, axis=1)
    assert r2.max() <= 0.8**2
    # uniform in the disc: r^2 / 0.64 is uniform on [0, 1], mean 1/2 (standard error 0.0065 for 2000 evaders)
    assert abs(np.mean(r2) / 0.64 - 0.5) < 0.03


# ------------------------------------------------------------------ the physics of a step


@pytest.mark.parametrize("k", [1.0, 0.3])
def test_steps_follow_the_papers_law_with_the_pursuer_moving_linearly(k):
    env = hg.HerdingEnv(Model(evader=InversePower(k=k, p=2.0)), n_evaders=6)
    obs, _ = env.reset(seed=11)
    rng = np.random.default_rng(2)
    worst = 0.0
    for _ in range(30):
        x, p = obs[:12].copy(), obs[12:14].copy()
        a = rng.uniform(-8.0, 8.0, 2)
        ref = solve_ivp(paper_law_rhs, (0.0, 0.05), x, args=(p, a, k), method="DOP853", rtol=1e-13, atol=1e-14)
        obs, *_ = env.step(a)
        worst = max(worst, np.max(np.abs(obs[:12] - ref.y[:, -1])))
    # RK4 with the displacement bound: measured 4e-8 per step for k = 1 (error ~ h^4)
    assert worst < 2e-7


def test_steps_with_repulsion_follow_the_typed_out_repulsion():
    k_e, q, c = 0.02, 2.0, 0.4
    model = Model(repulsion=Repulsion(k_e=k_e, q=q, cutoff=c))

    def rhs(t, z, p0, a):
        # eq. (1) plus the shifted repulsion of herdkit.model.Repulsion: k_e (d^-q - c^-q) (x_i - x_j)/d for d < c
        v = paper_law_rhs(t, z, p0, a, 1.0).reshape(-1, 2)
        x = z.reshape(-1, 2)
        for i in range(len(x)):
            for j in range(len(x)):
                d = np.linalg.norm(x[i] - x[j])
                if i != j and d < c:
                    v[i] += k_e * (d**-q - c**-q) * (x[i] - x[j]) / d
        return v.ravel()

    env = hg.HerdingEnv(model, n_evaders=8, spawn_radius=0.5)
    obs, _ = env.reset(seed=4)
    rng = np.random.default_rng(9)
    worst = 0.0
    for _ in range(15):
        x, p = obs[:16].copy(), obs[16:18].copy()
        a = rng.uniform(-4.0, 4.0, 2)
        ref = solve_ivp(rhs, (0.0, 0.05), x, args=(p, a), method="DOP853", rtol=1e-12, atol=1e-14)
        obs, *_ = env.step(a)
        worst = max(worst, np.max(np.abs(obs[:16] - ref.y[:, -1])))
    assert worst < 2e-7


def test_a_custom_law_runs_through_its_own_compiled_kernels():
    def inverse_square(d, k):
        return k / (d * d)

    custom = hg.HerdingEnv(Model(evader=CustomLaw(inverse_square, (1.0,))), n_evaders=4)
    builtin = hg.HerdingEnv(n_evaders=4)
    a, _ = custom.reset(seed=5)
    b, _ = builtin.reset(seed=5)
    for action in ([3.0, -1.0], [-8.0, 8.0], [0.0, 2.0]):
        a = custom.step(np.array(action))[0]
        b = builtin.step(np.array(action))[0]
    # the same law k/d^2 written two ways: equal up to rounding
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-13)


# ------------------------------------------------------------------ reward, termination, truncation


@pytest.mark.parametrize("reward, measure", [("farthest", np.max), ("mean", np.mean)])
def test_the_reward_is_the_decrease_of_the_flocks_distance_to_the_target(reward, measure):
    env = hg.HerdingEnv(n_evaders=5, reward=reward)
    policy = hg.SpiralPolicy(env)
    obs, _ = env.reset(seed=2)
    start = measure(np.hypot(obs[0:10:2], obs[1:10:2]))
    total = 0.0
    for _ in range(40):
        before = measure(np.hypot(obs[0:10:2], obs[1:10:2]))
        obs, r, *_ = env.step(policy(obs))
        after = measure(np.hypot(obs[0:10:2], obs[1:10:2]))
        assert r == pytest.approx(before - after, abs=1e-14)
        total += r
    # the rewards telescope: D(0) - D(end)
    assert total == pytest.approx(start - measure(np.hypot(obs[0:10:2], obs[1:10:2])), abs=1e-12)


def test_a_collision_terminates_with_the_penalty_where_it_happened():
    env = hg.HerdingEnv(n_evaders=2, collision_distance=0.5, collision_penalty=3.0)
    flock = np.array([[1.3, 0.0], [-0.5, 0.0]])
    obs, _ = env.reset(options={"evaders": flock})
    # head-on at 8: d' = -8 + 1/d^2 drives d from 0.7 towards 1/sqrt(8) = 0.354, through delta = 0.5
    for _ in range(20):
        before = np.max(np.hypot(obs[0:4:2], obs[1:4:2]))
        obs, r, terminated, truncated, info = env.step(np.array([-8.0, 0.0]))
        if terminated or truncated:
            break
    assert info["outcome"] == "collided" and terminated and not truncated
    after = np.max(np.hypot(obs[0:4:2], obs[1:4:2]))
    assert r == pytest.approx(before - after - 3.0, abs=1e-14)
    # the step stopped where the evader came within delta; the pursuer is where it was then (t = time elapsed)
    assert np.hypot(obs[0] - obs[4], obs[1] - obs[5]) < 0.5
    np.testing.assert_allclose(obs[4], 2.0 - 8.0 * info["time"], rtol=0, atol=1e-14)
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(np.zeros(2))


def test_a_herded_flock_terminates():
    env = hg.HerdingEnv(n_evaders=3)
    flock = np.array([[0.2, 0.0], [0.0, -0.3], [-0.1, 0.1]])  # all within tolerance = spawn_radius / 2 = 0.5
    env.reset(options={"evaders": flock})
    obs, r, terminated, truncated, info = env.step(np.zeros(2))
    assert info["outcome"] == "herded" and terminated and not truncated


def test_escapes_and_time_limits_truncate():
    env = hg.HerdingEnv(n_evaders=2, escape_radius=2.5, max_steps=500)
    env.reset(options={"evaders": [[-2.45, 0.0], [0.0, 0.5]]})
    while True:
        _, _, terminated, truncated, info = env.step(np.zeros(2))
        if terminated or truncated:
            break
    assert info["outcome"] == "escaped" and truncated and not terminated
    env.reset(options={"evaders": [[-0.5, 0.0], [0.0, 0.5]]})
    outcomes = [env.step(np.array([8.0, 0.0]))[4]["outcome"] for _ in range(2)]
    assert outcomes == ["running", "out_of_bounds"]  # the pursuer: 2 + 2 * 0.05 * 8 = 2.8 >= 2.5
    env = hg.HerdingEnv(n_evaders=2, max_steps=3)
    env.reset(seed=0)
    flags = [env.step(np.zeros(2))[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]


def test_an_integration_that_cannot_be_carried_out_truncates_instead_of_hanging():
    # k = 1e8: speeds of about 1e8 at unit distance would need millions of RK4 pieces in one action
    env = hg.HerdingEnv(Model(evader=InversePower(k=1e8)), n_evaders=2)
    env.reset(seed=0)
    _, _, terminated, truncated, info = env.step(np.zeros(2))
    assert info["outcome"] == "failed" and truncated and not terminated


# ------------------------------------------------------------------ the baseline


def test_the_spiral_law_herds_the_papers_example_and_standing_still_does_not():
    env = gymnasium.make(ID)
    spiral, zero = hg.SpiralPolicy(env), hg.ZeroPolicy(env)
    for seed in range(10):
        info, total, steps, terminated, _ = run_episode(env, spiral, seed)
        assert info["outcome"] == "herded" and terminated, seed
        assert total == pytest.approx(info["kappa"] - info["farthest"], abs=1e-12)
    for seed in range(3):
        info, *_ = run_episode(env, zero, seed)
        assert info["outcome"] == "time_limit", seed


@pytest.mark.parametrize("feedback", ["farthest", "initial-farthest"])
def test_the_baseline_puts_the_pursuer_on_the_papers_spiral_at_every_step(feedback):
    env = hg.HerdingEnv(n_evaders=4)
    policy = hg.spiral_policy(env, feedback=feedback)
    obs, info = env.reset(seed=1)
    kappa = info["kappa"]
    leader = int(np.argmax(np.hypot(obs[0:8:2], obs[1:8:2])))
    for step in range(1, 30):
        radii = np.hypot(obs[0:8:2], obs[1:8:2])
        r0 = radii.max() if feedback == "farthest" else radii[leader]  # the farthest now, or the paper's evader 0
        obs, *_ = env.step(policy(obs))
        # paper eq. (3) with R = 2, k1 = 1, omega = 2 at t = step dt, r0 sampled at the step's start
        rp = 2.0 * math.exp(1.0 * (r0 - kappa))
        np.testing.assert_allclose(obs[8:10], [rp * math.cos(2.0 * step * 0.05), rp * math.sin(2.0 * step * 0.05)],
                                   rtol=0, atol=1e-12)


def test_the_baseline_scales_a_velocity_beyond_the_bound_keeping_its_direction():
    env = hg.HerdingEnv(n_evaders=3, max_speed=1.0)
    obs, _ = env.reset(seed=0)
    a = hg.SpiralPolicy(env)(obs)
    # at the reset r0 = kappa, so eq. (3) aims at 2 (cos 0.1, sin 0.1) from (2, 0) one step (0.05) ahead
    wanted = (2.0 * np.array([math.cos(0.1), math.sin(0.1)]) - [2.0, 0.0]) / 0.05
    np.testing.assert_allclose(a, wanted / np.max(np.abs(wanted)), rtol=1e-13)


def test_the_baseline_heads_out_along_the_laws_ray_where_its_radius_overflows():
    env = hg.HerdingEnv(n_evaders=2, escape_radius=1e4)
    obs, _ = env.reset(seed=0)
    obs[0] = 800.0  # r0 - kappa > 709: R e^{k1 (r0 - kappa)} overflows to inf (it returned [nan, nan] before)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        a = hg.SpiralPolicy(env)(obs)
    # the law's point lies out along the ray at omega (t + dt) = 0.1: full speed 8 in the direction (cos 0.1, sin 0.1)
    np.testing.assert_allclose(a, [8.0, 8.0 * math.tan(0.1)], rtol=1e-13)


# ------------------------------------------------------------------ the vector form


def test_the_native_vector_env_equals_gymnasiums_sync_vector_env():
    kw = dict(n_evaders=4, max_steps=60)
    native = gymnasium.make_vec(ID, num_envs=5, vectorization_mode="vector_entry_point", **kw)
    sync = gymnasium.make_vec(ID, num_envs=5, vectorization_mode="sync", **kw)
    o1, _ = native.reset(seed=3)
    o2, _ = sync.reset(seed=3)
    np.testing.assert_array_equal(o1, o2)
    p1, p2 = hg.SpiralPolicy(native), hg.SpiralPolicy(sync)
    rng = np.random.default_rng(0)
    ends = 0
    for step in range(200):
        a1 = p1(o1) if step % 3 else rng.uniform(-8.0, 8.0, (5, 2))
        a2 = p2(o2) if step % 3 else a1
        o1, r1, te1, tr1, i1 = native.step(a1)
        o2, r2, te2, tr2, i2 = sync.step(a2)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(te1, te2)
        np.testing.assert_array_equal(tr1, tr2)
        assert list(i1["outcome"]) == list(i2["outcome"])
        ends += int(np.sum(te1 | tr1))
    assert ends >= 10  # autoresets were exercised


def test_gymnasiums_async_vector_env_runs_the_same_episodes():
    kw = dict(n_evaders=3, max_steps=40)
    native = gymnasium.make_vec(ID, num_envs=2, vectorization_mode="vector_entry_point", **kw)
    asynchronous = gymnasium.make_vec(ID, num_envs=2, vectorization_mode="async", **kw)
    try:
        p1, p2 = hg.SpiralPolicy(native), hg.SpiralPolicy(asynchronous)  # the policy reads kappa and time across processes
        o1, _ = native.reset(seed=5)
        o2, _ = asynchronous.reset(seed=5)
        for _ in range(100):
            o1, r1, *_ = native.step(p1(o1))
            o2, r2, *_ = asynchronous.step(p2(o2))
            np.testing.assert_array_equal(o1, o2)
            np.testing.assert_array_equal(r1, r2)
    finally:
        asynchronous.close()


def test_vector_reset_takes_seed_lists_and_flocks():
    vec = hg.HerdingVectorEnv(3, n_evaders=2)
    single = hg.HerdingEnv(n_evaders=2)
    obs, _ = vec.reset(seed=[9, 4, 1])
    np.testing.assert_array_equal(obs[1], single.reset(seed=4)[0])
    flocks = np.array([[[0.1, 0.0], [0.0, 0.2]], [[0.3, 0.0], [0.0, 0.4]], [[0.5, 0.0], [0.0, 0.6]]])
    obs, info = vec.reset(options={"evaders": flocks})
    np.testing.assert_array_equal(obs[:, :4], flocks.reshape(3, 4))
    np.testing.assert_allclose(info["kappa"], [0.2, 0.4, 0.6], rtol=1e-15)


# ------------------------------------------------------------------ bad input: one sentence


def one_sentence(exc):
    text = str(exc.value)
    assert "\n" not in text and text.endswith(".") and text.count(". ") == 0, text
    return text


@pytest.mark.parametrize("kwargs, error, name", [
    ({"n_evaders": 0}, ValueError, "`n_evaders`"),
    ({"n_evaders": 2.5}, TypeError, "`n_evaders`"),
    ({"n_evaders": 10**9}, ValueError, "`n_evaders`"),
    ({"dt": 0.0}, ValueError, "`dt`"),
    ({"dt": math.inf}, ValueError, "`dt`"),
    ({"dt": 1e300}, ValueError, "`dt`"),
    ({"max_steps": 0}, ValueError, "`max_steps`"),
    ({"max_steps": 10**15}, ValueError, "`max_steps`"),
    ({"max_speed": -1.0}, ValueError, "`max_speed`"),
    ({"max_speed": 1e300}, ValueError, "`max_speed`"),
    # squared speeds and distances beyond 1e300 overflow (accepted before: with R = 1e160 every step ended "failed",
    # so did an action beyond 1.3e154; a larger escape radius let an evader reach distances whose squares overflow)
    ({"max_speed": 1e300, "dt": 1e-300}, ValueError, "`max_speed`"),
    ({"escape_radius": 1e200}, ValueError, "`escape_radius`"),
    ({"model": Model(pursuer=Pursuer(R=1e160))}, ValueError, "`escape_radius`"),
    ({"spawn_radius": 2.0}, ValueError, "`spawn_radius`"),
    ({"tolerance": 1.0}, ValueError, "`tolerance`"),
    ({"collision_distance": 1.5}, ValueError, "`collision_distance`"),
    # the default delta = 1e-3 R = 0.002 exceeds R - spawn_radius = 1e-4: a random flock could start collided
    ({"spawn_radius": 1.9999}, ValueError, "`spawn_radius`"),
    ({"collision_penalty": -1.0}, ValueError, "`collision_penalty`"),
    ({"escape_radius": 1.5}, ValueError, "`escape_radius`"),
    ({"reward": "sum"}, ValueError, "`reward`"),
    ({"substeps": 0}, ValueError, "`substeps`"),
    ({"model": "paper"}, TypeError, "`model`"),
    ({"model": Model(repulsion=Repulsion(k_e=0.01)), "n_evaders": 5000}, ValueError, "`n_evaders`"),
    ({"render_mode": "human"}, ValueError, "`render_mode`"),
])
@pytest.mark.filterwarnings("ignore:.*render_mode:UserWarning")
def test_invalid_environment_options_are_refused_in_one_sentence(kwargs, error, name):
    with pytest.raises(error) as exc:
        hg.HerdingEnv(**kwargs)
    assert name in one_sentence(exc)
    sentence = str(exc.value)
    # through Gymnasium's factories: the same error (make appends its own note to a TypeError)
    with pytest.raises(error) as exc:
        gymnasium.make(ID, **kwargs)
    assert str(exc.value).startswith(sentence)
    with pytest.raises(error) as exc:
        gymnasium.make_vec(ID, num_envs=2, vectorization_mode="vector_entry_point", **kwargs)
    assert str(exc.value) == sentence


@pytest.mark.parametrize("options, error, fragment", [
    ({"evaders": np.zeros((5, 2)) + 0.1}, ValueError, "holds 5 evaders but the environment has `n_evaders` = 10"),
    ({"evaders": np.full((10, 2), np.nan)}, ValueError, "finite"),
    ({"evaders": np.array([[2.0, 0.0]] * 10)}, ValueError, "`collision_distance`"),
    ({"evaders": np.array([[25.0, 0.0]] * 10)}, ValueError, "`escape_radius`"),
    ({"flock": np.zeros((10, 2))}, ValueError, "unknown reset option 'flock'"),
    ("evaders", TypeError, "`options`"),
])
def test_reset_options_that_do_not_fit_are_refused(options, error, fragment):
    env = gymnasium.make(ID)
    with pytest.raises(error) as exc:
        env.reset(options=options)
    assert fragment in one_sentence(exc)


def test_actions_and_observations_that_do_not_fit_are_refused():
    env = gymnasium.make(ID, n_evaders=3)
    obs, _ = env.reset(seed=0)
    for action, fragment in (([1.0, 2.0, 3.0], "shape (2,)"), ([9.0, 0.0], "outside the action space"),
                             ([np.nan, 0.0], "must be finite"), ([0.0, -np.inf], "must be finite")):
        with pytest.raises(ValueError) as exc:
            env.step(np.array(action))
        assert fragment in one_sentence(exc)
    policy = hg.SpiralPolicy(env)
    with pytest.raises(ValueError) as exc:
        policy(np.zeros(12))  # an observation of a flock of 4
    assert "10 = 2 n + 4 entries for this flock of n = 3" in one_sentence(exc)
    with pytest.raises(ValueError) as exc:
        hg.SpiralPolicy(env, feedback="nearest")
    assert "`feedback`" in one_sentence(exc)
    with pytest.raises(TypeError) as exc:
        hg.SpiralPolicy(gymnasium.make("CartPole-v1"))
    assert "`env`" in one_sentence(exc)
    vec = hg.HerdingVectorEnv(2, n_evaders=3)
    vec.reset(seed=0)
    with pytest.raises(ValueError) as exc:
        vec.step(np.zeros((3, 2)))
    assert "`actions`" in one_sentence(exc)
    with pytest.raises(ValueError) as exc:  # ClipAction leaves a NaN a NaN: not "outside the action space"
        vec.step(np.array([[0.0, 0.0], [np.nan, 1.0]]))
    assert "`actions[1]`" in one_sentence(exc) and "must be finite" in str(exc.value)
    for flocks in ([[["a", "b"]] * 3] * 2, [[[0.1, 0.1]] * 3, [[0.2]] * 3]):  # not numbers; ragged
        with pytest.raises(TypeError) as exc:
            vec.reset(options={"evaders": flocks})
        assert "`evaders`" in one_sentence(exc)
    with pytest.raises(ValueError) as exc:
        hg.HerdingVectorEnv(0)
    assert "`num_envs`" in one_sentence(exc)


def test_without_gymnasium_the_import_says_how_to_install_it():
    code = ("import sys; sys.modules['gymnasium'] = None\n"
            "try:\n    import herdkit.gym\nexcept ModuleNotFoundError as exc:\n    print(exc)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == (
        'herdkit.gym needs Gymnasium; install it with pip install "herdkit[gym]" (or pip install gymnasium).')
