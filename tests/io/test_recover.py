"""Recovery of a bag whose writer was killed with SIGKILL mid-run, and of truncated copies."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from ris_twin.io import BagError, BagWriter, load_contract, open_bag, recover_bag

HERE = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def killed_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int]:
    """A bag directory from a writer killed with SIGKILL after ~3 s; returns (path, kill time ns)."""
    bag = tmp_path_factory.mktemp("killed") / "run"
    proc = subprocess.Popen([sys.executable, str(HERE / "_killed_writer.py"), str(bag)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "started"
    time.sleep(3.0)
    t_kill = time.time_ns()
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    return bag, t_kill


def test_killed_file_reads_partially_then_raises(killed_bag: tuple[Path, int]) -> None:
    bag, _ = killed_bag
    assert not (bag / "metadata.yaml").exists()
    with open_bag(bag) as r:
        got = []
        with pytest.raises(BagError, match=r"offset = \d+ \(.*run_0\.mcap\): (file ends without a footer|record .* runs past the end)"):
            got.extend(t for t, _, _ in r.read())
        assert len(got) > 1000
    with open_bag(bag, strict=False) as r:
        assert r.topics()["/ris/table/motion"].count == sum(1 for t, _, _ in r.read() if t == "/ris/table/motion")


def test_recover_after_sigkill(killed_bag: tuple[Path, int], tmp_path: Path) -> None:
    bag, t_kill = killed_bag
    rep = recover_bag(bag, tmp_path / "fixed")
    assert not rep.was_complete
    assert rep.end_ns is not None and rep.start_ns is not None
    assert (t_kill - rep.end_ns) / 1e9 <= 1.0, rep.summary()
    assert (rep.end_ns - rep.start_ns) / 1e9 >= 1.5
    n = rep.per_topic["/ris/table/motion"]
    assert rep.messages == n + rep.per_topic["/ris/test_info"]
    # ours: indexed, complete, counts and values
    with open_bag(rep.dst) as r:
        assert r.topics()["/ris/table/motion"].count == n
        cols, a = r.read_blocks("/ris/table/motion")
        assert a.shape == (4 * n, 5)
        np.testing.assert_array_equal(a[::4, 0], np.arange(n, dtype=float))
    # rosbags, independently (directory with metadata.yaml, and the bare file)
    for paths in ([rep.dst], [rep.dst / "fixed_0.mcap"]):
        with AnyReader(paths) as ar:
            counts = {c.topic: c.msgcount for c in ar.connections}
            assert counts["/ris/table/motion"] == n
            seen = sum(1 for _ in ar.messages())
            assert seen == rep.messages
    assert "recovered" in rep.summary()
    with pytest.raises(BagError, match=r"dst = .*already exists"):
        recover_bag(bag, rep.dst)


def _small_bag(path: Path, n: int = 200) -> Path:
    c = load_contract()
    with BagWriter(path, c, chunk_size=4096) as w:
        for i in range(n):
            w.write_block("table_motion", c.topic("table_motion").columns, np.full((8, 5), float(i)), 10**9 + i * 10**6)
    return path


@pytest.mark.parametrize("keep", [0.2, 0.4, 0.55])
def test_truncated_copy(tmp_path: Path, keep: float) -> None:
    src = _small_bag(tmp_path / "ok.mcap")
    data = src.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * keep)])
    with open_bag(cut) as r, pytest.raises(BagError, match=r"offset = \d+ \(.*cut\.mcap\): record .* runs past the end"):
        list(r.read())
    rep = recover_bag(cut)
    assert rep.dst == tmp_path / "cut.recovered.mcap"
    assert 0 < rep.messages < 200
    assert rep.lost_bytes > 0
    with open_bag(rep.dst) as r:
        cols, a = r.read_blocks("/ris/table/motion")
    np.testing.assert_array_equal(a[::8, 0], np.arange(rep.messages, dtype=float))


def test_corrupt_middle_chunk_is_skipped(tmp_path: Path) -> None:
    src = _small_bag(tmp_path / "ok.mcap")
    with src.open("rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    data = bytearray(src.read_bytes())
    mid = chunks[len(chunks) // 2].chunk_start_offset + 9 + 60  # inside the compressed records
    data[mid : mid + 32] = b"\x00" * 32
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with open_bag(bad, strict=False) as r:
        n = sum(1 for _ in r.read())
    assert 150 < n < 200
    with open_bag(bad) as r, pytest.raises(BagError, match=r"offset = \d+ \(.*bad\.mcap\): damaged record"):
        list(r.read())


def test_recover_rejects_non_mcap(tmp_path: Path) -> None:
    p = tmp_path / "x.mcap"
    p.write_bytes(b"hello world, not mcap")
    with pytest.raises(BagError, match=r"nothing recoverable: not an MCAP file"):
        recover_bag(p)
    with pytest.raises(BagError, match=r"no such bag file or directory"):
        recover_bag(tmp_path / "nope.mcap")
