"""Errors of the model subpackage."""
from ris_twin.errors import RisTwinError

__all__ = ["ParameterError"]


class ParameterError(RisTwinError):
    """A model parameter is outside its allowed range (the message names field, value, range)."""
