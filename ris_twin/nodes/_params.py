"""Declaring node parameters from one table, with descriptors and ranges, and checking updates.

Each node lists its parameters as :class:`ParamSpec` rows; :func:`declare` declares them all with a
``ParameterDescriptor`` (description, read-only flag, ``FloatingPointRange``/``IntegerRange``) and
returns the values as a dict that the node turns once into its frozen config dataclass.
:func:`on_set` builds the on-set callback: it rebuilds the dataclass from the current values plus
the update and refuses the update, with the dataclass' reason, when that fails.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult

from ris_twin.errors import RisTwinError

if TYPE_CHECKING:
    from rclpy.node import Node
    from rclpy.parameter import Parameter

__all__ = ["NodeConfigError", "ParamSpec", "declare", "on_set"]

T = TypeVar("T")


class NodeConfigError(RisTwinError):
    """A node parameter out of its range or inconsistent with another."""


@dataclass(frozen=True, slots=True)
class ParamSpec:
    """One node parameter.

    Attributes:
        name: parameter name.
        default: default value (its type is the parameter's type; ``[""]``-like lists are string arrays).
        description: one line for ``ros2 param describe``.
        lo, hi: inclusive range for numbers (None: unbounded).
        read_only: cannot change after start-up.
    """

    name: str
    default: Any
    description: str
    lo: float | None = None
    hi: float | None = None
    read_only: bool = False

    def descriptor(self) -> ParameterDescriptor:
        """The ParameterDescriptor with the range of an int or float parameter."""
        d = ParameterDescriptor(name=self.name, description=self.description, read_only=self.read_only)
        if self.lo is not None and self.hi is not None and not isinstance(self.default, bool):
            if isinstance(self.default, int):
                d.integer_range = [IntegerRange(from_value=int(self.lo), to_value=int(self.hi), step=0)]
            elif isinstance(self.default, float):
                d.floating_point_range = [FloatingPointRange(from_value=float(self.lo), to_value=float(self.hi),
                                                             step=0.0)]
        return d


def declare(node: Node, specs: tuple[ParamSpec, ...]) -> dict[str, Any]:
    """Declare every parameter of ``specs`` on ``node``; their values (after overrides) by name."""
    from rclpy.parameter import Parameter

    values: dict[str, Any] = {}
    for s in specs:
        default = s.default
        if isinstance(default, list) and not default:
            default = Parameter.Type.STRING_ARRAY
        p = node.declare_parameter(s.name, default, s.descriptor())
        value = [] if p.value is None else p.value
        values[s.name] = list(value) if not isinstance(value, (str, bool, int, float)) else value
    return values


def on_set(node: Node, build: Callable[[dict[str, Any]], T], apply: Callable[[T], None]
           ) -> Callable[[list[Parameter]], SetParametersResult]:
    """An on-set callback that validates an update by building the config from it.

    Args:
        node: the node (its current parameter values are the base of the update).
        build: values by name -> config; raises :class:`RisTwinError` (or ValueError) when invalid.
        apply: called with the new config once the update is accepted.
    """

    def callback(params: list[Parameter]) -> SetParametersResult:
        # an empty array parameter reads back as None (NOT_SET): treat it as the empty list it was
        values = {name: [] if p.value is None else p.value for name, p in node.get_parameters_by_prefix("").items()}
        values.update({p.name: [] if p.value is None else p.value for p in params})
        try:
            cfg = build(values)
        except (RisTwinError, ValueError, TypeError) as exc:
            node.get_logger().warning(f"refused parameter update: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        apply(cfg)
        return SetParametersResult(successful=True)

    return callback
