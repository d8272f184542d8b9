"""Channel maps: the thesis' 11-channel layout, the conversion chain and its inverse, the refusals."""
from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from ris_twin.daq import DaqError, Zeroing, load_channel_map, thesis_map_path
from ris_twin.daq.channel_map import G, parse_channel_map
from ris_twin.daq.zeroing import convert_all
from ris_twin.model import load_preset
from ris_twin.motion import load_motion
from ris_twin.sensors import SensorNoise
from ris_twin.twin import synthetic_test


@pytest.fixture(scope="module")
def thesis() -> dict:
    return yaml.safe_load(thesis_map_path().read_text())


@pytest.fixture(scope="module")
def test90():
    return synthetic_test(load_preset("single"), load_motion("pulse"), 90.0, rate_hz=1024,
                          noise=SensorNoise(2e-5, 2e-4, 0.02, seed=3), duration=4.0)


def test_the_thesis_map_has_the_eleven_channels_of_ch_2_3() -> None:
    m = load_channel_map()
    assert m.n_channels == 11 and m.sample_rate_hz == 4096.0
    assert m.keys == ("table_motion", "string_pots", "platform_accel")
    assert [c.quantity for c in m.channels] == ["d_long", "a_long", "dl_1", "dl_2", "dl_3", "a1_long", "a1_trans",
                                                "a1_vert", "a2_long", "a2_trans", "a2_vert"]
    assert [c.index for c in m.channels if c.zero] == [2, 3, 4]  # the string pots, zeroed at their initial length
    assert m.channel("a2_long").sign == -1.0  # a_long = (a_9 - a_12)/2: one channel reversed
    # 5 g/V: one volt is 5 g; 3 in/V: one volt is 3 inches
    assert m.channel("a_long").factor == pytest.approx(5 * G)
    assert m.channel("dl_1").factor == pytest.approx(3 * 0.0254)
    assert m.datagram.header_bytes == 4 and m.datagram.frame_bytes(11) == 88
    assert m.zero_samples == round(0.05 * 4096)


def test_volts_and_back_recover_the_streams_to_round_off(test90) -> None:
    """The inverse chain (what daq-send and the example recordings use) and the conversion are inverse:
    SI -> volts -> SI returns the streams; the string pots' initial travel (15 in) is zeroed away."""
    m = load_channel_map()
    raw = m.to_raw(test90.t, test90.d, test90.a, test90.string_pots, test90.platform_accel, direction_deg=90.0)
    assert raw[0, 2] == pytest.approx(5.0, abs=0.01)  # 15 in of initial travel at 3 in/V
    assert raw[0, 7] == pytest.approx(0.2)  # the vertical axis at rest: 1 g at 5 g/V
    out = convert_all(m, test90.t, raw, 90.0)
    # noise: the zero is the mean of the first 0.05 s, so the pots shift by that window's noise mean
    window = test90.string_pots[:m.zero_samples].mean(axis=0)
    np.testing.assert_allclose(out["string_pots"][1][:, 1:], test90.string_pots - window, atol=1e-12)
    np.testing.assert_allclose(out["table_motion"][1][:, 1:3], test90.d, atol=1e-12)
    np.testing.assert_allclose(out["table_motion"][1][:, 3:5], test90.a, atol=1e-10)
    np.testing.assert_allclose(out["platform_accel"][1][:, 1:], test90.platform_accel, atol=1e-10)
    np.testing.assert_array_equal(out["table_motion"][1][:, 0], test90.t)
    # d_long lands on the loading axis: side-to-side (90 deg) is +X_t, nothing on Y_t
    assert np.abs(out["table_motion"][1][:, 2]).max() == 0.0


def test_streaming_in_blocks_equals_the_whole_recording(test90) -> None:
    """The UDP path pushes one datagram at a time; the first samples wait for the zero window."""
    m = load_channel_map()
    raw = m.to_raw(test90.t, test90.d, test90.a, test90.string_pots, test90.platform_accel, direction_deg=90.0)
    whole = convert_all(m, test90.t, raw, 90.0)
    z = Zeroing(m, 90.0)
    parts: dict[str, list[np.ndarray]] = {k: [] for k in whole}
    first_out = None
    for i in range(0, len(test90.t), 7):
        got = z.push(test90.t[i:i + 7], raw[i:i + 7])
        if got and first_out is None:
            first_out = i + 7
        for k, (_c, d) in got.items():
            parts[k].append(d)
    assert first_out is not None and first_out >= m.zero_samples  # nothing leaves before the zero is known
    assert z.flush() == {}
    for k, (_c, d) in whole.items():
        np.testing.assert_array_equal(np.concatenate(parts[k]), d)


def test_a_run_shorter_than_the_zero_window_is_flushed() -> None:
    m = load_channel_map()
    z = Zeroing(m, 0.0)
    raw = np.tile(m.to_raw([0.0], [[0, 0]], [[0, 0]], [[0, 0, 0]], [[0, 0, 0, 0]], direction_deg=0.0), (10, 1))
    assert z.push(np.arange(10) / 4096, raw) == {} and z.held == 10
    out = z.flush()
    assert out["string_pots"][1].shape == (10, 4) and np.abs(out["string_pots"][1][:, 1:]).max() < 1e-12


def _bad(thesis: dict, edit) -> DaqError:
    doc = copy.deepcopy(thesis)
    edit(doc)
    with pytest.raises(DaqError) as err:
        parse_channel_map(doc, source="bad.yaml")
    return err.value


@pytest.mark.parametrize(("edit", "field", "words"), [
    (lambda d: d["channels"][3].update(quantity="dl_4"), "channels[3].quantity", "must be one of"),
    (lambda d: d["channels"][1].update(units="in"), "channels[1].units", "acceleration unit"),
    (lambda d: d["channels"][2].update(sensitivity=0), "channels[2].sensitivity", "non-zero"),
    (lambda d: d["channels"][8].update(sign=2), "channels[8].sign", "+1 or -1"),
    (lambda d: d["channels"][4].update(index=3), "channels[4].index", "also channel"),
    (lambda d: d["channels"][4].update(index=11), "channels[4].index", "[0, 10]"),
    (lambda d: d["channels"][4].update(quantity="dl_3", index=4) or d["channels"][3].update(quantity="dl_3"),
     "channels[4].quantity", "also channels[3]"),
    (lambda d: d["channels"][0].update(quantity="unused"), "channels", "table displacement"),
    (lambda d: d["channels"][1].update(quantity="unused"), "channels", "table acceleration"),
    (lambda d: d["channels"][4].update(quantity="unused"), "channels", "string_pots needs all of"),
    (lambda d: d.update(frame_channels=12), "frame_channels", "equal the number of channels"),
    (lambda d: d["datagram"].update(counter="int16"), "datagram.counter", "must be one of"),
    (lambda d: d["datagram"].update(dtype="int16"), "datagram.dtype", "must be one of"),
    (lambda d: d.update(sample_rate_hz=0), "sample_rate_hz", "[20, 1e6]"),
    (lambda d: d.update(colour="red"), "colour", "not a channel map key"),
    (lambda d: d["channels"][0].update(gain=2), "channels[0].gain", "not a channel key"),
])
def test_a_wrong_map_is_refused_with_the_field_named(thesis: dict, edit, field: str, words: str) -> None:
    err = _bad(thesis, edit)
    assert err.field == field and words in str(err), str(err)
    assert "bad.yaml" in str(err)


def test_mixing_table_axes_with_the_loading_axis_is_refused(thesis: dict) -> None:
    err = _bad(thesis, lambda d: d["channels"].append({"index": 11, "name": "x", "quantity": "d_x", "units": "m"})
               or d.pop("frame_channels"))
    assert "mixes table axes" in str(err)


def test_unreadable_and_non_yaml_files_are_one_line_errors(tmp_path: Path) -> None:
    with pytest.raises(DaqError, match="cannot be read"):
        load_channel_map(tmp_path / "missing.yaml")
    p = tmp_path / "x.yaml"
    p.write_text("channels: [\n")
    with pytest.raises(DaqError, match="not valid YAML"):
        load_channel_map(p)
