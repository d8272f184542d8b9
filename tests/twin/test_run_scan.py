"""The first walk reads block shapes and stamps from raw CDR; they must equal the decoded blocks."""
from pathlib import Path

from rosbags.typesys import Stores, get_typestore

from ris_twin.io import decode_block, open_bag
from ris_twin.twin.run_scan import block_head

BAG = Path(__file__).resolve().parents[2] / "bags" / "pulse15_front-to-back.mcap"


def test_block_shape_from_raw_cdr_equals_the_decoded_block():
    ts = get_typestore(Stores.ROS2_JAZZY)
    checked = 0
    for topic, _ns, raw in open_bag(BAG).read(raw=True):
        if topic.startswith(("/ris/table", "/ris/sensors", "/ris/twin/block")):
            _cols, data = decode_block(ts.deserialize_cdr(raw, "std_msgs/msg/Float64MultiArray"))
            head = block_head(raw)
            assert head is not None and head[:2] == data.shape
            if data.shape[0]:
                assert head[2:] == (data[0, 0], data[-1, 0])  # first and last stamps, read from the raw bytes
            checked += 1
    assert checked > 5000  # every block of the four streams, end markers (k = 0) included
    assert block_head(b"\x00\x01\x00\x00") is None  # too short: malformed, not a crash
