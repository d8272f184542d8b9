"""Platform accelerometers against rigid-body kinematics; the Ch. 2.3 averaging and polarity."""
from __future__ import annotations

import numpy as np
import pytest

from ris_twin.sensors import (
    CHANNELS,
    SensorError,
    SensorPolarity,
    accelerometer_positions,
    average_platform_acceleration,
    platform_accelerometers,
)
from ris_twin.sensors._frames import loading_axes, rotate

POS = accelerometer_positions("single")


def _zeros(k: int) -> tuple[np.ndarray, np.ndarray]:
    return np.zeros(k), np.zeros((k, 2))


@pytest.mark.parametrize("deg", [0.0, 90.0, 30.0])
def test_constant_rate_rotation_gives_centripetal(deg: float) -> None:
    k = 8
    z1, z2 = _zeros(k)
    omega = 1.3
    theta = np.linspace(-0.3, 0.3, k)
    ch = platform_accelerometers(z2, theta, np.full(k, omega), z1, z2, POS, deg)
    e_l, e_t = loading_axes(deg)
    for j in range(2):
        want = -omega**2 * POS[j]  # towards O, in the (rotating) sensor axes
        np.testing.assert_allclose(ch[:, 2 * j], want @ e_l, atol=1e-12)
        np.testing.assert_allclose(ch[:, 2 * j + 1], want @ e_t, atol=1e-12)
        np.testing.assert_allclose(np.hypot(ch[:, 2 * j], ch[:, 2 * j + 1]), omega**2 * np.linalg.norm(POS[j]))


def test_angular_acceleration_gives_tangential() -> None:
    z1, z2 = _zeros(1)
    ch = platform_accelerometers(z2, z1, z1, [2.0], z2, POS, "side-to-side")
    # side-to-side: e_L = X_t, e_T = Y_t; tangential accel = alpha * (-y, x)
    np.testing.assert_allclose(ch[0], [2.0 * 0.55, 2.0 * -0.375, -2.0 * 0.55, 2.0 * 0.375], atol=1e-12)


def test_translation_is_seen_in_rotated_axes() -> None:
    z1, _ = _zeros(1)
    theta = np.array([0.3])
    ag = np.array([[1.0, 0.0]])
    u_ddot = np.array([[0.0, 2.0]])
    ch = platform_accelerometers(u_ddot, theta, z1, z1, ag, POS, 0.0)
    body = rotate(-theta, ag + u_ddot)[0]
    e_l, e_t = loading_axes(0.0)
    np.testing.assert_allclose(ch[0], [body @ e_l, body @ e_t, body @ e_l, body @ e_t], atol=1e-15)


def test_against_finite_differences_of_a_rigid_motion() -> None:
    """Second time derivative of the world position of each sensor, projected on its rotating axes."""
    t = np.linspace(0.0, 2.0, 20001)
    h = t[1] - t[0]
    theta = 0.2 * np.sin(3.0 * t)
    u = np.column_stack([0.1 * np.sin(2.0 * t), 0.05 * np.cos(5.0 * t)])
    u_g = np.column_stack([0.03 * np.sin(7.0 * t), 0.08 * np.sin(4.0 * t)])
    th_d, th_dd = 0.6 * np.cos(3.0 * t), -1.8 * np.sin(3.0 * t)
    u_dd = np.column_stack([-0.4 * np.sin(2.0 * t), -1.25 * np.cos(5.0 * t)])
    ag = np.column_stack([-1.47 * np.sin(7.0 * t), -1.28 * np.sin(4.0 * t)])
    ch = platform_accelerometers(u_dd, theta, th_d, th_dd, ag, POS, 90.0)
    e_l, e_t = loading_axes(90.0)
    for j in range(2):
        x = u_g + u + rotate(theta, POS[j])
        a = (x[2:] - 2 * x[1:-1] + x[:-2]) / h**2
        axis_l = rotate(theta[1:-1], e_l)
        axis_t = rotate(theta[1:-1], e_t)
        np.testing.assert_allclose(ch[1:-1, 2 * j], np.sum(a * axis_l, axis=1), atol=1e-5)
        np.testing.assert_allclose(ch[1:-1, 2 * j + 1], np.sum(a * axis_t, axis=1), atol=1e-5)


def test_average_of_opposite_corners_cancels_rotation() -> None:
    rng = np.random.default_rng(5)
    k = 100
    theta, th_d, th_dd = rng.normal(0, 0.2, k), rng.normal(0, 2, k), rng.normal(0, 20, k)
    u_dd, ag = rng.normal(0, 3, (k, 2)), rng.normal(0, 5, (k, 2))
    for config in ("single", "ganged"):
        pos = accelerometer_positions(config)
        ch = platform_accelerometers(u_dd, theta, th_d, th_dd, ag, pos, 0.0)
        a_long, a_trans = average_platform_acceleration(ch)
        body = rotate(-theta, ag + u_dd)
        e_l, e_t = loading_axes(0.0)
        np.testing.assert_allclose(a_long, body @ e_l, atol=1e-12)
        np.testing.assert_allclose(a_trans, body @ e_t, atol=1e-12)


def test_reversed_channel_as_in_thesis() -> None:
    """Ch. 2.3 averages a_long = (a_9 - a_12)/2: one longitudinal sensor was mounted reversed."""
    reversed_2l = SensorPolarity((1, 1, -1, 1))
    z1, _ = _zeros(3)
    ag = np.array([[0.0, 1.0], [0.0, -2.0], [0.0, 0.5]])
    plain = platform_accelerometers(ag * 0, z1, z1, z1, ag, POS, 0.0)
    ch = platform_accelerometers(ag * 0, z1, z1, z1, ag, POS, 0.0, reversed_2l)
    np.testing.assert_allclose(ch, plain * [1, 1, -1, 1])
    a_long, _ = average_platform_acceleration(ch, reversed_2l)
    np.testing.assert_allclose(a_long, 0.5 * (ch[:, 0] - ch[:, 2]))
    np.testing.assert_allclose(a_long, ag[:, 1])
    wrong, _ = average_platform_acceleration(ch)  # forgetting the polarity cancels the signal
    np.testing.assert_allclose(wrong, 0.0, atol=1e-15)


def test_positions_and_channels() -> None:
    assert CHANNELS == ("accel_1_long", "accel_1_trans", "accel_2_long", "accel_2_trans")
    np.testing.assert_allclose(accelerometer_positions("ganged"), [[-0.75, -0.55], [0.75, 0.55]])
    with pytest.raises(SensorError, match=r"config = 'quad': must be one of"):
        accelerometer_positions("quad")


@pytest.mark.parametrize("value", [(1, 1, 0, 1), (1, 1, 1), "abcd"])
def test_polarity_rejects(value: object) -> None:
    with pytest.raises(SensorError, match=r"SensorPolarity.accel = .*: must be four signs"):
        SensorPolarity(value)  # type: ignore[arg-type]


def test_accelerometers_reject() -> None:
    z1, z2 = _zeros(2)
    with pytest.raises(SensorError, match=r"positions.shape = \(3, 2\): must be \(2, 2\)"):
        platform_accelerometers(z2, z1, z1, z1, z2, np.zeros((3, 2)), 0.0)
    with pytest.raises(SensorError, match=r"theta_ddot.shape\[0\] = 1: must equal u_ddot.shape\[0\] = 2"):
        platform_accelerometers(z2, z1, z1, np.zeros(1), z2, POS, 0.0)
    with pytest.raises(SensorError, match=r"direction_deg = 'diagonal': must be one of"):
        platform_accelerometers(z2, z1, z1, z1, z2, POS, "diagonal")
    with pytest.raises(SensorError, match=r"channels.shape = \(2, 3\): must be \(k, 4\)"):
        average_platform_acceleration(np.zeros((2, 3)))
