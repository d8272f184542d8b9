"""Loading direction: names, numbers, table-axis components (DESIGN.md frames)."""
from __future__ import annotations

import numpy as np
import pytest

from ris_twin.motion import MotionError, components, direction_vector, parse_direction


@pytest.mark.parametrize(("text", "deg"), [
    ("front-to-back", 0.0), ("side-to-side", 90.0), ("Side-To-Side", 90.0), ("30", 30.0),
    (" 30.5 ", 30.5), ("-45", -45.0),
])
def test_parse_direction(text: str, deg: float) -> None:
    assert parse_direction(text) == deg


@pytest.mark.parametrize("text", ["diagonal", "", "nan", "inf", "30deg"])
def test_parse_direction_rejects(text: str) -> None:
    with pytest.raises(MotionError, match=r"--direction.*front-to-back"):
        parse_direction(text)


def test_direction_vector() -> None:
    np.testing.assert_array_equal(direction_vector(0.0), [0.0, 1.0])  # along Y_t
    np.testing.assert_array_equal(direction_vector(90.0), [1.0, 0.0])  # along X_t
    np.testing.assert_allclose(direction_vector(30.0), [0.5, np.sqrt(3) / 2])


def test_components() -> None:
    ag = np.array([1.0, -2.0, 3.0])
    xy = components(ag, 90.0)
    assert xy.shape == (3, 2)
    np.testing.assert_array_equal(xy[:, 0], ag)
    np.testing.assert_array_equal(xy[:, 1], 0.0)
    xy = components(ag, 30.0)
    np.testing.assert_allclose(np.hypot(xy[:, 0], xy[:, 1]), np.abs(ag))
