"""``ris-twin live``'s Rerun viewer process: started here for ``--view spawn|web``, waited for at
the end of a run, stopped with it."""
from __future__ import annotations

import os
import time
from typing import Any

from ris_twin.nodes._procs import Child

__all__ = ["VIEW_END_WAIT_S", "start_view", "stop_view", "viewer_figures", "wait_for_view"]


def start_view(nodes: dict[str, dict[str, Any]], echo: Any) -> Any:
    """``--view spawn|web``: start the Rerun viewer here (so its address is printed) and give the viewer
    node its URL; the process (None for a URL or no view). A web viewer ends with this process."""
    mode = nodes["viewer"]["view"]
    if mode not in ("spawn", "web"):
        return None
    from ris_twin.nodes._procs import _death_signal_hook
    from ris_twin.viz.viewer_process import start_viewer
    from ris_twin.viz.rerun_scene import rerun_binary

    proc, url, say = start_viewer(mode, rerun_bin=rerun_binary(), preexec=_death_signal_hook(os.getpid()))
    nodes["viewer"]["view"] = url
    echo(say + ("" if mode == "spawn" else " (it stops with ris-twin live; --view-save keeps the stream)"))
    return proc


def stop_view(proc: Any) -> None:
    if proc is not None and "--serve-web" in proc.args and proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(5.0)
        except Exception:  # noqa: BLE001 - it is killed then
            proc.kill()


VIEW_END_WAIT_S = 20.0
"""At the end of a run with a Rerun view or file, the viewer is given this long (wall) to show the twin's
last rows and write its closing line: a viewer starved of CPU (nice +10 on a loaded machine) was seen
to be seconds behind the twin."""


def wait_for_view(viewer: Child | None, params: dict[str, Any], stop: Any, exe: Any) -> None:
    if viewer is None or not (params.get("view") or params.get("save")):
        return
    deadline = time.monotonic() + VIEW_END_WAIT_S
    while not stop.flag.is_set() and time.monotonic() < deadline and viewer.poll() is None \
            and "live view: " not in viewer.tail(40):
        exe.spin_once(timeout_sec=0.1)


def viewer_figures(viewer: Child, echo: Any) -> None:
    """Echo the viewer's last ``live view:`` line (what it showed and dropped), if it wrote one."""
    lines = [ln for ln in viewer.tail(40).splitlines() if "live view: " in ln and "frames" in ln]
    if lines:
        echo(lines[-1][lines[-1].index("live view: "):])
