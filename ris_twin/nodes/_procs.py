"""Child node processes of the live runner: start with a params file, stop with SIGINT -> SIGTERM -> SIGKILL."""
from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import yaml

__all__ = ["Child", "live_env"]


def live_env() -> dict[str, str]:
    """The children's environment: ROS_DOMAIN_ID kept from ours (else a random one in 100-199),
    discovery on this host only."""
    env = dict(os.environ)
    env.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(100, 199)))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


def write_params(path: Path, node: str, params: dict[str, Any]) -> Path:
    """A ROS 2 parameters file for one node."""
    path.write_text(yaml.safe_dump({node: {"ros__parameters": params}}, sort_keys=False), encoding="utf-8")
    return path


class Child:
    """One node process (``python -m ris_twin.nodes.<module>``), its output in ``log``."""

    def __init__(self, module: str, params_file: Path, log: Path, env: dict[str, str]) -> None:
        self.module, self.log = module, log
        self._out = log.open("wb")
        cmd = [sys.executable, "-m", f"ris_twin.nodes.{module}", "--ros-args", "--params-file", str(params_file)]
        self.proc = subprocess.Popen(cmd, env=env, stdout=self._out, stderr=subprocess.STDOUT,
                                     start_new_session=True)

    def poll(self) -> int | None:
        """Exit code, or None while running."""
        return self.proc.poll()

    def stop(self, timeout: float = 5.0) -> int:
        """SIGINT; SIGTERM after ``timeout``; SIGKILL after another ``timeout``. The exit code."""
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if self.proc.poll() is not None:
                break
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                continue
        code = self.proc.wait()
        self._out.close()
        return code

    def tail(self, n: int = 15) -> str:
        """The last lines of the log."""
        try:
            return "\n".join(self.log.read_text(encoding="utf-8", errors="replace").splitlines()[-n:])
        except OSError:
            return ""
