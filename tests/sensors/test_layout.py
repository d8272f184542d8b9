"""StringPotLayout: thesis lengths, geometry, validation."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ris_twin.sensors import INITIAL_LENGTHS, SensorError, StringPotLayout


@pytest.mark.parametrize(("config", "direction", "deg", "long_mm", "trans_mm"), [
    ("single", "front-to-back", 0.0, 2108, 1372),   # thesis "X"
    ("single", "side-to-side", 90.0, 2356, 1132),   # thesis "Y"
    ("ganged", "front-to-back", 0.0, 2108, 1080),
    ("ganged", "side-to-side", 90.0, 2089, 1099),
])
def test_initial_lengths_follow_thesis(config: str, direction: str, deg: float, long_mm: int, trans_mm: int) -> None:
    by_name = StringPotLayout.for_test(config, direction)
    by_deg = StringPotLayout.for_test(config, deg)
    assert by_name == by_deg
    assert by_name.direction_deg == deg
    np.testing.assert_allclose(by_name.initial_lengths, np.array([long_mm, trans_mm, trans_mm]) / 1000, atol=1e-12)
    assert INITIAL_LENGTHS[(config, deg)] == (long_mm / 1000, trans_mm / 1000)


def test_front_to_back_is_along_y_t() -> None:
    e_l, e_t = StringPotLayout.for_test("single", "front-to-back").axes
    np.testing.assert_allclose(e_l, [0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(e_t, [-1.0, 0.0], atol=1e-15)
    e_l, e_t = StringPotLayout.for_test("single", "side-to-side").axes
    np.testing.assert_allclose(e_l, [1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(e_t, [0.0, 1.0], atol=1e-15)


def test_geometry(layout: StringPotLayout) -> None:
    e_l, e_t = layout.axes
    rho, anchors = layout.attachment_array, layout.anchor_array
    # pot 1: on the loading axis through O, anchored behind the platform along -e_L
    assert abs(rho[0] @ e_t) < 1e-12
    assert abs(anchors[0] @ e_t) < 1e-12
    np.testing.assert_allclose((rho[0] - anchors[0]) / layout.initial_lengths[0], e_l, atol=1e-12)
    # pots 2 and 3: perpendicular to the loading axis, anchored along -e_T, pot 2 leads by s
    for i in (1, 2):
        np.testing.assert_allclose((rho[i] - anchors[i]) / layout.initial_lengths[i], e_t, atol=1e-12)
    assert (rho[1] - rho[2]) @ e_l == pytest.approx(0.610, abs=1e-12)
    assert (rho[1] + rho[2]) @ e_l == pytest.approx(0.0, abs=1e-12)  # concentric about O


def test_from_lengths_oblique_direction() -> None:
    lay = StringPotLayout.from_lengths(30.0, 2.0, 1.2, (0.5, 0.6))
    np.testing.assert_allclose(lay.initial_lengths, [2.0, 1.2, 1.2], atol=1e-12)
    e_l, _ = lay.axes
    half = np.array([0.5, 0.6])
    # attachments lie on the top-frame edge
    for p in lay.attachment_array:
        assert np.max(np.abs(p) - half) == pytest.approx(0.0, abs=1e-12)
    assert (lay.attachment_array[1] - lay.attachment_array[2]) @ e_l == pytest.approx(0.61)


def test_replace_keeps_validation(layout: StringPotLayout) -> None:
    with pytest.raises(SensorError, match=r"StringPotLayout.separation = 0.5: must equal the spacing"):
        dataclasses.replace(layout, separation=0.5)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"config": "triple", "direction": "side-to-side"}, r"config = 'triple': must be one of"),
    ({"config": "single", "direction": "up-down"}, r"direction = 'up-down': must be one of"),
    ({"config": "single", "direction": 45.0}, r"direction = 45.0: the thesis gives string lengths only"),
    ({"config": "single", "direction": float("nan")}, r"direction = nan: must be finite"),
    ({"config": "single", "direction": None}, r"direction = None: must be a direction name"),
    ({"config": "single", "direction": 0, "separation": -0.61}, r"StringPotLayout.separation = -0.61: must be"),
    ({"config": "single", "direction": 0, "separation": 2.0}, r"separation = 2.0: must fit inside the top frame"),
    ({"config": "single", "direction": 0, "half_sizes": (0.5, -1.0)}, r"half_sizes = \(0.5, -1.0\): must both be > 0"),
    ({"config": "single", "direction": 0, "half_sizes": (0.5,)}, r"half_sizes = \(0.5,\): must be a pair"),
])
def test_for_test_rejects(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(SensorError, match=match):
        StringPotLayout.for_test(**kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize(("name", "value", "match"), [
    ("longitudinal_length", 0.0, r"StringPotLayout.longitudinal_length = 0.0: must be a finite number > 0"),
    ("transverse_length", float("inf"), r"StringPotLayout.transverse_length = inf: must be a finite number > 0"),
])
def test_from_lengths_rejects(name: str, value: float, match: str) -> None:
    kwargs = {"direction": 0.0, "longitudinal_length": 2.0, "transverse_length": 1.2, "half_sizes": (0.5, 0.6)}
    kwargs[name] = value
    with pytest.raises(SensorError, match=match):
        StringPotLayout.from_lengths(**kwargs)  # type: ignore[arg-type]


def test_constructor_rejects_bad_points() -> None:
    good = StringPotLayout.for_test("single", 0)
    with pytest.raises(SensorError, match=r"StringPotLayout.anchors = .*: must be three \(x, y\) points"):
        StringPotLayout(0.0, good.anchors[:2], good.attachments)  # type: ignore[arg-type]
    with pytest.raises(SensorError, match=r"StringPotLayout.attachments\[1\] = .*: must be finite"):
        StringPotLayout(0.0, good.anchors, (good.attachments[0], (np.nan, 0.0), good.attachments[2]))
    with pytest.raises(SensorError, match=r"StringPotLayout.anchors\[0\] = 'ab': must be a pair"):
        StringPotLayout(0.0, ("ab", *good.anchors[1:]), good.attachments)  # type: ignore[arg-type]
    with pytest.raises(SensorError, match=r"StringPotLayout.initial_lengths\[0\] = 0.0: must be > 0"):
        StringPotLayout(0.0, (good.attachments[0], *good.anchors[1:]), good.attachments)
    with pytest.raises(SensorError, match=r"StringPotLayout.direction_deg = 'north': must be one of"):
        StringPotLayout("north", good.anchors, good.attachments)  # type: ignore[arg-type]
