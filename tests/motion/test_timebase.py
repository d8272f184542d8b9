"""ris_twin.motion.timebase: the one uniform-time rule (motion CSV records and lab recordings)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ris_twin.motion import MotionError, read_csv
from ris_twin.motion.timebase import RTOL, Printed, check_uniform, printed_precision

RATE = 4096.0


def _record(path: Path, t: np.ndarray, fmt: str = "%.9g", col: str = "ag") -> Path:
    ag = 2.0 * np.sin(2 * np.pi * 1.5 * t)
    np.savetxt(path, np.column_stack([t, ag]), fmt=fmt, delimiter=",", header=f"t,{col}", comments="")
    return path


@pytest.mark.parametrize(("t0", "seconds", "fmt"), [(0.0, 20.0, "%.9g"), (0.0, 20.0, "%.17g"), (590.0, 10.0, "%.9g"),
                                                    (0.0, 20.0, "%.6f"), (0.0, 20.0, "%.7g")])
def test_a_4096_hz_export_is_uniform(tmp_path: Path, t0: float, seconds: float, fmt: str) -> None:
    """numpy %.9g (Matlab, Excel, DAQ exports), %.6f, a long record: accepted, at exactly 1/4096 s."""
    t = t0 + np.arange(int(seconds * RATE)) / RATE
    m = read_csv(_record(tmp_path / "r.csv", t, fmt))
    assert m.dt == 1.0 / RATE
    assert m.t0 == pytest.approx(t0, abs=1e-6)
    assert m.n == t.size


def test_one_step_one_percent_off_is_refused_at_the_worst_row(tmp_path: Path) -> None:
    t = np.arange(8192) / RATE
    t[411:] += 0.01 / RATE  # the step into data row 412 (file line 413) is 1 % long
    with pytest.raises(MotionError, match=r"^line 413 = 0\.100344238 \(.*r\.csv\): time is not uniform: the step from "
                                          r"line 412 is 0\.000246582 s, \+2\.44e-06 s \(\+1 %\) off the mean step "
                                          r"0\.000244\d+ s \(the worst step; tolerance 2\.4e-07 s = 0\.001 of the step\); "
                                          r"resample the record onto a uniform step, or give the step instead"):
        read_csv(_record(tmp_path / "r.csv", t))


def test_a_lost_sample_names_its_row() -> None:
    t = np.delete(np.arange(1000) / 100.0, 500)
    with pytest.raises(MotionError, match=r"^row 501 = 5\.01: time is not uniform: the step from row 500 is 0\.02 s, \+0\.00999 s \(\+99\.8 %\)"):
        check_uniform(t)


def test_binary_scatter_below_the_floor_passes_and_above_is_refused() -> None:
    rng = np.random.default_rng(3)
    t = np.arange(20000) / RATE
    jitter = rng.uniform(-1.0, 1.0, t.size) / RATE
    tb = check_uniform(t + 0.2 * RTOL * jitter)  # a float32-like clock: 2e-4 dt
    assert tb.dt == 1.0 / RATE
    assert tb.ulp == 0.0
    with pytest.raises(MotionError, match=r"time is not uniform: the step from row \d+ .*tolerance .* = 0\.001 of the step"):
        check_uniform(t + 2.0 * RTOL * jitter)


def test_a_clock_that_drifts_is_refused_off_the_grid() -> None:
    steps = np.full(19999, 1.0 / 1024.0)
    steps[10000:] *= 1.0 + 0.5 * RTOL  # each step within the tolerance, the clock 5e-4 fast after 10 s
    t = np.concatenate([[0.0], np.cumsum(steps)])
    with pytest.raises(MotionError, match=r"^row \d+ = .* s off the grid t0 \+ \(row - 1\)/.*the clock drifts"):
        check_uniform(t)


def test_too_few_digits_to_tell_are_refused() -> None:
    t = 10.0 + np.arange(300) / 1024.0
    printed = printed_precision(f"{x:.4f}" for x in t)
    with pytest.raises(MotionError, match=r"printed too coarsely to resolve the step .*1 ULP = 0\.0001 s.*more digits"):
        check_uniform(np.round(t, 4), printed=printed)
    exact = np.arange(100) / 100.0  # short exact decimals: steps equal to round-off
    assert check_uniform(exact, printed=printed_precision(f"{x:g}" for x in exact)).dt == 0.01


def test_printed_precision_reads_decimals_and_digits() -> None:
    assert printed_precision(["0", "0.000244140625", "0.100097656", "12.5"]) == Printed(decimals=12, digits=9)
    assert printed_precision(["1.5e-3", "2.25E+1", "-0.125"]) == Printed(decimals=4, digits=3)
    assert printed_precision(["abc"]) == Printed()
    assert Printed(decimals=9, digits=9).ulp(4.0) == pytest.approx(1e-8)
    assert Printed(decimals=6, digits=8).ulp(4.0) == pytest.approx(1e-6)
    assert Printed().ulp(4.0) == 0.0


def test_the_error_class_and_names_are_the_callers() -> None:
    from ris_twin.daq import DaqError

    with pytest.raises(DaqError, match=r"^column 'time' row 3 \(line 4\) = 0\.01 \(f\.csv\): time must increase"):
        check_uniform(np.array([0.0, 0.01, 0.01]), where="column 'time'", src="f.csv", error=DaqError,
                      row=lambda i: f"row {i + 1} (line {i + 2})")
    with pytest.raises(MotionError, match=r"a recording needs at least 2 samples"):
        check_uniform(np.array([0.0]))
