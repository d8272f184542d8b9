"""String-pot kinematics: exact lengths, eqs 2.1-2.4, and the exact inverse."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ris_twin.sensors import (
    SensorError,
    StringPotLayout,
    pose_from_string_pots,
    pose_from_string_pots_approx,
    string_pot_lengths,
)


def _random_poses(layout: StringPotLayout, k: int, seed: int, *, theta_max: float = 0.35,
                  v_max: float = 0.2, uniaxial: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    e_l, e_t = layout.axes
    u = rng.uniform(-0.2, 0.2, k)[:, None] * e_l + rng.uniform(-v_max, v_max, k)[:, None] * e_t
    theta = rng.uniform(-theta_max, theta_max, k)
    if uniaxial:
        u_g = rng.uniform(-0.15, 0.15, k)[:, None] * e_l
    else:
        u_g = rng.uniform(-0.15, 0.15, (k, 2))
    return u, theta, u_g


def test_zero_pose_gives_initial_lengths(layout: StringPotLayout) -> None:
    lengths = string_pot_lengths(layout, np.zeros((1, 2)), np.zeros(1), np.zeros((1, 2)))
    np.testing.assert_allclose(lengths[0], layout.initial_lengths, atol=1e-15)


def test_length_changes_follow_displacement_signs(layout: StringPotLayout) -> None:
    """A string pulls out (dl > 0) when its attachment moves along +e_L (pot 1) or +e_T (pots 2, 3)."""
    e_l, e_t = layout.axes
    step = 1e-3
    dl_l = string_pot_lengths(layout, [step * e_l], [0.0], [[0.0, 0.0]])[0] - layout.initial_lengths
    dl_g = string_pot_lengths(layout, [[0.0, 0.0]], [0.0], [step * e_l])[0] - layout.initial_lengths
    dl_t = string_pot_lengths(layout, [step * e_t], [0.0], [[0.0, 0.0]])[0] - layout.initial_lengths
    np.testing.assert_allclose(dl_l[0], step, atol=1e-15)
    np.testing.assert_allclose(dl_g, dl_l, atol=1e-15)  # table and platform add up for pot 1
    np.testing.assert_allclose(dl_t[1:], step, atol=1e-15)
    assert abs(dl_t[0]) < 1e-6  # second order only


@pytest.mark.parametrize("uniaxial", [True, False])
def test_exact_inverse_round_trip(layout: StringPotLayout, uniaxial: bool) -> None:
    u, theta, u_g = _random_poses(layout, 5000, seed=7, uniaxial=uniaxial)
    lengths = string_pot_lengths(layout, u, theta, u_g)
    u_hat, theta_hat = pose_from_string_pots(layout, lengths, u_g)
    assert np.max(np.abs(u_hat - u)) < 1e-9
    assert np.max(np.abs(theta_hat - theta)) < 1e-9
    np.testing.assert_allclose(string_pot_lengths(layout, u_hat, theta_hat, u_g), lengths, rtol=0, atol=1e-10)


def test_exact_inverse_oblique_layout() -> None:
    layout = StringPotLayout.from_lengths(30.0, 2.2, 1.2, (0.5, 0.6))
    u, theta, u_g = _random_poses(layout, 2000, seed=3)
    u_hat, theta_hat = pose_from_string_pots(layout, string_pot_lengths(layout, u, theta, u_g), u_g)
    assert np.max(np.abs(u_hat - u)) < 1e-9
    assert np.max(np.abs(theta_hat - theta)) < 1e-9


def test_exact_inverse_accepts_guess_and_restarts_from_previous_sample() -> None:
    layout = StringPotLayout.for_test("single", "side-to-side")
    u = np.array([[0.05, -0.12], [0.05, -0.12]])
    theta = np.array([0.2, 0.2])
    u_g = np.zeros((2, 2))
    lengths = string_pot_lengths(layout, u, theta, u_g)
    # Sample 1's guess is 1 cm off and one Newton step cannot reach 1e-10 m; the restart from
    # sample 0's solution (the same pose) can.
    guess_u = u + np.array([[0.0, 0.0], [0.01, 0.01]])
    u_hat, theta_hat = pose_from_string_pots(layout, lengths, u_g, guess=(guess_u, theta), max_iter=1)
    np.testing.assert_allclose(u_hat, u, atol=1e-12)
    np.testing.assert_allclose(theta_hat, theta, atol=1e-12)


def test_empty_input() -> None:
    layout = StringPotLayout.for_test("single", 0)
    u_hat, theta_hat = pose_from_string_pots(layout, np.zeros((0, 3)), np.zeros((0, 2)))
    assert u_hat.shape == (0, 2)
    assert theta_hat.shape == (0,)


def test_thesis_worst_case_of_eq_2_1() -> None:
    """Ch. 2.3 / Fig. 2.10(a): l0 = 2089 mm, table 130 mm toward pot 1, platform 200 mm transverse."""
    layout = StringPotLayout.for_test("ganged", "side-to-side")
    assert layout.initial_lengths[0] == pytest.approx(2.089)
    e_l, e_t = layout.axes
    u_g = -0.130 * e_l[None, :]  # toward the pot = towards its anchor = -e_L
    u = 0.200 * e_t[None, :]
    delta_l = string_pot_lengths(layout, u, [0.0], u_g) - layout.initial_lengths
    u_long, v, theta = pose_from_string_pots_approx(layout, delta_l, u_g @ e_l)
    closed_form = math.hypot(2.089 - 0.130, 0.200) - (2.089 - 0.130)
    assert u_long[0] == pytest.approx(closed_form, abs=1e-12)
    assert u_long[0] == pytest.approx(0.0102, abs=0.0003)  # the thesis' 10.2 mm (we get 10.18 mm)
    assert v[0] == pytest.approx(0.200, abs=1e-4)
    assert theta[0] == pytest.approx(0.0, abs=1e-12)


def test_approx_is_exact_for_pure_longitudinal_motion(layout: StringPotLayout) -> None:
    e_l, _ = layout.axes
    d = np.linspace(-0.2, 0.2, 41)
    d_g = np.linspace(-0.15, 0.15, 41)
    delta_l = string_pot_lengths(layout, d[:, None] * e_l, np.zeros(41), d_g[:, None] * e_l) - layout.initial_lengths
    u_long, v, theta = pose_from_string_pots_approx(layout, delta_l, d_g)
    np.testing.assert_allclose(u_long, d, atol=1e-14)
    np.testing.assert_allclose(v, 0.0, atol=1e-14)  # dv of eq 2.3 cancels the lengthening exactly
    np.testing.assert_allclose(theta, 0.0, atol=1e-14)
    assert np.max(delta_l[:, 1]) > 0.04  # the correction was not trivial


def test_dv_uses_total_longitudinal_motion() -> None:
    """Table motion alone lengthens the transverse strings: the platform displacement u = 0 would miss it."""
    layout = StringPotLayout.for_test("single", "front-to-back")
    e_l, _ = layout.axes
    delta_l = string_pot_lengths(layout, [[0.0, 0.0]], [0.0], [0.15 * e_l]) - layout.initial_lengths
    u_long, v, _ = pose_from_string_pots_approx(layout, delta_l, [0.15])
    assert u_long[0] == pytest.approx(0.0, abs=1e-14)
    assert delta_l[0, 1] == pytest.approx(math.hypot(1.372, 0.15) - 1.372, abs=1e-14)
    assert v[0] == pytest.approx(0.0, abs=1e-14)


def test_approx_error_small_for_small_rotations(layout: StringPotLayout) -> None:
    """|theta| <= 0.01 rad, |v| <= 50 mm, |u| <= 200 mm, |u_g| <= 150 mm (all four thesis layouts).

    Observed maxima over 20000 samples: u_long 1.0 mm, v 4.6 mm, theta 0.51 mrad.
    """
    u, theta, u_g = _random_poses(layout, 20000, seed=11, theta_max=0.01, v_max=0.05)
    e_l, e_t = layout.axes
    delta_l = string_pot_lengths(layout, u, theta, u_g) - layout.initial_lengths
    u_long, v, theta_a = pose_from_string_pots_approx(layout, delta_l, u_g @ e_l)
    assert np.max(np.abs(u_long - u @ e_l)) < 1.5e-3
    assert np.max(np.abs(v - u @ e_t)) < 6e-3
    assert np.max(np.abs(theta_a - theta)) < 1e-3


def test_pure_rotation_theta_sign_and_eq_2_4(layout: StringPotLayout) -> None:
    """A counterclockwise rotation pulls out pot 2 and pays in pot 3; dl2 - dl3 = s sin(theta) exactly
    in the transverse components, so eq 2.4 is accurate to second order."""
    theta = np.array([-0.05, -0.01, 0.01, 0.05])
    delta_l = string_pot_lengths(layout, np.zeros((4, 2)), theta, np.zeros((4, 2))) - layout.initial_lengths
    assert np.all(np.sign(delta_l[:, 1] - delta_l[:, 2]) == np.sign(theta))
    _, _, theta_a = pose_from_string_pots_approx(layout, delta_l, np.zeros(4))
    np.testing.assert_allclose(theta_a, theta, rtol=0.02)
    _, theta_x = pose_from_string_pots(layout, delta_l + layout.initial_lengths, np.zeros((4, 2)))
    np.testing.assert_allclose(theta_x, theta, atol=1e-12)


@pytest.mark.parametrize(("args", "match"), [
    ((np.zeros((2, 3)), np.zeros(3)), r"u_g_long.shape\[0\] = 3: must equal delta_l.shape\[0\] = 2"),
    ((np.zeros((2, 2)), np.zeros(2)), r"delta_l.shape = \(2, 2\): must be \(k, 3\)"),
    ((np.array([[0.0, 0.7, 0.0]]), np.zeros(1)), r"delta_l\[0\] = .*: \|dl2 - dl3\| must be <= separation"),
    ((np.array([[np.nan, 0.0, 0.0]]), np.zeros(1)), r"delta_l = \(1, 3\): must be finite"),
    ((np.array([["a", "b", "c"]]), np.zeros(1)), r"delta_l = .*: must be a numeric array"),
])
def test_approx_rejects(args: tuple[np.ndarray, np.ndarray], match: str) -> None:
    layout = StringPotLayout.for_test("single", 0)
    with pytest.raises(SensorError, match=match):
        pose_from_string_pots_approx(layout, *args)


def test_lengths_reject_mismatched_arrays() -> None:
    layout = StringPotLayout.for_test("single", 0)
    with pytest.raises(SensorError, match=r"theta.shape\[0\] = 1: must equal u.shape\[0\] = 2"):
        string_pot_lengths(layout, np.zeros((2, 2)), np.zeros(1), np.zeros((2, 2)))
    with pytest.raises(SensorError, match=r"u_g.shape = \(2,\): must be \(k, 2\)"):
        string_pot_lengths(layout, np.zeros((2, 2)), np.zeros(2), np.zeros(2))


def test_exact_inverse_rejects() -> None:
    layout = StringPotLayout.for_test("single", 0)
    good = layout.initial_lengths[None, :]
    zero = np.zeros((1, 2))
    with pytest.raises(SensorError, match=r"lengths\[0\] = .*: string lengths must be > 0"):
        pose_from_string_pots(layout, [[2.0, -1.0, 1.0]], zero)
    with pytest.raises(SensorError, match=r"lengths\[0\] = .*: no platform pose reproduces these string lengths"):
        pose_from_string_pots(layout, [[0.1, 0.1, 0.1]], zero)
    with pytest.raises(SensorError, match=r"tol = 0.0: must be > 0"):
        pose_from_string_pots(layout, good, zero, tol=0.0)
    with pytest.raises(SensorError, match=r"max_iter = 0: must be an integer >= 1"):
        pose_from_string_pots(layout, good, zero, max_iter=0)
    with pytest.raises(SensorError, match=r"guess\[1\].shape\[0\] = 2: must equal lengths.shape\[0\] = 1"):
        pose_from_string_pots(layout, good, zero, guess=(zero, np.zeros(2)))
