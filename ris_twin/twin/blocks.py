"""The records the twin engine consumes and produces: input sample blocks, output blocks, alarm events.

Column names of the ``/ris/twin/block`` topic (msg_config/topics.yaml, ``twin_block``) come from
:func:`block_columns`: ``t``, the eq 5.2 state names, ``ddu_x, ddu_y, ddtheta`` and the eq 5.6 cabinet
total accelerations ``a_1x, a_1y, ..., a_Nx, a_Ny``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ris_twin.twin.errors import TwinError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike, NDArray

__all__ = ["ALARM_KINDS", "AlarmEvent", "InputBlock", "OutputBlock", "block_columns", "state_names"]

#: Every alarm kind; ``OutputBlock.status`` always holds one event per kind.
ALARM_KINDS: tuple[str, ...] = ("impact_predicted", "displacement_margin", "acceleration", "measured_impact",
                                "health")
OK, WARN, ERROR = 0, 1, 2


def state_names(n_bearings: int) -> list[str]:
    """Eq 5.2 names: u_x, u_y, theta, du_x, du_y, dtheta, r_1x, r_1y, ..., r_nx, r_ny."""
    names = ["u_x", "u_y", "theta", "du_x", "du_y", "dtheta"]
    for i in range(1, n_bearings + 1):
        names += [f"r_{i}x", f"r_{i}y"]
    return names


def block_columns(n_bearings: int, n_cabinets: int) -> list[str]:
    """Columns of a twin block: t, states (eq 5.2), ddu_x, ddu_y, ddtheta, a_1x, a_1y, ..., a_Nx, a_Ny."""
    cab = [f"a_{j}{ax}" for j in range(1, n_cabinets + 1) for ax in "xy"]
    return ["t", *state_names(n_bearings), "ddu_x", "ddu_y", "ddtheta", *cab]


def _array(name: str, value: ArrayLike, k: int | None, width: int | None) -> NDArray[np.float64]:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TwinError(f"InputBlock.{name}", type(value).__name__, "must be an array of numbers") from None
    want = (k if k is not None else "k",) if width is None else (k if k is not None else "k", width)
    ok = arr.ndim == len(want) and (k is None or arr.shape[0] == k) and (width is None or arr.shape[1] == width)
    if not ok:
        raise TwinError(f"InputBlock.{name}", arr.shape, f"must have shape {want}".replace("'", ""))
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, slots=True)
class InputBlock:
    """A block of k DAQ samples (read-only float64 copies; NaN allowed, the engine reports it).

    Attributes:
        t: (k,) acquisition stamps (s).
        d: (k, 2) table displacement in table axes (X_t, Y_t) (m), the LVDT.
        a: (k, 2) table acceleration in table axes (m/s^2), the model input.
        string_pots: (k, 3) string-pot length changes dl_1, dl_2, dl_3 (m), or None.
        platform_accel: (k, 4) platform accelerometer channels in ``sensors.CHANNELS`` order (m/s^2),
            or None.

    Raises:
        TwinError: an array of the wrong shape (bad values do not raise).
    """

    t: NDArray[np.float64]
    d: NDArray[np.float64]
    a: NDArray[np.float64]
    string_pots: NDArray[np.float64] | None = None
    platform_accel: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        t = _array("t", self.t, None, None)
        k = t.shape[0]
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "d", _array("d", self.d, k, 2))
        object.__setattr__(self, "a", _array("a", self.a, k, 2))
        if self.string_pots is not None:
            object.__setattr__(self, "string_pots", _array("string_pots", self.string_pots, k, 3))
        if self.platform_accel is not None:
            object.__setattr__(self, "platform_accel", _array("platform_accel", self.platform_accel, k, 4))

    def __len__(self) -> int:
        return int(self.t.shape[0])


@dataclass(frozen=True, slots=True)
class AlarmEvent:
    """One alarm transition or status.

    Attributes:
        kind: one of ``ALARM_KINDS``.
        level: 0 OK, 1 WARN, 2 ERROR (diagnostic_msgs/DiagnosticStatus levels).
        stamp: stamp of the sample that raised (or cleared) it (s); NaN before any sample.
        message: human-readable, names the threshold.
        values: key/value strings for diagnostic_msgs/KeyValue.
    """

    kind: str
    level: int
    stamp: float
    message: str
    values: dict[str, str]


@dataclass(frozen=True, slots=True)
class OutputBlock:
    """The twin's output for one input block: one row per integrated sample (bridged ones included).

    Attributes:
        t: (k,) stamps (s): the input stamps; bridged samples of a gap carry interpolated stamps.
        states: (k, ns) states of eq 5.2.
        acc: (k, 3) [ddu_x, ddu_y, ddtheta] (m/s^2, rad/s^2).
        cabinet_acc: (k, N, 2) eq 5.6 cabinet total accelerations, table axes (m/s^2).
        measured: (k, 3) measured pose [u_x, u_y, theta] from the string pots (m, rad), NaN where
            missing; None without string pots or layout.
        residual: (k, 5) measured - predicted [u_long, u_trans, theta, a_long, a_trans]
            (m, rad, m/s^2; accelerations in platform axes, Ch. 2.3 averaging); None without streams.
        events: alarm transitions raised or cleared by samples of this block, in stamp order.
        status: the latest event per kind (all of ``ALARM_KINDS``).
    """

    t: NDArray[np.float64]
    states: NDArray[np.float64]
    acc: NDArray[np.float64]
    cabinet_acc: NDArray[np.float64]
    measured: NDArray[np.float64] | None
    residual: NDArray[np.float64] | None
    events: tuple[AlarmEvent, ...]
    status: dict[str, AlarmEvent]

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def block_columns(self) -> list[str]:
        """Column names of :meth:`block_array`."""
        return block_columns((self.states.shape[1] - 6) // 2, self.cabinet_acc.shape[1])

    def block_array(self) -> NDArray[np.float64]:
        """(k, c) rows for ``/ris/twin/block``: t, states, acc, cabinet accelerations (flattened)."""
        k = self.t.shape[0]
        return np.hstack([self.t[:, None], self.states, self.acc, self.cabinet_acc.reshape(k, 2 * self.cabinet_acc.shape[1])])
