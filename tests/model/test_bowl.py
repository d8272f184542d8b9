import numpy as np
import pytest

from ris_twin.model import BowlParams
from ris_twin.model.bowl import gradient, gradient_over_r, height

B = BowlParams()


def test_gradient_is_eq_5_4_in_si():
    # eq 5.4 with r in cm
    for r_cm in [0.0, 0.5, 1.2, 1.3, 5.0, 9.0, 9.05, 9.5]:
        if r_cm <= 1.201:
            want = r_cm / np.sqrt(12.7**2 - r_cm**2)
        elif r_cm <= 9:
            want = 0.095
        else:
            want = 100 * (r_cm - 9) + 0.095
        assert gradient(B, r_cm / 100) == pytest.approx(want, rel=1e-12, abs=1e-15)


def test_restoring_term_finite_at_zero():
    assert gradient_over_r(B, 0.0) == pytest.approx(1 / 0.127)
    r = np.array([1e-12, 1e-6, 0.005, 0.02, 0.089, 0.1])
    assert np.all(np.isfinite(gradient_over_r(B, r)))
    assert gradient_over_r(B, r) * r == pytest.approx(gradient(B, r), rel=1e-12)


def test_height_is_the_integral_of_the_gradient():
    r = np.linspace(0, 0.12, 24001)
    h = height(B, r)
    assert h[0] == 0.0
    num = np.gradient(h, r)
    mask = np.all(np.abs(r[:, None] - np.array([B.r_star, B.r_max])) > 2e-5, axis=1)
    mask[[0, -1]] = False  # one-sided differences at the ends
    assert num[mask] == pytest.approx(gradient(B, r)[mask], rel=1e-6, abs=1e-9)
    assert np.all(np.diff(h) >= 0)
