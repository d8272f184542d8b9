"""ris_twin.daq.recording: every form a lab saves (MAT v5/v7.3, Simulink structures, CSV/TSV) and every refusal."""
from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest
import scipy.io as sio

from ris_twin.daq import DaqError, load_channel_map
from ris_twin.daq.recording import check_time, read_recording
from ris_twin.motion import Printed, stamp_tolerance

CMAP = load_channel_map()
NAMES = [c.name for c in CMAP.channels]
C = CMAP.n_channels
N, RATE = 300, 1024.0
T = np.arange(N) / RATE
RAW = np.random.default_rng(7).normal(0.0, 1.0, (N, C)) + 5.0
SIG_DTYPE = [("values", "O"), ("dimensions", "O"), ("label", "O"), ("blockName", "O")]


def swt(values: list[np.ndarray], labels: list[str], blocks: list[str] | None = None, t: np.ndarray | None = T
        ) -> dict[str, Any]:
    """A Simulink 'Structure With Time' (t None: 'Structure', time = [])."""
    sig = np.zeros((1, len(values)), dtype=SIG_DTYPE)
    for i, v in enumerate(values):
        sig[0, i] = (v, float(v.shape[1]), labels[i], (blocks or [f"m/To Workspace{i}"] * len(values))[i])
    return {"time": np.zeros((0, 0)) if t is None else t.reshape(-1, 1), "signals": sig, "blockName": "m/To Workspace"}


def named_swt(raw: np.ndarray = RAW, t: np.ndarray | None = T, skip: str | None = None) -> dict[str, Any]:
    cols = [(n, raw[:, j:j + 1]) for j, n in enumerate(NAMES) if n != skip]
    return swt([v for _n, v in cols], [n for n, _v in cols], t=t)


def savemat(path: Path, variables: dict[str, Any]) -> Path:
    sio.savemat(path, variables, do_compression=True)
    return path


def write_csv(path: Path, t: np.ndarray | None = T, raw: np.ndarray = RAW, names: list[str] = NAMES,
              delim: str = ",", tfmt: str = "%.9g", tname: str = "time") -> Path:
    head = ([tname] if t is not None else []) + names
    lines = [delim.join(head)]
    for i in range(raw.shape[0]):
        row = ([tfmt % t[i]] if t is not None else []) + ["%.6f" % v for v in raw[i]]  # noqa: UP031 - printf formats, as a lab writes them
        lines.append(delim.join(row))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


# --- MATLAB v7.3 as MATLAB lays it out (HDF5, user block, MATLAB_class, transposed) -------------------

class Obj:
    """A MATLAB class object (MCOS) in a v7.3 file: uint32 references into #subsystem#."""

    def __init__(self, cls: str) -> None:
        self.cls = cls


def _put(f: h5py.File, parent: h5py.Group, name: str, v: Any) -> h5py.HLObject:
    if isinstance(v, Obj):
        ds = parent.create_dataset(name, data=np.array([[0xDD000000, 2, 1, 1, 1, 1]], dtype=np.uint32))
        ds.attrs["MATLAB_class"] = np.bytes_(v.cls)
        ds.attrs["MATLAB_object_decode"] = np.int32(3)
        return ds
    if isinstance(v, str):
        ds = parent.create_dataset(name, data=np.array([[ord(c) for c in v]], dtype=np.uint16).T)
        ds.attrs["MATLAB_class"] = np.bytes_("char")
        ds.attrs["MATLAB_int_decode"] = np.int32(2)
        return ds
    if isinstance(v, dict):
        g = parent.create_group(name)
        g.attrs["MATLAB_class"] = np.bytes_("struct")
        for k, x in v.items():
            _put(f, g, k, x)
        return g
    if isinstance(v, list):  # a 1 x k struct array: each field a (k, 1) dataset of references into #refs#
        g = parent.create_group(name)
        g.attrs["MATLAB_class"] = np.bytes_("struct")
        refs = f.require_group("#refs#")
        for k in v[0]:
            ds = g.create_dataset(k, (len(v), 1), dtype=h5py.ref_dtype)
            for i, item in enumerate(v):
                obj = _put(f, refs, f"{name}_{k}_{i}_{len(refs)}", item[k])
                ds[i, 0] = obj.ref
        return g
    a = np.asarray(v, dtype=np.float64)
    if a.size == 0:
        ds = parent.create_dataset(name, data=np.array(a.shape or (0, 0), dtype=np.uint64))
        ds.attrs["MATLAB_empty"] = np.uint8(1)
    else:
        ds = parent.create_dataset(name, data=np.atleast_2d(a).T)  # MATLAB n x C is HDF5 C x n
    ds.attrs["MATLAB_class"] = np.bytes_("double")
    return ds


def save_v73(path: Path, variables: dict[str, Any]) -> Path:
    with h5py.File(path, "w", userblock_size=512) as f:
        for name, v in variables.items():
            _put(f, f, name, v)
    head = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2024 HDF5 schema 1.00 ."
    with path.open("r+b") as fh:
        fh.write(head.ljust(116) + b"\0" * 8 + struct.pack("<H", 0x0200) + b"IM")
    return path


def v73_swt(raw: np.ndarray = RAW, named: bool = False, skip: str | None = None) -> dict[str, Any]:
    if named:
        sigs = [{"values": raw[:, j:j + 1], "dimensions": 1.0, "label": n, "blockName": f"m/{n}"}
                for j, n in enumerate(NAMES) if n != skip]
    else:
        sigs = [{"values": raw, "dimensions": float(C), "label": "", "blockName": "m/To Workspace"}]
    return {"time": T.reshape(-1, 1), "signals": sigs if len(sigs) > 1 else sigs[0], "blockName": "m/To Workspace"}


def mcos_v5(path: Path, var: str, cls: str) -> Path:
    """A v5 MAT-file holding one MCOS object as MATLAB writes it (mxOPAQUE_CLASS: name, 'MCOS', class,
    a uint32 reference array)."""
    def el(mtype: int, data: bytes) -> bytes:
        return struct.pack("<II", mtype, len(data)) + data + b"\0" * ((-len(data)) % 8)

    ref = el(6, struct.pack("<II", 13, 0)) + el(5, struct.pack("<ii", 6, 1)) + el(1, b"") + \
        el(6, np.array([0xDD000000, 2, 1, 1, 1, 1], "<u4").tobytes())
    body = el(6, struct.pack("<II", 17, 0)) + el(1, var.encode()) + el(1, b"MCOS") + el(1, cls.encode()) + el(14, ref)
    head = b"MATLAB 5.0 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2024".ljust(116) + b"\0" * 8
    path.write_bytes(head + struct.pack("<H", 0x0100) + b"IM" + el(14, body))
    return path


def _same(rec: Any, raw: np.ndarray = RAW, t: np.ndarray | None = T, tol: float = 0.0) -> None:
    assert rec.raw.shape == raw.shape
    assert float(np.abs(rec.raw - raw).max()) <= tol
    if t is None:
        assert rec.t is None and rec.rate_hz is None
    else:
        assert rec.rate_hz == RATE
        assert float(np.abs(rec.t - t).max()) <= 1e-8


# --- the forms ------------------------------------------------------------------------------------------

def test_structure_with_time_one_signal_of_width_c_by_index(tmp_path: Path) -> None:
    rec = read_recording(savemat(tmp_path / "r.mat", {"daq": swt([RAW], [""])}), CMAP)
    _same(rec)
    assert "'Structure With Time' variable 'daq'" in rec.kind and "by index" in rec.kind
    assert rec.origins[3] == "variable 'daq.signals(1).values' column 4"
    assert rec.time_origin == "variable 'daq.time'"


def test_structure_with_time_signals_by_label_then_block_name(tmp_path: Path) -> None:
    _same(read_recording(savemat(tmp_path / "a.mat", {"daq": named_swt()}), CMAP))
    by_block = swt([RAW[:, j:j + 1] for j in range(C)], [""] * C, [f"thesis/DAQ/{n}" for n in NAMES])
    rec = read_recording(savemat(tmp_path / "b.mat", {"daq": by_block}), CMAP)
    _same(rec)
    assert "by name" in rec.kind and rec.origins[0] == "variable 'daq.signals(1).values'"


def test_structure_without_time_has_no_rate(tmp_path: Path) -> None:
    rec = read_recording(savemat(tmp_path / "r.mat", {"daq": named_swt(t=None)}), CMAP)
    _same(rec, t=None)
    assert "'Structure' variable 'daq'" in rec.kind


def test_array_forms(tmp_path: Path) -> None:
    """An n x C matrix with tout beside it; a Scope's n x (C + 1) [time, channels]; one vector per channel."""
    _same(read_recording(savemat(tmp_path / "a.mat", {"simout": RAW, "tout": T.reshape(-1, 1)}), CMAP))
    rec = read_recording(savemat(tmp_path / "s.mat", {"ScopeData": np.column_stack([T, RAW])}), CMAP)
    _same(rec)
    assert rec.time_origin == "variable 'ScopeData' column 1"
    rec = read_recording(savemat(tmp_path / "v.mat", {"t": T, **{n: RAW[:, j] for j, n in enumerate(NAMES)}}), CMAP)
    _same(rec)
    assert rec.time_origin == "variable 't'"
    _same(read_recording(savemat(tmp_path / "n.mat", {n: RAW[:, j] for j, n in enumerate(NAMES)}), CMAP), t=None)


def test_timeseries_converted_to_struct(tmp_path: Path) -> None:
    """ts = struct('Time', ts.Time, 'Data', ts.Data): one per channel (by the variable's name), or one n x C."""
    per = {n: {"Time": T.reshape(-1, 1), "Data": RAW[:, j:j + 1]} for j, n in enumerate(NAMES)}
    rec = read_recording(savemat(tmp_path / "p.mat", per), CMAP)
    _same(rec)
    assert "timeseries struct" in rec.kind
    _same(read_recording(savemat(tmp_path / "m.mat", {"yout": {"Time": T, "Data": RAW, "Name": "daq"}}), CMAP))


def test_a_plain_struct_of_named_fields(tmp_path: Path) -> None:
    rec = read_recording(savemat(tmp_path / "r.mat", {"test": {"t": T, **{n.upper(): RAW[:, j]
                                                                          for j, n in enumerate(NAMES)}}}), CMAP)
    _same(rec)  # names matched ignoring case; the struct's t is their time
    assert rec.time_origin == "variable 'test.t'"


def test_v73_as_matlab_writes_it_equals_v5(tmp_path: Path) -> None:
    rec = read_recording(save_v73(tmp_path / "r73.mat", {"daq": v73_swt()}), CMAP)
    _same(rec)
    assert rec.kind.startswith("MAT v7.3 'Structure With Time' variable 'daq'")
    rec = read_recording(save_v73(tmp_path / "n73.mat", {"daq": v73_swt(named=True)}), CMAP)  # a struct array
    _same(rec)
    assert rec.origins[10] == "variable 'daq.signals(11).values'"
    _same(read_recording(save_v73(tmp_path / "a73.mat", {"tout": T.reshape(-1, 1), "simout": RAW}), CMAP))


def test_matlab_timeseries_objects_are_refused_with_what_to_save(tmp_path: Path) -> None:
    for path in (save_v73(tmp_path / "ts73.mat", {"yout": Obj("timeseries")}),
                 mcos_v5(tmp_path / "ts5.mat", "yout", "timeseries")):
        with pytest.raises(DaqError, match=r"variable 'yout' = 'MATLAB timeseries object' .*only MATLAB can decode.*"
                                           r"'Save format' to 'Structure With Time'.*struct\('Time', yout.Time"):
            read_recording(path, CMAP)
    with pytest.raises(DaqError, match=r"variable 'logsout' = 'MATLAB Simulink.SimulationData.Dataset object'.*"
                                       r"Data Import/Export > Format to 'Structure with time'"):
        read_recording(save_v73(tmp_path / "ds.mat", {"logsout": Obj("Simulink.SimulationData.Dataset")}), CMAP)
    # a channel logged as its own timeseries is named even among readable ones
    with pytest.raises(DaqError, match=r"variable 'string_pot_2' = 'MATLAB timeseries object'"):
        read_recording(save_v73(tmp_path / "one.mat", {**{n: RAW[:, j:j + 1] for j, n in enumerate(NAMES)
                                                          if n != "string_pot_2"},
                                                       "string_pot_2": Obj("timeseries")}), CMAP)


def test_an_object_beside_readable_channels_is_left_out(tmp_path: Path) -> None:
    rec = read_recording(save_v73(tmp_path / "r.mat", {"daq": v73_swt(), "yout": Obj("timeseries")}), CMAP)
    _same(rec)
    assert "yout (timeseries object)" in rec.ignored


@pytest.mark.parametrize(("t0", "rate", "n"), [(0.0, 1024.0, 3073), (590.0, 4096.0, 8192), (9990.0, 1024.0, 4096),
                                               (0.0, 200.0, 2001)])
def test_a_time_column_printed_to_9_significant_digits_is_uniform(tmp_path: Path, t0: float, rate: float, n: int
                                                                    ) -> None:
    t = t0 + np.arange(n) / rate
    raw = np.random.default_rng(1).normal(size=(n, C))
    text = np.array(["%.9g" % x for x in t])  # noqa: UP031
    assert len({len(s) for s in text}) > 1 or t0 > 0  # really printed short
    rec = read_recording(write_csv(tmp_path / "r.csv", t, raw), CMAP)
    assert rec.rate_hz == rate  # the whole-Hz rate, not (n - 1)/span of the rounded stamps
    assert float(np.abs(rec.t - t).max()) <= 0.5 * 10.0 ** (np.floor(np.log10(t[-1])) - 8) * (1 + 1e-6)
    assert float(np.abs(rec.raw - raw).max()) <= 0.5e-6 + 1e-12


def test_tsv_and_semicolons_and_a_time_unit(tmp_path: Path) -> None:
    rec = read_recording(write_csv(tmp_path / "r.tsv", delim="\t"), CMAP)
    _same(rec, tol=0.5e-6 + 1e-12)
    assert rec.kind == "TSV (tab-delimited), channels by name"
    rec = read_recording(write_csv(tmp_path / "r.csv", delim=";", tname="Time [s]"), CMAP)
    _same(rec, tol=0.5e-6 + 1e-12)
    assert rec.time_origin == "column 'Time [s]'"
    _same(read_recording(write_csv(tmp_path / "n.csv", t=None), CMAP), t=None, tol=0.5e-6 + 1e-12)


def test_stamp_tolerance_is_one_printed_ulp_or_a_thousandth_of_the_step() -> None:
    eps = np.finfo(float).eps
    nine = Printed(decimals=12, digits=9)  # %.9g
    t = np.arange(2 ** 14) / 4096.0
    assert nine.ulp(t[-1]) == pytest.approx(1e-8, rel=1e-12)  # max|t| = 4 s: the 9th digit is 1e-8 s
    assert stamp_tolerance(t, nine) == pytest.approx(1e-3 / 4096.0, rel=1e-12)  # under the floor of 1e-3 dt
    assert stamp_tolerance(600.0 + t, nine) == pytest.approx(1e-6 + 8 * eps * (600 + t[-1]), rel=1e-12)
    assert stamp_tolerance(t, Printed(decimals=6, digits=7)) == pytest.approx(1e-6 + 8 * eps * t[-1], rel=1e-12)
    assert stamp_tolerance(t) == pytest.approx(1e-3 / 4096.0, rel=1e-12)  # binary: the floor
    assert stamp_tolerance(np.zeros(3)) == 0.0


# --- refusals -------------------------------------------------------------------------------------------

def test_a_missing_channel_is_named(tmp_path: Path) -> None:
    with pytest.raises(DaqError, match=r"channels\[3\] 'string_pot_2' = 'missing' \(.*r.mat\): the recording has no "
                                       r"variable, signal or column of that name .*found: variable 'daq.signals"):
        read_recording(savemat(tmp_path / "r.mat", {"daq": named_swt(skip="string_pot_2")}), CMAP)
    with pytest.raises(DaqError, match=r"channels\[3\] 'string_pot_2' = 'missing'"):
        read_recording(save_v73(tmp_path / "r73.mat", {"daq": v73_swt(named=True, skip="string_pot_2")}), CMAP)
    names = [n for n in NAMES if n != "accel_2_vert"]
    with pytest.raises(DaqError, match=r"channels\[10\] 'accel_2_vert' = 'missing' .*found: column 'table_lvdt'"):
        read_recording(write_csv(tmp_path / "r.csv", raw=RAW[:, :-1], names=names), CMAP)
    with pytest.raises(DaqError, match=r"channels\[0\] 'table_lvdt' = 'missing' .*no n x 11 matrix.*'simout' \(300 x 10\)"):
        read_recording(savemat(tmp_path / "m.mat", {"simout": RAW[:, :10]}), CMAP)


def test_unequal_lengths_are_named(tmp_path: Path) -> None:
    vals = [RAW[:, j:j + 1] if n != "accel_1_trans" else RAW[:-3, j:j + 1] for j, n in enumerate(NAMES)]
    with pytest.raises(DaqError, match=r"variable 'daq.signals\(7\).values' = '297 samples' .*channel 'accel_1_trans' "
                                       r"must have as many samples as channel 'table_lvdt' .*300.*unequal lengths"):
        read_recording(savemat(tmp_path / "r.mat", {"daq": swt(vals, NAMES)}), CMAP)
    with pytest.raises(DaqError, match=r"variable 'daq.time' = '299 stamps' .*one stamp per sample \(300"):
        read_recording(savemat(tmp_path / "t.mat", {"daq": swt([RAW], [""], t=T[:-1])}), CMAP)
    path = write_csv(tmp_path / "r.csv")
    lines = path.read_text().splitlines()
    lines[5] = lines[5].rsplit(",", 1)[0]  # row 5 lost its last field
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DaqError, match=r"row 5 \(line 6\) = .*has 11 fields, the header 12.*unequal length"):
        read_recording(path, CMAP)
    lines[5] = lines[6].rsplit(",", 1)[0] + ","  # an empty last field: the column ended
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DaqError, match=r"column 'accel_2_vert' row 5 \(line 6\) = '' .*is empty.*end before the others"):
        read_recording(path, CMAP)


def test_the_first_non_finite_row_is_named(tmp_path: Path) -> None:
    raw = RAW.copy()
    raw[56, 3], raw[80, 1] = np.nan, np.inf
    with pytest.raises(DaqError, match=r"variable 'daq.signals\(1\).values' column 4 row 57 = nan .*"
                                       r"channel 'string_pot_2': every sample must be finite"):
        read_recording(savemat(tmp_path / "r.mat", {"daq": swt([raw], [""])}), CMAP)
    with pytest.raises(DaqError, match=r"column 'string_pot_2' row 57 \(line 58\) = nan .*must be finite"):
        read_recording(write_csv(tmp_path / "r.csv", raw=raw), CMAP)
    raw[56, 3] = 0.0
    with pytest.raises(DaqError, match=r"column 'table_accel' row 81 \(line 82\) = inf"):
        read_recording(write_csv(tmp_path / "r.csv", raw=raw), CMAP)
    t = T.copy()
    t[9] = np.nan
    with pytest.raises(DaqError, match=r"variable 'daq.time' row 10 = nan .*every time stamp must be finite"):
        read_recording(savemat(tmp_path / "t.mat", {"daq": swt([RAW], [""], t=t)}), CMAP)
    path = write_csv(tmp_path / "x.csv")
    path.write_text(path.read_text().replace("\n0.0078125,", "\n0.0078125x,", 1))
    with pytest.raises(DaqError, match=r"column 'time' row 9 \(line 10\) = '0.0078125x' .*is not a number"):
        read_recording(path, CMAP)


def test_a_time_that_is_not_uniform_or_does_not_increase_is_named(tmp_path: Path) -> None:
    keep = np.r_[0:150, 151:N]  # sample 151 (row 151 in MATLAB's numbering) was lost
    with pytest.raises(DaqError, match=r"column 'time' row 151 \(line 152\) = 0.147.*time is not uniform: the step from "
                                       r"row 150 \(line 151\) is 0.00195312\d s, \+0.000973 s \(\+99.3 %\) off the mean "
                                       r"step 0.000979\d+ s \(the worst step; tolerance .*\); resample the record onto "
                                       r"a uniform step, or leave the time column out and give --rate"):
        read_recording(write_csv(tmp_path / "drop.csv", T[keep], RAW[keep]), CMAP)
    t = T.copy()
    t[100] = t[99]
    with pytest.raises(DaqError, match=r"variable 'daq.time' row 101 = .*time must increase: row 100 is"):
        read_recording(savemat(tmp_path / "rep.mat", {"daq": swt([RAW], [""], t=t)}), CMAP)
    t = T.copy()
    t[200] += 0.2 / RATE  # a stamp 20 % of a step late
    with pytest.raises(DaqError, match=r"variable 'daq.time' row 201 = .*not uniform"):
        read_recording(savemat(tmp_path / "jit.mat", {"daq": swt([RAW], [""], t=t)}), CMAP)
    with pytest.raises(DaqError, match=r"column 'time' row 23 \(line 24\) = 100.021 .*time must increase: row 22 "
                                       r"\(line 23\) is 100.021 \(a repeated stamp: .*too few digits\? Print more, or "
                                       r"leave the time column out and give --rate"):
        read_recording(write_csv(tmp_path / "coarse.csv", 100.0 + T, tfmt="%.6g"), CMAP)
    with pytest.raises(DaqError, match=r"column 'time' row 2 \(line 3\) = 200000.0 .*a repeated stamp"):
        read_recording(write_csv(tmp_path / "long.csv", 2e5 + np.arange(N) / 65536.0, tfmt="%.9g"), CMAP)
    with pytest.raises(DaqError, match=r"column 'time' = 'step 0.00097\d+ s' .*printed too coarsely to resolve the step "
                                       r".*1 ULP = 0.0001 s.*print it with more digits, or .*give --rate"):
        read_recording(write_csv(tmp_path / "few.csv", 10.0 + T, tfmt="%.4f"), CMAP)


def test_a_slow_drift_off_the_grid_is_refused() -> None:
    """Steps each within the tolerance, but a clock that changes rate midway ends off any uniform grid."""
    n = 20000
    steps = np.full(n - 1, 1.0 / RATE)
    steps[n // 2:] += 3e-9  # under the 4q = 2e-8 s step tolerance of stamps below 10 s
    t = np.concatenate([[0.0], np.cumsum(steps)])
    with pytest.raises(DaqError, match=r"time row \d+ = .* s off the grid t0 \+ \(row - 1\)/"):
        check_time(t, "time", "test")
    assert check_time(np.arange(n) / RATE, "time", "test")[0] == RATE


def test_bad_files_are_refused_in_one_line(tmp_path: Path) -> None:
    with pytest.raises(DaqError, match=r"recording = '.*nope.csv': no such file"):
        read_recording(tmp_path / "nope.csv", CMAP)
    (tmp_path / "x.mat").write_text("not a mat file")
    with pytest.raises(DaqError, match=r"recording = '.*x.mat': cannot be read as a MAT-file"):
        read_recording(tmp_path / "x.mat", CMAP)
    path = write_csv(tmp_path / "h.csv")
    path.write_text("\n".join(path.read_text().splitlines()[1:]))
    with pytest.raises(DaqError, match=r"line 1 = .*must be a header row naming the columns"):
        read_recording(path, CMAP)
    with pytest.raises(DaqError, match=r"column 3 \(line 1\) = 'table_lvdt' .*: is named twice \(also column 2\)"):
        read_recording(write_csv(tmp_path / "d.csv", raw=RAW[:, :2], names=["table_lvdt", "table_lvdt"]), CMAP)
    with pytest.raises(DaqError, match=r"channel 'table_lvdt' = \[.*'x.table_lvdt'.*\] .*: is found more than once"):
        read_recording(savemat(tmp_path / "two.mat", {"x": {"table_lvdt": RAW[:, 0]},
                                                      **{n: RAW[:, j] for j, n in enumerate(NAMES)}}), CMAP)
    with pytest.raises(DaqError, match=r"holds more than one n x 11 matrix"):
        read_recording(savemat(tmp_path / "mm.mat", {"a": RAW, "b": RAW}), CMAP)
    with pytest.raises(DaqError, match=r"column 'time' = '1 sample\(s\)' .*: a recording needs at least 2 samples"):
        read_recording(write_csv(tmp_path / "one.csv", T[:1], RAW[:1]), CMAP)
