"""LVDT, sensor noise and synthetic streams; the measured pose from them."""
from __future__ import annotations

import numpy as np
import pytest

from ris_twin.sensors import (
    SensorError,
    SensorNoise,
    SensorStreams,
    StringPotLayout,
    accelerometer_positions,
    lvdt,
    measured_pose,
    string_pot_lengths,
    synthetic_streams,
)


def _trajectory(layout: StringPotLayout, k: int = 2000) -> dict[str, np.ndarray]:
    e_l, e_t = layout.axes
    t = np.arange(k) / 4096.0 * 50
    w = 2 * np.pi * 0.7
    d = 0.1 * np.sin(w * t)
    return {
        "t": t,
        "u": (0.08 * np.sin(1.3 * w * t))[:, None] * e_l + (0.03 * np.sin(w * t))[:, None] * e_t,
        "theta": 0.05 * np.sin(w * t),
        "theta_dot": 0.05 * w * np.cos(w * t),
        "u_ddot": (-0.08 * (1.3 * w)**2 * np.sin(1.3 * w * t))[:, None] * e_l
        + (-0.03 * w**2 * np.sin(w * t))[:, None] * e_t,
        "theta_ddot": -0.05 * w**2 * np.sin(w * t),
        "u_g": d[:, None] * e_l,
        "ag": (-0.1 * w**2 * np.sin(w * t))[:, None] * e_l,
    }


def _streams(layout: StringPotLayout, noise: SensorNoise | None = None) -> tuple[SensorStreams, dict[str, np.ndarray]]:
    traj = _trajectory(layout)
    return synthetic_streams(layout, accel_positions=accelerometer_positions("single"), noise=noise, **traj), traj


def test_noise_free_streams_are_the_exact_signals(layout: StringPotLayout) -> None:
    streams, traj = _streams(layout)
    e_l, _ = layout.axes
    np.testing.assert_array_equal(streams.t, traj["t"])
    np.testing.assert_allclose(streams.lvdt, traj["u_g"] @ e_l, atol=1e-15)
    np.testing.assert_allclose(streams.table_accel, traj["ag"] @ e_l, atol=1e-15)
    lengths = string_pot_lengths(layout, traj["u"], traj["theta"], traj["u_g"])
    np.testing.assert_allclose(streams.string_pots, lengths - layout.initial_lengths, atol=1e-15)
    assert streams.string_pots[0] == pytest.approx([0.0, 0.0, 0.0], abs=1e-15)  # starts at rest: offset-free
    assert streams.platform_accel.shape == (2000, 4)
    u, theta = measured_pose(layout, streams.string_pots, streams.lvdt)
    np.testing.assert_allclose(u, traj["u"], atol=1e-9)
    np.testing.assert_allclose(theta, traj["theta"], atol=1e-9)
    u_a, theta_a = measured_pose(layout, streams.string_pots, streams.lvdt, exact=False)
    # theta reaches 0.05 rad here: the small-angle pose is off by up to ~1 cm (10.0 mm observed)
    assert np.max(np.abs(u_a - traj["u"])) < 1.5e-2
    assert np.max(np.abs(theta_a - traj["theta"])) < 2e-3


def test_noise_is_deterministic_and_independent_per_sensor() -> None:
    layout = StringPotLayout.for_test("ganged", "side-to-side")
    noise = SensorNoise(lvdt_std=1e-4, string_pot_std=2e-4, accel_std=0.05, seed=42)
    a, _ = _streams(layout, noise)
    b, _ = _streams(layout, noise)
    c, _ = _streams(layout, SensorNoise(lvdt_std=1e-4, string_pot_std=2e-4, accel_std=0.05, seed=43))
    d, _ = _streams(layout, SensorNoise(lvdt_std=1e-4, string_pot_std=2e-4, accel_std=0.0, seed=42))
    clean, _ = _streams(layout)
    for name in a:
        np.testing.assert_array_equal(a[name], b[name])
    assert not np.array_equal(a.string_pots, c.string_pots)
    np.testing.assert_array_equal(a.string_pots, d.string_pots)  # accel noise off: pot noise unchanged
    np.testing.assert_array_equal(d.platform_accel, clean.platform_accel)
    for name, std in (("lvdt", 1e-4), ("string_pots", 2e-4), ("table_accel", 0.05), ("platform_accel", 0.05)):
        err = a[name] - clean[name]
        assert np.std(err) == pytest.approx(std, rel=0.1)
        assert abs(np.mean(err)) < 4 * std / np.sqrt(err.size)


def test_streams_are_read_only_mapping() -> None:
    streams, _ = _streams(StringPotLayout.for_test("single", 0))
    assert list(streams) == ["t", "lvdt", "table_accel", "string_pots", "platform_accel"]
    assert len(streams) == 2000
    with pytest.raises(ValueError, match="read-only"):
        streams.lvdt[0] = 1.0
    with pytest.raises(SensorError, match=r"SensorStreams key = 'rotation': must be one of"):
        streams["rotation"]


def test_lvdt() -> None:
    d = np.linspace(-0.1, 0.1, 5000)
    np.testing.assert_array_equal(lvdt(d), d)
    np.testing.assert_array_equal(lvdt(d, 1e-3, 7), lvdt(d, 1e-3, np.random.default_rng(7)))
    assert np.std(lvdt(d, 1e-3, 7) - d) == pytest.approx(1e-3, rel=0.1)
    with pytest.raises(SensorError, match=r"lvdt.rng = None: a Generator or an integer seed is required"):
        lvdt(d, 1e-3)
    with pytest.raises(SensorError, match=r"lvdt.noise_std = -1.0: must be a finite number >= 0"):
        lvdt(d, -1.0, 0)
    with pytest.raises(SensorError, match=r"u_g_long.shape = \(5000, 1\): must be \(k\)"):
        lvdt(d[:, None])


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"lvdt_std": -1e-3}, r"SensorNoise.lvdt_std = -0.001: must be a finite number >= 0"),
    ({"accel_std": float("nan")}, r"SensorNoise.accel_std = nan: must be a finite number >= 0"),
    ({"string_pot_std": True}, r"SensorNoise.string_pot_std = True: must be a finite number >= 0"),
    ({"seed": -1}, r"SensorNoise.seed = -1: must be an integer >= 0"),
    ({"seed": 1.5}, r"SensorNoise.seed = 1.5: must be an integer >= 0"),
])
def test_noise_rejects(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(SensorError, match=match):
        SensorNoise(**kwargs)  # type: ignore[arg-type]


def test_streams_reject_mismatched_lengths() -> None:
    layout = StringPotLayout.for_test("single", 0)
    traj = _trajectory(layout)
    traj["ag"] = traj["ag"][:-1]
    with pytest.raises(SensorError, match=r"ag.shape\[0\] = 1999: must equal t.shape\[0\] = 2000"):
        synthetic_streams(layout, accel_positions=accelerometer_positions("single"), **traj)
    with pytest.raises(SensorError, match=r"lvdt.shape\[0\] = 1: must equal delta_l.shape\[0\] = 2"):
        measured_pose(layout, np.zeros((2, 3)), np.zeros(1))
