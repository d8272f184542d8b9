"""ris_twin.twin: the ROS-free streaming twin engine.

Takes DAQ sample blocks (table displacement and acceleration, optional string pots and platform
accelerometers), steps the model one RK4 step per sample, emits state, cabinet accelerations
(eq 5.6), the measured pose and residual, and the alarms of thesis Ch. 5.5.2. See docs/twin.md.
"""
from ris_twin.twin.blocks import ALARM_KINDS, AlarmEvent, InputBlock, OutputBlock, block_columns, state_names
from ris_twin.twin.config import AlarmConfig, TwinConfig
from ris_twin.twin.drive import DriveFit, DriveSignal, DriveTracker
from ris_twin.twin.engine import TwinEngine
from ris_twin.twin.forecast import Forecast, Forecaster, LipContact
from ris_twin.twin.lookahead import DriveSpec, ForecastConfig, ForecastMonitor, ForecastResult
from ris_twin.twin.observer import StateObserver
from ris_twin.twin.replay_check import replay_check, replay_outputs
from ris_twin.twin.synthetic import SyntheticTest, default_layout, synthetic_test
from ris_twin.twin.errors import TwinError

__all__ = [
    "ALARM_KINDS",
    "AlarmConfig",
    "AlarmEvent",
    "DriveFit",
    "DriveSignal",
    "DriveTracker",
    "Forecast",
    "Forecaster",
    "ForecastConfig",
    "ForecastMonitor",
    "ForecastResult",
    "DriveSpec",
    "StateObserver",
    "LipContact",
    "InputBlock",
    "OutputBlock",
    "TwinConfig",
    "TwinEngine",
    "SyntheticTest",
    "TwinError",
    "block_columns",
    "default_layout",
    "replay_check",
    "replay_outputs",
    "state_names",
    "synthetic_test",
]
