"""The --motion option."""
from __future__ import annotations

from pathlib import Path

import pytest

from ris_twin.motion import MotionError, load_motion


def test_pulse_default_and_settings() -> None:
    m = load_motion("pulse")
    assert m.displacement()[-1] == pytest.approx(0.15, rel=1e-9)
    m = load_motion("pulse:disp=0.10, vel=0.5,ramp=0.1,duration=12", dt_pulse=1 / 512)
    assert m.dt == 1 / 512
    assert m.duration == pytest.approx(12.0)
    assert m.velocity().max() == pytest.approx(0.5, rel=1e-6)
    assert m.displacement()[-1] == pytest.approx(0.10, rel=1e-9)


def test_verteq2_and_file(ielc180: Path) -> None:
    assert load_motion("verteq2").name == "verteq2_like"
    assert load_motion(f"file:{ielc180}").n == 4000


@pytest.mark.parametrize(("spec", "match"), [
    ("pulse:disp=0.1,amp=3", r"--motion = 'pulse:disp=0.1,amp=3'.*unknown pulse setting 'amp=3'"),
    ("pulse:disp", r"--motion.*unknown pulse setting 'disp'"),
    ("pulse:vel=fast", r"--motion.*'vel' must be a finite number"),
    ("pulse:vel=1,vel=2", r"--motion.*'vel' given twice"),
    ("pulse:disp=0.9", r"pulse\.disp = 0\.9 \(--motion pulse:disp=0\.9\).*\(0, 0\.5\]"),
    ("sine", r"--motion = 'sine'.*must be 'pulse'"),
    ("file:", r"--motion = 'file:'"),
    ("file:/no/such.AT2",
     r"file = '/no/such\.AT2' \(--motion file:/no/such\.AT2\).*does not exist"),
])
def test_bad_specs(spec: str, match: str) -> None:
    with pytest.raises(MotionError, match=match):
        load_motion(spec)


def test_bad_file_names_file_line_and_option(tmp_path: Path) -> None:
    p = tmp_path / "bad.csv"
    p.write_text("t,ag\n0,0\n0.01,x\n")
    with pytest.raises(MotionError, match=r"line 3 = 'x' \(.*bad\.csv, --motion\)"):
        load_motion(f"file:{p}")
