"""GroundMotion: validation, scaling, resampling, duration, interpolation, integration."""
from __future__ import annotations

import numpy as np
import pytest

from ris_twin.motion import G, GroundMotion, MotionError


def ramp(n: int = 11, dt: float = 0.1) -> GroundMotion:
    return GroundMotion(np.arange(n, dtype=float), dt, "ramp", "test")


def test_basic_properties() -> None:
    m = GroundMotion(np.array([0.0, -2.0 * G, 1.0]), 0.5, "x", "test", t0=1.0)
    np.testing.assert_allclose(m.t, [1.0, 1.5, 2.0])
    assert m.duration == 1.0
    assert m.pga == pytest.approx(2 * G)
    assert m.pga_g == pytest.approx(2.0)
    assert not m.ag.flags.writeable


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"ag": np.zeros(5), "dt": 0.0}, r"GroundMotion\.dt = 0\.0.*> 0"),
    ({"ag": np.zeros(5), "dt": -1.0}, r"GroundMotion\.dt"),
    ({"ag": np.zeros((2, 3)), "dt": 0.1}, r"GroundMotion\.ag = \(2, 3\).*1-D"),
    ({"ag": np.zeros(1), "dt": 0.1}, r"GroundMotion\.ag = 1.*n >= 2"),
    ({"ag": np.array([0.0, np.nan, 1.0]), "dt": 0.1}, r"GroundMotion\.ag\[1\].*finite"),
])
def test_validation(kwargs: dict, match: str) -> None:
    with pytest.raises(MotionError, match=match):
        GroundMotion(name="bad", source="test", **kwargs)


def test_scaled() -> None:
    m = ramp()
    np.testing.assert_allclose(m.scaled(50).ag, 0.5 * m.ag)
    assert m.scaled(125).pga == pytest.approx(1.25 * m.pga)
    with pytest.raises(MotionError, match=r"scale\.percent = -5.*>= 0"):
        m.scaled(-5)


def test_accel_at_linear_exact_and_zero_outside() -> None:
    m = GroundMotion(np.array([1.0, 3.0, -1.0]), 0.5, "x", "test", t0=2.0)
    np.testing.assert_array_equal(m.accel_at(m.t), m.ag)  # exact at samples
    np.testing.assert_allclose(m.accel_at(np.array([2.25, 2.75])), [2.0, 1.0])  # linear
    np.testing.assert_array_equal(m.accel_at(np.array([1.9, 3.0001, 10.0])), 0.0)  # outside


def test_on_grid() -> None:
    m = ramp()  # ag = 10 t, t in [0, 1]
    grid = m.on_grid(0.05, 1.5)
    assert grid.size == 31
    np.testing.assert_allclose(grid[:21], 10 * np.arange(21) * 0.05, atol=1e-12)
    np.testing.assert_array_equal(grid[21:], 0.0)
    with pytest.raises(MotionError, match=r"on_grid\.dt"):
        m.on_grid(0.0, 1.0)


def test_resampled() -> None:
    m = ramp()
    r = m.resampled(0.025)
    assert r.dt == 0.025
    assert r.n == 41
    np.testing.assert_allclose(r.ag, 10 * r.t, atol=1e-12)  # a linear record stays linear
    with pytest.raises(MotionError, match=r"resample\.dt"):
        m.resampled(-0.1)


def test_with_duration_truncates_and_pads() -> None:
    m = ramp()
    short = m.with_duration(0.5)
    np.testing.assert_array_equal(short.ag, m.ag[:6])
    long = m.with_duration(2.0)
    assert long.n == 21
    np.testing.assert_array_equal(long.ag[:11], m.ag)
    np.testing.assert_array_equal(long.ag[11:], 0.0)
    with pytest.raises(MotionError, match=r"with_duration\.seconds"):
        m.with_duration(0.01)


def test_integration_of_constant_acceleration() -> None:
    m = GroundMotion(np.full(101, 2.0), 0.01, "c", "test")
    np.testing.assert_allclose(m.velocity(), 2.0 * m.t, atol=1e-12)
    np.testing.assert_allclose(m.displacement(), m.t**2, atol=1e-12)


def test_last_significant_time() -> None:
    ag = np.zeros(100)
    ag[10] = 1.0
    ag[60] = 0.02
    ag[80] = 0.005
    m = GroundMotion(ag, 0.1, "x", "test")
    assert m.last_significant_time() == pytest.approx(6.0)
    assert m.last_significant_time(0.5) == pytest.approx(1.0)
    with pytest.raises(MotionError, match=r"fraction = 0.*\(0, 1\]"):
        m.last_significant_time(0.0)
