"""Errors of ris_twin.study."""
from __future__ import annotations

from ris_twin.errors import RisTwinError

__all__ = ["StudyError", "CalibrationError"]


class StudyError(RisTwinError):
    """A sweep option, trial grid, results folder or scheduler is invalid.

    ``field`` names the option (``--scales``, ``--directions``, ``--motion``) or the column/file;
    ``source`` the command line or the file the value came from.
    """


class CalibrationError(RisTwinError):
    """A calibration record, option or fit is invalid (``field`` names the column or option)."""
