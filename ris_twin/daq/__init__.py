"""The lab's data acquisition in: channel maps (raw DAQ channels -> the topic contract's streams),
the Simulink UDP stream and recorded lab tests (MAT-files, CSV).

No ROS import here: the nodes (``ris_twin.nodes.udp_source``) are thin adapters.
"""
from __future__ import annotations

from ris_twin.daq.channel_map import QUANTITIES, Channel, ChannelMap, DatagramFormat, load_channel_map, thesis_map_path
from ris_twin.daq.errors import DaqError
from ris_twin.daq.zeroing import Zeroing

__all__ = ["QUANTITIES", "Channel", "ChannelMap", "DaqError", "DatagramFormat", "Zeroing", "load_channel_map",
           "thesis_map_path"]
