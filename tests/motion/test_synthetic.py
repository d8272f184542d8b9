"""The shipped VERTEQ-II-like record: GR-63 Zone 4 compatibility, table limits, reproducibility."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ris_twin.motion import MotionError, check_rrs, load_rrs, response_spectrum, verteq2
from ris_twin.motion.synthetic import VERTEQ2_PATH, SyntheticParams

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def record():  # noqa: ANN201
    return verteq2()


def test_meets_rrs_1_to_50_hz_and_1_3x_cap_1_to_7_hz(record) -> None:  # noqa: ANN001
    rrs = load_rrs()
    f = np.geomspace(1.0, 50.0, 300)
    ratio = response_spectrum(record, f, damping=0.02) / rrs.at(f)
    assert ratio.min() >= 1.0
    assert ratio[f <= 7.0].max() <= 1.3
    chk = check_rrs(record)  # 400 frequencies
    assert chk.passed
    assert chk.n_freqs == 400


def test_follows_rrs_shape_below_1_hz(record) -> None:  # noqa: ANN001
    """Below ~0.9 Hz the TRS falls below the RRS (stroke limit) but rises with frequency."""
    rrs = load_rrs()
    f = np.array([0.4, 0.6, 0.8])
    trs = response_spectrum(record, f)
    assert np.all(trs < rrs.at(f))
    assert np.all(np.diff(trs) > 0)


def test_pga_duration_and_table_limits(record) -> None:  # noqa: ANN001
    assert 1.5 <= record.pga_g <= 1.6
    assert 25.0 <= record.duration <= 35.0
    assert record.dt <= 1 / 200
    d, v = record.displacement(), record.velocity()
    assert abs(d[-1]) < 1e-3
    assert abs(v[-1]) < 1e-3
    assert np.abs(d).max() <= 0.15
    assert record.ag[0] == 0.0
    assert record.ag[-1] == 0.0


def test_envelope_builds_up_and_decays(record) -> None:  # noqa: ANN001
    a = np.abs(record.ag)
    t = record.t
    strong = a[(t > 5) & (t < 15)].max()
    assert a[t < 1].max() < 0.5 * strong
    assert a[t > 26].max() < 0.3 * strong


def test_params_validation() -> None:
    with pytest.raises(MotionError, match=r"SyntheticParams\.margin = 1\.5.*\[1, 1\.3\]"):
        SyntheticParams(margin=1.5)


def test_regeneration_is_byte_identical(tmp_path: Path) -> None:
    """``tools/make_verteq2.py --seed 2`` reproduces the shipped CSV byte for byte (about 10 s)."""
    out = tmp_path / "v.csv"
    proc = subprocess.run([sys.executable, str(REPO / "tools" / "make_verteq2.py"), "--seed", "2",
                           "--out", str(out)], capture_output=True, text=True, check=False,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes() == VERTEQ2_PATH.read_bytes()
