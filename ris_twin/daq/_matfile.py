"""MAT-files as plain Python: v4/v5/v7 with ``scipy.io.loadmat``, v7.3 (HDF5) with ``h5py``.

:func:`load_mat` returns ``{variable: value}`` with every value one of:

* a numeric ``ndarray`` in MATLAB's shape (2-D at least: an n x 1 column stays (n, 1); v7.3's
  transposed datasets are transposed back);
* ``str`` (a char array);
* ``dict`` (a 1 x 1 struct: field -> value) or ``list[dict]`` (a struct array, in MATLAB's linear
  order: ``signals(1)``, ``signals(2)``, ...);
* ``list`` (a cell array, linear order);
* :class:`Opaque`: an object neither reader can decode (MATLAB class objects such as ``timeseries``
  or ``Simulink.SimulationData.Dataset``, function handles): its class is kept for the message.

v7.3 layout (MATLAB's, as h5py sees it): a 512-byte user block, then one HDF5 object per variable
carrying a ``MATLAB_class`` attribute; numeric and char arrays are datasets with the dimensions
reversed; a struct is a group; a struct array's fields and a cell's elements are datasets of object
references into ``#refs#``; an empty array has ``MATLAB_empty`` and holds its dimensions; a class
object has ``MATLAB_object_decode`` and holds uint32 references into ``#subsystem#``.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ris_twin.daq.errors import DaqError

__all__ = ["Opaque", "load_mat", "mat_version"]

_NUMERIC = {"double", "single", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "logical"}


@dataclass(frozen=True, slots=True)
class Opaque:
    """An object a reader cannot decode: its MATLAB class (``timeseries``, ``function_handle``, ...)."""

    cls: str


def mat_version(path: Path) -> str:
    """``'7.3'`` for an HDF5 MAT-file, ``'5'`` for a v5/v7 one (text header), else ``'4'``.

    Raises:
        DaqError: the file cannot be read.
    """
    try:
        with path.open("rb") as fh:
            head = fh.read(128)
            fh.seek(512)
            hdf5 = fh.read(8) == b"\x89HDF\r\n\x1a\n"
    except OSError as exc:
        raise DaqError("recording", str(path), f"cannot be read ({exc.strerror or exc})") from None
    if hdf5 or head.startswith(b"\x89HDF"):
        return "7.3"
    return "5" if head[:6] == b"MATLAB" else "4"  # v4 has no header: scipy tells if it is one


def load_mat(path: Path) -> tuple[str, dict[str, Any]]:
    """(version, variables) of a MAT-file.

    Raises:
        DaqError: not a MAT-file, or one the reader cannot parse (the reader's reason in one line).
    """
    version = mat_version(path)
    return version, (_load_h5(path) if version == "7.3" else _load_v5(path))


# --- v4/v5/v7: scipy ------------------------------------------------------------------------------------

def _load_v5(path: Path) -> dict[str, Any]:
    import warnings

    import scipy.io as sio
    from scipy.io.matlab import MatlabFunction, MatlabOpaque

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            raw = sio.loadmat(str(path), struct_as_record=False, squeeze_me=False, chars_as_strings=True)
    except Exception as exc:  # noqa: BLE001 - whatever scipy raises on a damaged file (MatReadError, ValueError, ...)
        raise DaqError("recording", str(path), f"cannot be read as a MAT-file ({_first_line(exc)})") from None
    out: dict[str, Any] = {}
    for name, value in raw.items():
        if name.startswith("__"):
            continue
        if isinstance(value, MatlabOpaque):  # the variable's name is the opaque record's first string
            for rec in np.asarray(value).reshape(-1):
                out[_text(rec["s0"]) or name] = Opaque(_text(rec["s2"]) or "object")
            continue
        if isinstance(value, MatlabFunction):
            out[name] = Opaque("function_handle")
            continue
        out[name] = _from_scipy(value)
    return out


def _text(b: Any) -> str:
    return b.decode("latin1") if isinstance(b, bytes) else str(b) if b is not None else ""


def _from_scipy(v: Any) -> Any:
    from scipy.io.matlab import MatlabFunction, MatlabOpaque, mat_struct

    if isinstance(v, mat_struct):
        return {f: _from_scipy(getattr(v, f)) for f in v._fieldnames}
    if isinstance(v, MatlabOpaque):
        recs = np.asarray(v).reshape(-1)
        return Opaque(_text(recs[0]["s2"]) if recs.size else "object")
    if isinstance(v, MatlabFunction):
        return Opaque("function_handle")
    if not isinstance(v, np.ndarray):
        return v
    if v.dtype.kind == "U":
        return "\n".join("".join(r) for r in np.atleast_1d(v).reshape(v.shape[0] if v.ndim else 1, -1)) \
            if v.size else ""
    if v.dtype == object:
        items = [_from_scipy(x) for x in v.reshape(-1, order="F")]
        if items and all(isinstance(x, dict) for x in items) and any(isinstance(x, mat_struct)
                                                                      for x in v.reshape(-1)):
            return items[0] if len(items) == 1 else items
        return items
    if v.dtype.names:  # a record array (struct_as_record): not produced with our options
        return Opaque("record")
    return v


# --- v7.3: h5py -----------------------------------------------------------------------------------------

def _load_h5(path: Path) -> dict[str, Any]:
    try:
        import h5py
    except ImportError:
        raise DaqError("recording", str(path), "is a MAT-file v7.3 (HDF5): reading it needs h5py "
                       "(pip install h5py, in requirements.txt)") from None
    try:
        with h5py.File(path, "r") as f:
            return {name: _from_h5(f, f[name]) for name in f if not name.startswith("#")}
    except Exception as exc:  # noqa: BLE001 - whatever h5py raises on a damaged file
        raise DaqError("recording", str(path), f"cannot be read as a MAT-file v7.3 ({_first_line(exc)})") from None


def _attr(obj: Any, key: str) -> str:
    v = obj.attrs.get(key)
    if v is None:
        return ""
    return v.decode("latin1") if isinstance(v, bytes) else str(v.item() if hasattr(v, "item") else v)


def _from_h5(f: Any, obj: Any) -> Any:
    import h5py

    cls = _attr(obj, "MATLAB_class")
    if "MATLAB_object_decode" in obj.attrs or cls in ("function_handle",):
        return Opaque(cls or "object")
    if isinstance(obj, h5py.Group):
        if cls not in ("struct", ""):
            return Opaque(cls)
        if "MATLAB_sparse" in obj.attrs:
            return Opaque("sparse")
        fields = [k for k in obj if not k.startswith("#")]
        refs = {k: obj[k] for k in fields if isinstance(obj[k], h5py.Dataset)
                and obj[k].dtype == h5py.ref_dtype and _attr(obj[k], "MATLAB_class") != "cell"}
        if refs and len(refs) == len(fields):  # a struct array: each field holds one reference per element
            n = next(iter(refs.values())).size
            cols = {k: np.asarray(ds[()]).reshape(-1) for k, ds in refs.items()}  # = MATLAB's linear order
            return [{k: _from_h5(f, f[cols[k][i]]) for k in fields} for i in range(n)]
        return {k: _from_h5(f, obj[k]) for k in fields}
    if "MATLAB_empty" in obj.attrs and int(np.asarray(obj.attrs["MATLAB_empty"]).reshape(-1)[0]):
        return "" if cls == "char" else np.zeros((0, 0))
    data = obj[()]
    if obj.dtype == h5py.ref_dtype:  # a cell array
        return [_from_h5(f, f[r]) for r in np.asarray(data).reshape(-1)]  # HDF5's C order = MATLAB's linear order
    arr = np.asarray(data).T
    if cls == "char":
        rows = np.atleast_2d(arr)
        return "\n".join("".join(chr(int(c)) for c in r) for r in rows)
    if cls and cls not in _NUMERIC:
        return Opaque(cls)
    return np.atleast_2d(arr) if arr.ndim < 2 else arr


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__
