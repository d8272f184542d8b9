"""A file that is not MCAP is refused as such (no advice to recover it); `bag recover` is advised only for an
MCAP cut short (magic there, footer missing)."""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from ris_twin.io import BagError, BagWriter, load_contract, open_bag, recover_bag
from ris_twin.io.errors import NotMcapError
from ris_twin.io.mcap_reader import check_mcap


def _small_bag(path: Path, n: int = 200) -> Path:
    c = load_contract()
    with BagWriter(path, c, chunk_size=4096) as w:
        for i in range(n):
            w.write_block("table_motion", c.topic("table_motion").columns, np.full((8, 5), float(i)),
                          10**9 + i * 10**6)
    return path


@pytest.mark.parametrize(("content", "what"), [
    (b"", r"is not an MCAP file \(empty, 0 bytes\)"),
    (b"hello, not mcap\n", r"is not an MCAP file \(16 bytes without the MCAP magic at the start\)"),
    (b"\x89MCA", r"is not an MCAP file \(4 bytes without the MCAP magic at the start\)"),
])
@pytest.mark.parametrize("strict", [True, False])
def test_open_bag_refuses_a_file_that_is_not_mcap(tmp_path: Path, content: bytes, what: str, strict: bool) -> None:
    p = tmp_path / "x.mcap"
    p.write_bytes(content)
    with pytest.raises(NotMcapError, match=rf"^file = '.*x\.mcap': {what}$"):
        open_bag(p, strict=strict)
    with pytest.raises(NotMcapError, match="recover") as no:
        raise NotMcapError(str(p), len(content), recovering=True)
    assert "bag recover" not in str(no.value)


def test_a_directory_with_a_non_mcap_file_is_refused(tmp_path: Path) -> None:
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "run_0.mcap").write_bytes(b"junk")
    with pytest.raises(NotMcapError, match=r"run_0\.mcap': is not an MCAP file"):
        open_bag(tmp_path / "run")


def test_recover_of_a_non_mcap_file_writes_nothing(tmp_path: Path) -> None:
    for content in (b"", b"plain text\n"):
        p = tmp_path / "x.mcap"
        p.write_bytes(content)
        with pytest.raises(NotMcapError, match=r"nothing recoverable: not an MCAP file"):
            recover_bag(p)
        assert not (tmp_path / "x.recovered.mcap").exists()


def test_check_mcap_accepts_an_mcap_cut_short_after_the_magic(tmp_path: Path) -> None:
    src = _small_bag(tmp_path / "ok.mcap")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(src.read_bytes()[:8])
    check_mcap(src)
    check_mcap(cut)  # the magic alone: an MCAP cut short, not "not MCAP"


def test_recover_is_advised_only_for_an_mcap_cut_short(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    src = _small_bag(tmp_path / "ok.mcap")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(src.read_bytes()[: len(src.read_bytes()) // 2])
    with open_bag(cut) as r, pytest.raises(BagError, match=r"runs past the end.*`ris-twin bag recover` keeps them"):
        list(r.read())
    with caplog.at_level(logging.WARNING), open_bag(cut, strict=False) as r:
        r.topics()
    assert "bag recover" in caplog.text


def test_a_damaged_record_in_a_complete_file_does_not_advise_recover(tmp_path: Path) -> None:
    src = _small_bag(tmp_path / "ok.mcap")
    with src.open("rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    data = bytearray(src.read_bytes())
    mid = chunks[len(chunks) // 2].chunk_start_offset + 9 + 60
    data[mid:mid + 32] = b"\x00" * 32
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with open_bag(bad) as r, pytest.raises(BagError, match=r"damaged record.*; the other records were read$") as e:
        list(r.read())
    assert "recover" not in str(e.value)
