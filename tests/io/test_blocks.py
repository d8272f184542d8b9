"""Block convention: encode/decode roundtrip (k = 0 included), fast fill, malformed layouts."""
from __future__ import annotations

import array
import copy
from types import SimpleNamespace

import numpy as np
import pytest

from ris_twin.io import BlockError, decode_block, encode_block, fill_float64_multiarray, load_contract

COLS = ("t", "d_x", "d_y", "a_x", "a_y")


def _ns(d):
    """A dict tree as attribute objects (as decoded MCAP messages are)."""
    if isinstance(d, dict):
        return SimpleNamespace(**{k: _ns(v) for k, v in d.items()})
    if isinstance(d, list):
        return [_ns(x) for x in d]
    return d


@pytest.mark.parametrize("k", [0, 1, 7, 1024])
def test_roundtrip(k: int) -> None:
    rng = np.random.default_rng(k)
    a = rng.normal(size=(k, 5))
    enc = encode_block(COLS, a)
    assert enc["layout"]["dim"][0] == {"label": "sample", "size": k, "stride": 5 * k}
    assert enc["layout"]["dim"][1] == {"label": "t,d_x,d_y,a_x,a_y", "size": 5, "stride": 5}
    assert enc["layout"]["data_offset"] == 0
    for msg in (enc, _ns(enc)):
        cols, b = decode_block(msg)
        assert cols == COLS
        assert b.shape == (k, 5)
        np.testing.assert_array_equal(a, b)


def test_fill_rclpy_message() -> None:
    from std_msgs.msg import Float64MultiArray  # message class only; no rclpy import

    m = Float64MultiArray()
    a = np.arange(20.0).reshape(4, 5)
    assert fill_float64_multiarray(m, COLS, a) is m
    assert isinstance(m.data, array.array)
    assert m.layout.dim[1].label == "t,d_x,d_y,a_x,a_y"
    cols, b = decode_block(m)
    np.testing.assert_array_equal(b, a)
    fill_float64_multiarray(m, COLS[:2], np.ones((3, 2)))  # reused message object
    assert decode_block(m)[1].shape == (3, 2)


def test_contract_columns_roundtrip() -> None:
    for spec in load_contract():
        if spec.block and spec.columns:
            a = np.ones((3, len(spec.columns)))
            assert decode_block(encode_block(spec.columns, a))[0] == spec.columns


@pytest.mark.parametrize(("cols", "data", "match"), [
    ((), np.zeros((1, 0)), r"columns = \[\].*at least one column"),
    (("t", "a b"), np.zeros((1, 2)), r"columns = 'a b'.*identifiers"),
    (("t", "t"), np.zeros((1, 2)), r"columns = \['t', 't'\].*unique"),
    (COLS, np.zeros((2, 4)), r"data\.shape = \(2, 4\).*\(k, 5\)"),
    (COLS, np.zeros(5), r"data\.shape = \(5,\)"),
])
def test_encode_rejects(cols, data, match: str) -> None:
    with pytest.raises(BlockError, match=match):
        encode_block(cols, data)


def _bad(edit):
    enc = copy.deepcopy(encode_block(COLS, np.zeros((3, 5))))
    edit(enc)
    return enc


@pytest.mark.parametrize(("msg", "match"), [
    (_bad(lambda e: e["layout"]["dim"].pop()), r"layout\.dim = 1 \(/x\): a block has exactly 2 dims"),
    (_bad(lambda e: e["layout"]["dim"][0].update(label="row")), r"layout\.dim\[0\]\.label = 'row'.*'sample'"),
    (_bad(lambda e: e["layout"]["dim"][1].update(size=4)), r"layout\.dim\[1\].*number of comma-separated column names"),
    (_bad(lambda e: e["layout"]["dim"][0].update(stride=3)), r"layout\.dim strides = \(3, 5\).*\(15, 5\)"),
    (_bad(lambda e: e.update(data=np.zeros(14))), r"data = 14 .*data_offset \+ k\*c = 15"),
    ({"data": []}, r"layout = 'dict'.*not a Float64MultiArray-like"),
    (SimpleNamespace(data=[]), r"layout = 'SimpleNamespace'.*not a Float64MultiArray-like"),
])
def test_decode_rejects(msg, match: str) -> None:
    with pytest.raises(BlockError, match=match):
        decode_block(msg, source="/x")


def test_decode_honours_data_offset() -> None:
    enc = encode_block(COLS, np.arange(10.0).reshape(2, 5))
    enc["layout"]["data_offset"] = 2
    enc["data"] = np.concatenate([[-1.0, -1.0], enc["data"]])
    np.testing.assert_array_equal(decode_block(enc)[1], np.arange(10.0).reshape(2, 5))
