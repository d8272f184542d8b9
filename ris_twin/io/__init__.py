"""ris_twin.io: the topic contract, the sample-block convention, MCAP bags (ROS 2 CDR, rosbag2 layout).

No rclpy here: ROS message definitions are used only as schema text; nodes build message objects.
"""
from ris_twin.io.blocks import SAMPLE_LABEL, block_run, raw_block_run, decode_block, encode_block, fill_float64_multiarray, sample_label
from ris_twin.io.contract import BLOCK_TYPE, QosSpec, TopicContract, TopicSpec, load_contract
from ris_twin.io.errors import BagError, BlockError, ContractError, IoError, MissingTopicsError
from ris_twin.io.mcap_reader import BagReader, BagTopic, bag_files, open_bag
from ris_twin.io.mcap_writer import BagWriter
from ris_twin.io.recover import RecoverReport, recover_bag

__all__ = [
    "BLOCK_TYPE",
    "SAMPLE_LABEL",
    "BagError",
    "MissingTopicsError",
    "BagReader",
    "BagTopic",
    "BagWriter",
    "BlockError",
    "ContractError",
    "IoError",
    "QosSpec",
    "RecoverReport",
    "TopicContract",
    "TopicSpec",
    "bag_files",
    "block_run",
    "decode_block",
    "encode_block",
    "fill_float64_multiarray",
    "load_contract",
    "open_bag",
    "raw_block_run",
    "recover_bag",
    "sample_label",
]
