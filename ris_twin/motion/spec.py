"""The ``--motion`` option: ``pulse``, ``pulse:disp=0.15,vel=0.75``, ``verteq2``, ``file:PATH``."""
from __future__ import annotations

import math

from ris_twin.motion.errors import MotionError
from ris_twin.motion.ground_motion import GroundMotion
from ris_twin.motion.pulse import pulse
from ris_twin.motion.records import load_record
from ris_twin.motion.synthetic import verteq2

__all__ = ["load_motion"]

OPTION = "--motion"
_PULSE_KEYS = {"disp": "disp", "vel": "vel", "ramp": "ramp_time", "ramp_time": "ramp_time",
               "duration": "duration", "start": "start"}
_FORMS = "'pulse', 'pulse:disp=0.15,vel=0.75', 'verteq2' or 'file:PATH' (.AT2 or .csv)"


def _pulse_args(spec: str, body: str) -> dict[str, float]:
    args: dict[str, float] = {}
    for item in body.split(","):
        key, sep, text = (s.strip() for s in item.partition("="))
        if not sep or key not in _PULSE_KEYS:
            keys = ", ".join(sorted(_PULSE_KEYS))
            raise MotionError(OPTION, spec, f"unknown pulse setting {item.strip()!r}; use "
                              f"key=value with keys {keys}")
        try:
            val = float(text)
        except ValueError:
            val = math.nan
        if not math.isfinite(val):
            raise MotionError(OPTION, spec, f"pulse setting {key!r} must be a finite number")
        if _PULSE_KEYS[key] in args:
            raise MotionError(OPTION, spec, f"pulse setting {key!r} given twice")
        args[_PULSE_KEYS[key]] = val
    return args


def load_motion(spec: str, *, dt_pulse: float | None = None) -> GroundMotion:
    """The ground motion named by a ``--motion`` value.

    Args:
        spec: ``pulse``; ``pulse:key=value,...`` with keys disp [m], vel [m/s], ramp (or ramp_time)
            [s], duration [s], start [s]; ``verteq2`` (the shipped Zone 4 record); ``file:PATH``.
        dt_pulse: sample interval of a pulse [s] (``None``: the pulse default, 1/1024 s).

    Raises:
        MotionError: an unknown form or key, a bad value, or a bad file (names ``--motion``).
    """
    text = spec.strip()
    head, sep, body = text.partition(":")
    head = head.strip().lower()
    if head == "pulse":
        args = _pulse_args(spec, body) if sep else {}
        if dt_pulse is not None:
            args["dt"] = dt_pulse
        try:
            return pulse(**args)
        except MotionError as exc:
            raise MotionError(exc.field, exc.value, exc.rule, f"{OPTION} {spec}") from None
    if head == "verteq2" and not sep:
        return verteq2()
    if head == "file" and body.strip():
        try:
            return load_record(body.strip())
        except MotionError as exc:
            where = f"{exc.source}, {OPTION}" if exc.source else f"{OPTION} {spec}"
            raise MotionError(exc.field, exc.value, exc.rule, where) from None
    raise MotionError(OPTION, spec, f"must be {_FORMS}")
