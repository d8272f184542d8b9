"""Replay check: re-run the engine on recorded inputs and compare with the recorded twin outputs."""
from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING

import numpy as np

from ris_twin.twin.blocks import InputBlock
from ris_twin.twin.engine import TwinEngine
from ris_twin.twin.errors import TwinError

if TYPE_CHECKING:
    from collections.abc import Iterable

    from numpy.typing import ArrayLike

    from ris_twin.twin.config import TwinConfig

__all__ = ["replay_check", "replay_outputs"]

_log = logging.getLogger(__name__)


def _blocks(inputs: Iterable[InputBlock] | ArrayLike, block_size: int) -> Iterable[InputBlock]:
    if isinstance(inputs, np.ndarray) or (isinstance(inputs, (list, tuple)) and inputs
                                          and not isinstance(inputs[0], InputBlock)):
        arr = np.asarray(inputs, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] not in (5, 8, 12):  # noqa: PLR2004
            raise TwinError("replay_check(inputs)", arr.shape,
                            "must be InputBlocks or a (k, 5) array [t, d_x, d_y, a_x, a_y] "
                            "(+ dl_1..dl_3, + 4 platform accel channels)")
        sp = arr[:, 5:8] if arr.shape[1] >= 8 else None  # noqa: PLR2004
        pa = arr[:, 8:12] if arr.shape[1] == 12 else None  # noqa: PLR2004
        return [InputBlock(arr[i:i + block_size, 0], arr[i:i + block_size, 1:3], arr[i:i + block_size, 3:5],
                           None if sp is None else sp[i:i + block_size], None if pa is None else pa[i:i + block_size])
                for i in range(0, arr.shape[0], block_size)]
    return inputs  # type: ignore[return-value]


def replay_outputs(cfg: TwinConfig, inputs: Iterable[InputBlock] | ArrayLike, *, block_size: int = 4096
                   ) -> np.ndarray:
    """Run a fresh engine over ``inputs`` and return the stacked block rows (k, c) (``block_array``)."""
    eng = TwinEngine(cfg)
    rows = [out.block_array() for out in (eng.process(b) for b in _blocks(inputs, block_size))]
    return np.vstack(rows) if rows else np.empty((0, len(eng.columns())))


def replay_check(cfg: TwinConfig, inputs: Iterable[InputBlock] | ArrayLike, recorded: ArrayLike, *,
                 block_size: int = 4096) -> float:
    """Max |replayed - recorded| over every row and column of the twin block (0.0 for a perfect replay).

    Args:
        cfg: the twin configuration of the recorded run.
        inputs: the recorded input blocks, or a (k, 5|8|12) array [t, d_x, d_y, a_x, a_y, (dl_1..3),
            (4 platform accelerometer channels)] of the recorded samples.
        recorded: (k, c) recorded ``/ris/twin/block`` rows in ``TwinEngine.columns()`` order.
        block_size: block size of the replay when ``inputs`` is an array (the result must not depend
            on it).

    Returns:
        The max absolute difference; ``inf`` if the rows or columns do not match (logged).
    """
    rec = np.asarray(recorded, dtype=np.float64)
    rep = replay_outputs(cfg, inputs, block_size=block_size)
    if rec.shape != rep.shape:
        _log.warning("replay: recorded shape %s != replayed shape %s", rec.shape, rep.shape)
        return math.inf
    if rep.size == 0:
        return 0.0
    diff = np.abs(rep - rec)
    diff[np.isnan(rep) & np.isnan(rec)] = 0.0
    return float(np.nanmax(np.where(np.isnan(diff), np.inf, diff)))
