"""Trial grid and option syntax."""
from __future__ import annotations

import pytest

from ris_twin.study import StudyError, build_trials, parse_cabinets, parse_directions, parse_ecc, parse_scales
from ris_twin.study.grid import DEFAULT_CABINETS, DEFAULT_DIRECTIONS, DEFAULT_ECC, DEFAULT_SCALES
from ris_twin.study.runner import parse_scheduler


def test_default_grid_is_the_thesis_640() -> None:
    scales = parse_scales(DEFAULT_SCALES)
    assert scales == [5.0 * k for k in range(1, 21)]
    trials = build_trials(["m"], scales, parse_cabinets(DEFAULT_CABINETS), parse_ecc(DEFAULT_ECC),
                          parse_directions(DEFAULT_DIRECTIONS), 1e-3)
    assert len(trials) == 640
    assert len({t.trial_id for t in trials}) == 640


def test_scale_syntax() -> None:
    assert parse_scales("0:100:5") == [5.0 * k for k in range(21)]
    assert parse_scales("25,50,100") == [25.0, 50.0, 100.0]
    assert parse_scales("0:1:0.1")[-1] == 1.0


@pytest.mark.parametrize("bad", ["", "0:100", "a:b:c", "10:0:5", "0:10:0", "5,x", "-5,10", "1:2:3:4"])
def test_bad_scales_name_the_option(bad: str) -> None:
    with pytest.raises(StudyError, match="--scales"):
        parse_scales(bad)


def test_directions() -> None:
    assert parse_directions("front-to-back,side-to-side") == [0.0, 90.0]
    assert parse_directions("45, 0") == [0.0, 45.0]
    with pytest.raises(StudyError, match="--directions.*'diagonal'"):
        parse_directions("front-to-back,diagonal")


def test_bad_cabinets_ecc_scheduler() -> None:
    with pytest.raises(StudyError, match="--cabinets"):
        parse_cabinets("1,2.5")
    with pytest.raises(StudyError, match="--cabinets"):
        parse_cabinets("0")
    with pytest.raises(StudyError, match="--ecc"):
        parse_ecc("0,0.7")
    with pytest.raises(StudyError, match="--scheduler"):
        parse_scheduler("slurm")
    with pytest.raises(StudyError, match="--scheduler"):
        parse_scheduler("dask-local:x")
    assert parse_scheduler("tcp://10.0.0.1:8786") == ("tcp", "tcp://10.0.0.1:8786")
