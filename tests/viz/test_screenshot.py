"""The screenshot is not blank: the committed docs/img/screenshot.png always, a live one when Xvfb and a
Vulkan driver exist (tools/screenshot.sh; ~30-60 s)."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from ris_twin.viz import bag_to_rrd

ROOT = Path(__file__).resolve().parents[2]
SHOT = ROOT / "docs" / "img" / "screenshot.png"


def assert_not_blank(png: Path) -> None:
    import matplotlib.image as mpimg

    img = mpimg.imread(str(png))[..., :3]
    assert img.shape[0] >= 400 and img.shape[1] >= 600, img.shape  # noqa: PT018
    assert float(img.std()) > 0.05, "almost uniform image"
    q = np.round(img[::4, ::4] * 15).reshape(-1, 3)
    colours = {tuple(c) for c in np.unique(q, axis=0)}
    assert len(colours) > 40, f"only {len(colours)} distinct colours"
    bg = np.median(q, axis=0)
    assert float(np.mean(np.abs(q - bg).sum(axis=1) > 2)) > 0.05, "less than 5 % of the pixels differ from the background"


def test_committed_screenshot_is_not_blank() -> None:
    assert SHOT.is_file(), "docs/img/screenshot.png is missing (make screenshot)"
    assert_not_blank(SHOT)


def _can_screenshot() -> bool:
    return shutil.which("Xvfb") is not None and any(Path("/usr/share/vulkan/icd.d").glob("lvp_icd*.json"))


@pytest.mark.skipif(not _can_screenshot(), reason="no Xvfb / lavapipe here: the committed screenshot is checked instead")
def test_live_screenshot_is_not_blank(eq_bag: Path, tmp_path: Path) -> None:
    import subprocess

    rrd = bag_to_rrd(eq_bag, tmp_path / "eq.rrd").rrd_path
    out = tmp_path / "shot.png"
    res = subprocess.run([str(ROOT / "tools" / "screenshot.sh"), str(rrd), str(out), "1280x720"],
                         capture_output=True, text=True, timeout=240)
    assert res.returncode == 0, res.stderr[-2000:]
    assert_not_blank(out)


def test_blank_check_rejects_an_empty_viewer(tmp_path: Path) -> None:
    import matplotlib.image as mpimg

    img = np.zeros((450, 800, 3))
    img[:30] = 0.1  # a top bar on the dark viewer background
    mpimg.imsave(tmp_path / "blank.png", img)
    with pytest.raises(AssertionError):
        assert_not_blank(tmp_path / "blank.png")
