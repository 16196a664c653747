import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from herdkit import frames

finite = st.floats(-50, 50, allow_nan=False)


def test_wrap_angle_range():
    a = np.array([-np.pi, np.pi, 3 * np.pi, -3 * np.pi, 0.0, 7.0, -7.0])
    w = frames.wrap_angle(a)
    assert np.all(w > -np.pi) and np.all(w <= np.pi)
    assert w[0] == pytest.approx(np.pi) and w[1] == pytest.approx(np.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)


def test_rotating_frame_puts_pursuer_on_u_axis():
    omega, t, R = 2.0, np.linspace(0, 10, 7), 1.7
    pursuer_xy = np.stack([R * np.cos(omega * t), R * np.sin(omega * t)], -1)
    uv = frames.xy_to_uv(pursuer_xy, t, omega)
    np.testing.assert_allclose(uv[:, 0], R, rtol=1e-14)
    np.testing.assert_allclose(uv[:, 1], 0.0, atol=1e-14)
    rpsi = frames.convert(pursuer_xy, "xy", "rpsi", t, omega)
    np.testing.assert_allclose(rpsi[:, 1], 0.0, atol=1e-14)


@settings(max_examples=60, deadline=None)
@given(x=finite, y=finite, t=st.floats(0, 100), omega=st.floats(0.01, 10))
def test_round_trips_every_pair(x, y, t, omega):
    p = np.array([[x, y], [-y, x]])
    for src in frames.FRAMES:
        start = frames.convert(p, "xy", src, t, omega)
        for dst in frames.FRAMES:
            there = frames.convert(start, src, dst, t, omega)
            back = frames.convert(there, dst, src, t, omega)
            if src in ("polar", "rpsi"):
                # angles are only defined mod 2π (and not at all at r = 0)
                np.testing.assert_allclose(back[:, 0], start[:, 0], rtol=1e-12, atol=1e-12)
                ok = start[:, 0] > 1e-9
                d = frames.wrap_angle(back[ok, 1] - start[ok, 1])
                np.testing.assert_allclose(d, 0.0, atol=1e-9)
            else:
                np.testing.assert_allclose(back, start, rtol=1e-12, atol=1e-12)


def test_psi_is_phi_minus_omega_t():
    omega, t = 1.3, np.array([[0.5], [2.0]])
    xy = np.array([[[1.0, 1.0], [-2.0, 0.5]], [[0.3, -0.1], [0.0, 2.0]]])
    polar = frames.xy_to_polar(xy)
    rpsi = frames.convert(xy, "xy", "rpsi", t, omega)
    np.testing.assert_allclose(rpsi[..., 0], polar[..., 0])
    np.testing.assert_allclose(np.exp(1j * rpsi[..., 1]), np.exp(1j * (polar[..., 1] - omega * t)), atol=1e-14)


def test_frame_errors():
    with pytest.raises(ValueError, match="`dst` must be one of"):
        frames.convert(np.zeros(2), "xy", "ab")
    with pytest.raises(ValueError, match="needs the pursuer's angular velocity `omega`"):
        frames.convert(np.zeros(2), "xy", "uv", 1.0)
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 2\)"):
        frames.xy_to_polar(np.zeros(3))
