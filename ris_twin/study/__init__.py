"""ris_twin.study: sweeps and searched IDA (hunt-and-fill), fragility, performance curves, calibration
(thesis Ch. 5.4-5.6; issue 13).

Local (threads over the nogil batch kernel) or Dask (LocalCluster or a remote scheduler); every
trial is deterministic, so the scheduler does not change a single bit of the results.
"""
from ris_twin.study.calibration import CalibrationResult, FreeResponseRecord, calibrate
from ris_twin.study.cli_calibrate import add_calibrate_arguments, read_record_csv, run_calibrate_cli, write_preset
from ris_twin.study.cli_sweep import add_sweep_arguments, run_sweep_cli
from ris_twin.study.curves import performance_curves
from ris_twin.study.errors import CalibrationError, StudyError
from ris_twin.study.fragility import fragility_curves, fragility_table, write_fragility
from ris_twin.study.ida import IdaResult, run_ida
from ris_twin.study.search import LimitState, SearchOptions, parse_limit_states, run_search
from ris_twin.study.grid import SWEEP_DT, Trial, build_trials, parse_cabinets, parse_ecc, parse_scales
from ris_twin.study.inputs import load_motions, parse_directions
from ris_twin.study.runner import RESULT_COLUMNS, classify, run_trials
from ris_twin.study.sweep import SweepResult, run_sweep

__all__ = [
    "CalibrationResult", "FreeResponseRecord", "calibrate", "add_calibrate_arguments", "read_record_csv",
    "run_calibrate_cli", "write_preset", "add_sweep_arguments", "run_sweep_cli", "performance_curves", "CalibrationError", "StudyError", "Trial",
    "build_trials", "parse_cabinets", "parse_ecc", "parse_scales", "load_motions", "parse_directions",
    "SWEEP_DT", "RESULT_COLUMNS", "classify", "run_trials", "SweepResult", "run_sweep",
    "IdaResult", "run_ida", "LimitState", "SearchOptions", "parse_limit_states", "run_search",
    "fragility_curves", "fragility_table", "write_fragility",
]
