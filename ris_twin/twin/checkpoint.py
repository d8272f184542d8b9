"""Checkpoints of the live twin's state, so that a restarted twin resumes instead of starting from rest.

A checkpoint is everything the real-time stepper needs to go on bit for bit (the eq 5.2 state, the
stamp and table acceleration of the last accepted sample) plus what ties it to one run: the run id
of ``/ris/test_info``, the number of samples integrated, the twin instance that wrote it and the wall
time. The twin node writes it before every published batch (a few hundred bytes, written to a temporary
file and renamed over the old one, so a twin killed mid-write leaves the previous checkpoint whole;
no fsync: the page cache outlives a killed process, and a power cut loses the test anyway) and at
the end of a run with ``ended = True`` (a finished run is never resumed).

Floats are written with ``repr`` (shortest round-trip), so a resumed state equals the saved one
exactly. ROS-free.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ris_twin.twin.errors import TwinError

__all__ = ["KIND", "Checkpoint", "checkpoint_dir", "checkpoint_path", "load_checkpoint", "save_checkpoint"]

KIND = "ris_twin/twin_checkpoint"


@dataclass(frozen=True, slots=True)
class Checkpoint:
    """The twin's state after the sample at ``t``.

    Attributes:
        run_id: the run it belongs to.
        t: stamp of the last accepted sample (s).
        ag: (2,) table acceleration at ``t`` (m/s^2).
        state: (6 + 2n,) eq 5.2 state at ``t``.
        n_samples: output rows produced so far in the run.
        n_states: len(state), checked against the platform on resume.
        instance: the twin instance that wrote it.
        wall_time: time.time() when written (s).
        ended: the run ended (end marker seen): not to be resumed.
    """

    run_id: str
    t: float
    ag: NDArray[np.float64]
    state: NDArray[np.float64]
    n_samples: int
    instance: str = ""
    wall_time: float = 0.0
    ended: bool = False

    @property
    def n_states(self) -> int:
        """Length of the state vector."""
        return int(self.state.shape[0])

    def to_json(self) -> str:
        """The JSON text (floats exact)."""
        doc: dict[str, Any] = {"kind": KIND, "version": 1, "run_id": self.run_id, "t": float(self.t),
                               "ag": [float(x) for x in self.ag], "state": [float(x) for x in self.state],
                               "n_samples": int(self.n_samples), "instance": self.instance,
                               "wall_time": float(self.wall_time), "ended": bool(self.ended)}
        return json.dumps(doc)

    @classmethod
    def from_json(cls, text: str, source: str = "checkpoint") -> Checkpoint:
        """Parse :meth:`to_json` text.

        Raises:
            TwinError: not a checkpoint, or a field missing, of the wrong shape or not finite.
        """
        try:
            doc = json.loads(text)
        except ValueError as exc:
            raise TwinError("checkpoint", text[:40], f"is not JSON ({exc})", source) from None
        if not isinstance(doc, dict) or doc.get("kind") != KIND:
            raise TwinError("checkpoint.kind", doc.get("kind") if isinstance(doc, dict) else type(doc).__name__,
                            f"must be {KIND!r}", source)
        try:
            state = np.array(doc["state"], dtype=np.float64)
            ag = np.array(doc["ag"], dtype=np.float64)
            t = float(doc["t"])
            ck = cls(run_id=str(doc["run_id"]), t=t, ag=ag, state=state, n_samples=int(doc["n_samples"]),
                     instance=str(doc.get("instance", "")), wall_time=float(doc.get("wall_time", 0.0)),
                     ended=bool(doc.get("ended", False)))
        except (KeyError, TypeError, ValueError) as exc:
            raise TwinError("checkpoint", str(exc), "needs run_id, t, ag (2), state (6 + 2n), n_samples",
                            source) from None
        if ag.shape != (2,) or state.ndim != 1 or state.shape[0] < 8 or (state.shape[0] - 6) % 2:  # noqa: PLR2004
            raise TwinError("checkpoint.state", state.shape, "must be 6 + 2n values and ag 2 values", source)
        if not (math.isfinite(t) and np.isfinite(state).all() and np.isfinite(ag).all()):
            raise TwinError("checkpoint", "NaN/inf", "t, ag and state must be finite", source)
        return ck


def checkpoint_dir(folder: str = "") -> Path:
    """Where checkpoints live: ``folder`` if given, else ``$XDG_STATE_HOME/ris_twin/checkpoints``
    (``~/.local/state/ris_twin/checkpoints``): kept across reboots, per user, writable."""
    if folder:
        return Path(folder).expanduser()
    base = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(base) / "ris_twin" / "checkpoints"


def checkpoint_path(folder: Path, run_id: str) -> Path:
    """The checkpoint file of one run."""
    safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in run_id) or "no-run"
    return folder / f"{safe}.json"


def save_checkpoint(folder: Path, ck: Checkpoint) -> Path:
    """Write ``ck`` atomically (temporary file + rename). Returns the path.

    Raises:
        OSError: the folder cannot be created or written.
    """
    folder.mkdir(parents=True, exist_ok=True)
    path = checkpoint_path(folder, ck.run_id)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(ck.to_json(), encoding="utf-8")
    os.replace(tmp, path)
    return path


def load_checkpoint(folder: Path, run_id: str, n_states: int) -> Checkpoint | None:
    """The checkpoint of ``run_id`` if there is a usable one (same run, same state size, not ended).

    Raises:
        TwinError: the file exists but is damaged (the caller reports it and starts without it).
    """
    path = checkpoint_path(folder, run_id)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise TwinError("checkpoint", str(path), f"cannot be read ({exc})") from None
    ck = Checkpoint.from_json(text, source=str(path))
    if ck.run_id != run_id or ck.ended:
        return None
    if ck.n_states != n_states:
        raise TwinError("checkpoint.state", ck.n_states, f"must have {n_states} values for this platform", str(path))
    return ck

