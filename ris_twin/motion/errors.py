"""Errors of ris_twin.motion."""
from __future__ import annotations

from ris_twin.errors import RisTwinError

__all__ = ["MotionError"]


class MotionError(RisTwinError):
    """A ground motion, motion file or motion option is invalid.

    ``field`` names the parameter (``pulse.disp``, ``GroundMotion.dt``), the option
    (``--motion``) or the file line (``line 7``); ``source`` names the file or option.
    """
