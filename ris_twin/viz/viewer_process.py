"""Where a live view goes: parse ``--view`` / ``--view-save`` (:func:`parse_view`), start a Rerun
viewer on free local ports (:func:`start_viewer`) and open the recording stream to it and/or a file
(:func:`open_stream`). The stream's content is :mod:`ris_twin.viz.live_stream`'s."""
from __future__ import annotations

import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import rerun as rr

from ris_twin.viz.errors import VizError

__all__ = ["ViewTarget", "free_port", "open_stream", "parse_view", "start_viewer"]


@dataclass(frozen=True, slots=True)
class ViewTarget:
    """Where the live stream goes: ``mode`` none | spawn | web | url (``url`` then), and/or ``save`` (.rrd)."""

    mode: str
    url: str = ""
    save: str = ""


def parse_view(view: str, save: str = "") -> ViewTarget:
    """``''`` (no viewer), ``spawn``, ``web`` or a viewer URL (``rerun+http://HOST:PORT/proxy``).

    Raises:
        VizError: anything else (naming the option), or a ``save`` path not ending in ``.rrd``.
    """
    v = view.strip()
    if save and not save.endswith(".rrd"):
        raise VizError("--view-save", save, "must be a path ending in .rrd")
    if v in ("", "none"):
        return ViewTarget("none", save=save)
    if v in ("spawn", "web"):
        return ViewTarget(v, save=save)
    if v.startswith(("rerun+http://", "rerun+https://", "rerun://")) and len(v.split("://", 1)[1]) > 0:
        return ViewTarget("url", v, save)
    raise VizError("--view", view, "must be spawn, web or a viewer URL rerun+http://HOST:PORT/proxy")


def free_port() -> int:
    """A free TCP port on 127.0.0.1 (bound then released)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_viewer(mode: str, *, rerun_bin: str, preexec: Any = None) -> tuple[subprocess.Popen[bytes], str, str]:
    """Start a Rerun viewer for a live view: ``spawn`` the native viewer (``rerun --port P``, detached: it
    stays open after the run), ``web`` a web viewer with its gRPC proxy (``rerun --serve-web``), both
    bound to 127.0.0.1 on free ports. Returns (process, gRPC URL to stream to, what to tell the user).

    Raises:
        VizError: the mode is neither, or the viewer did not start listening within 20 s.
    """
    import time

    grpc = free_port()
    if mode == "web":
        web = free_port()
        cmd = [rerun_bin, "--serve-web", "--bind", "127.0.0.1", "--port", str(grpc), "--web-viewer-port", str(web)]
        say = f"live view: open http://127.0.0.1:{web}/?url=rerun%2Bhttp://127.0.0.1:{grpc}/proxy in a browser"
    elif mode == "spawn":
        cmd = [rerun_bin, "--port", str(grpc), "--bind", "127.0.0.1", "--hide-welcome-screen"]
        say = f"live view: native Rerun viewer on rerun+http://127.0.0.1:{grpc}/proxy"
    else:
        raise VizError("--view", mode, "a viewer is started only for spawn or web")
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,  # noqa: S603
                            preexec_fn=preexec if mode == "web" else None,  # noqa: PLW1509 - prctl only
                            start_new_session=mode == "spawn")
    _wait_port(grpc, proc, time.monotonic() + 20.0)
    return proc, f"rerun+http://127.0.0.1:{grpc}/proxy", say


def open_stream(target: ViewTarget, recording_id: str, *, rerun_bin: str, preexec: Any = None
                ) -> tuple[rr.RecordingStream, subprocess.Popen[bytes] | None, str]:
    """The recording stream of a live view and the viewer process it started (or None).

    ``spawn`` / ``web`` start a viewer (:func:`start_viewer`), a URL connects to a running one,
    ``save`` adds a file sink (both at once are fine). Returns (stream, process, what to tell the user).
    """
    rec = rr.RecordingStream("ris_twin", recording_id=recording_id)
    sinks: list[Any] = []
    proc: subprocess.Popen[bytes] | None = None
    say = ""
    if target.mode in ("spawn", "web"):
        proc, url, say = start_viewer(target.mode, rerun_bin=rerun_bin, preexec=preexec)
        sinks.append(rr.GrpcSink(url))
    elif target.mode == "url":
        sinks.append(rr.GrpcSink(target.url))
        say = f"live view: streaming to {target.url}"
    if target.save:
        Path(target.save).parent.mkdir(parents=True, exist_ok=True)
        sinks.append(rr.FileSink(target.save))
        say = (say + "; " if say else "live view: ") + f"saving the stream to {target.save}"
    if sinks:
        rec.set_sinks(*sinks)
    return rec, proc, say


def _wait_port(port: int, proc: subprocess.Popen[bytes], deadline: float) -> None:
    import socket
    import time

    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise VizError("--view", f"rerun exited with code {proc.returncode}", "the viewer did not start")
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    raise VizError("--view", f"port {port}", "the viewer did not listen within 20 s")
