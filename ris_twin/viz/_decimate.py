"""Peak-preserving decimation (NumPy only: used by the Rerun series and the report's figures)."""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from numpy.typing import NDArray

__all__ = ["decimate", "peak_indices"]


def peak_indices(v: NDArray[np.float64], stride: int) -> NDArray[np.int64]:
    """Index of the largest |v| in every whole group of ``stride`` samples."""
    m = v.size // stride * stride
    return np.argmax(np.abs(v[:m]).reshape(-1, stride), axis=1) + np.arange(0, m, stride)


def decimate(t: NDArray[np.float64], v: NDArray[np.float64], stride: int
             ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Peak-preserving decimation: of every ``stride`` consecutive samples keep the one of largest |v|
    (so peaks, impacts and lip crossings survive); NaNs are dropped first; a series shorter than
    two groups is kept whole. :class:`ris_twin.viz._series.SeriesSink` gives the same samples window by window."""
    ok = np.isfinite(v)
    if not ok.all():
        t, v = t[ok], v[ok]
    if stride <= 1 or v.size < 2 * stride:
        return t, v
    idx = peak_indices(v, stride)
    m = idx.size * stride
    if m < v.size:
        idx = np.append(idx, m + int(np.argmax(np.abs(v[m:]))))
    return t[idx], v[idx]
