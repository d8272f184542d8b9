"""Raw DAQ frames -> the contract's SI blocks through a channel map, streaming (:class:`Zeroing`) or
for a whole recording at once (:func:`convert_all`): the SI conversion of :mod:`ris_twin.daq.channel_map`
plus the zero of ``zero`` channels over the first ``zero_window_s`` (the thesis' "initial displacement
was subtracted", Ch. 2.3), holding the first samples until that zero is known."""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ris_twin.daq.errors import DaqError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike, NDArray

    from ris_twin.daq.channel_map import ChannelMap

__all__ = ["Zeroing", "convert_all"]


class Zeroing:
    """Streams raw frames through a map: SI conversion, the zero of ``zero`` channels over the first
    ``zero_window_s``, the contract's blocks. Samples arriving before the zero is known are held and
    come out with the first call after it is (or from :meth:`flush` when the run is shorter).

    Args:
        cmap: the channel map. direction_deg: the loading direction (for ``d_long``/``a_long``).
    """

    def __init__(self, cmap: ChannelMap, direction_deg: float) -> None:
        self.map = cmap
        self.direction_deg = float(direction_deg)
        self._zero_idx = np.array([c.index for c in cmap.channels if c.zero], dtype=np.intp)
        self._zero: NDArray[np.float64] | None = None if self._zero_idx.size else np.zeros(0)
        self._held_t: list[NDArray[np.float64]] = []
        self._held: list[NDArray[np.float64]] = []

    @property
    def zero(self) -> NDArray[np.float64] | None:
        """The SI zero of each ``zero`` channel (in map order), once known."""
        return self._zero

    @property
    def held(self) -> int:
        """Samples waiting for the zero."""
        return sum(h.shape[0] for h in self._held)

    def push(self, t: ArrayLike, raw: ArrayLike) -> dict[str, tuple[tuple[str, ...], NDArray[np.float64]]]:
        """Convert (n,) stamps and (n, C) raw frames; returns {} while the zero window fills."""
        si = self.map.to_si(raw)
        tt = np.asarray(t, dtype=np.float64).reshape(-1)
        if tt.shape[0] != si.shape[0]:
            raise DaqError("t", f"{tt.shape[0]} stamps", f"must be one per frame ({si.shape[0]})", self.map.source)
        if self._zero is None:
            self._held_t.append(tt)
            self._held.append(si)
            if self.held < self.map.zero_samples:
                return {}
            return self._release(self.map.zero_samples)
        return self._emit(tt, si)

    def flush(self) -> dict[str, tuple[tuple[str, ...], NDArray[np.float64]]]:
        """What is still held (zeroed over the samples there are); {} when nothing is."""
        return self._release(self.held) if self._zero is None and self.held else {}

    def _release(self, n_zero: int) -> dict[str, tuple[tuple[str, ...], NDArray[np.float64]]]:
        tt, si = np.concatenate(self._held_t), np.concatenate(self._held)
        self._held_t, self._held = [], []
        self._zero = si[:n_zero, self._zero_idx].mean(axis=0) if n_zero > 1 else si[0, self._zero_idx].copy()
        return self._emit(tt, si)

    def _emit(self, tt: NDArray[np.float64], si: NDArray[np.float64]
              ) -> dict[str, tuple[tuple[str, ...], NDArray[np.float64]]]:
        if self._zero_idx.size:
            si = si.copy()
            si[:, self._zero_idx] -= self._zero
        return self.map.streams(tt, si, self.direction_deg)


def convert_all(cmap: ChannelMap, t: ArrayLike, raw: ArrayLike, direction_deg: float
                ) -> dict[str, tuple[tuple[str, ...], NDArray[np.float64]]]:
    """A whole recording at once: the contract's streams of (n,) stamps and (n, C) raw frames."""
    z = Zeroing(cmap, direction_deg)
    out = z.push(t, raw)
    return out or z.flush()
