"""Errors of ris_twin.motion."""
from __future__ import annotations

from ris_twin.errors import RisTwinError, RisTwinWarning

__all__ = ["MotionError", "MotionWarning"]


class MotionError(RisTwinError):
    """A ground motion, motion file or motion option is invalid.

    ``field`` names the parameter (``pulse.disp``, ``GroundMotion.dt``), the option
    (``--motion``) or the file line (``line 7``); ``source`` names the file or option.
    """


class MotionWarning(RisTwinWarning):
    """A ground motion that reads but looks wrong, e.g. a peak implausible for the unit its header names."""
