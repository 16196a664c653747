import math

import numpy as np
import pytest

import herdkit as hk


def test_valid_params_are_frozen_floats():
    p = hk.HerdingParams(k=1, omega=2, R=2, k1=1)
    assert p == hk.HerdingParams(1.0, 2.0, 2.0, 1.0)
    assert isinstance(p.k, float) and not p.is_circle_law
    assert hk.HerdingParams(1, 2, 2, 0.0).is_circle_law
    with pytest.raises(Exception):
        p.k = 3.0  # type: ignore[misc]
    assert hk.HerdingParams.from_dict(p.to_dict()) == p


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(k=0.0, omega=1, R=1), "`k` must be positive, got 0.0."),
        (dict(k=1, omega=-1, R=1), "`omega` must be positive, got -1.0."),
        (dict(k=1, omega=1, R=0), "`R` must be positive, got 0.0."),
        (dict(k=1, omega=1, R=1, k1=-0.5), "`k1` must be zero (circle law) or positive (spiral law), got -0.5."),
        (dict(k=math.nan, omega=1, R=1), "`k` must be finite, got nan."),
        (dict(k=1, omega=math.inf, R=1), "`omega` must be finite, got inf."),
    ],
)
def test_bad_params_named_in_message(kwargs, message):
    with pytest.raises(ValueError) as exc:
        hk.HerdingParams(**kwargs)
    assert str(exc.value) == message


def test_non_numbers_are_type_errors():
    with pytest.raises(TypeError, match="`R` must be a real number, got str."):
        hk.HerdingParams(k=1, omega=1, R="2", k1=0.0)
    with pytest.raises(TypeError, match="`k` must be a real number, got bool."):
        hk.HerdingParams(k=True, omega=1, R=2, k1=0.0)
    with pytest.raises(ValueError, match="unknown parameter names"):
        hk.HerdingParams.from_dict({"k": 1, "omega": 1, "R": 1, "kappa": 1})


def test_kappa_and_leader_ties_go_to_lowest_index():
    flock = [[0.3, 0.4], [0.0, -0.5], [0.1, 0.1], [-0.5, 0.0]]
    assert hk.kappa_of(flock) == pytest.approx(0.5)
    assert hk.leader_of(flock) == 0  # 0, 1 and 3 all have radius 0.5
    assert hk.leader_of([[0.1, 0.0], [0.0, 0.9]]) == 1


def test_flock_validation():
    assert hk.as_flock([1.0, 2.0]).shape == (1, 2)
    with pytest.raises(ValueError, match="is empty"):
        hk.as_flock(np.zeros((0, 2)))
    with pytest.raises(ValueError, match=r"must have shape \(n, 2\)"):
        hk.as_flock(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="evader 1 is"):
        hk.as_flock([[0.0, 0.0], [np.nan, 1.0]])
