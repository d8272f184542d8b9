"""String-pot kinematics: exact lengths from the pose, the thesis approximation (eqs 2.1-2.4) and the
exact inverse (Ch. 2.3; Harvey and Gavin, 2013).

Signs: a change in length dl = l - l0 is positive when the string pulls out. With the anchors of
``StringPotLayout.from_lengths`` behind the platform, dl1 ~ +(u_g + u) . e_L and dl2, dl3 ~ +u . e_T.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ris_twin.sensors._frames import check_array, check_same_length, perp, rotate
from ris_twin.sensors._kernels import newton_poses
from ris_twin.sensors.errors import SensorError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike, NDArray

    from ris_twin.sensors.layout import StringPotLayout

__all__ = ["pose_from_string_pots", "pose_from_string_pots_approx", "string_pot_lengths"]


def _chords(layout: StringPotLayout, u: NDArray[np.float64], theta: NDArray[np.float64],
            u_g: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Anchor-to-attachment vectors d (k, 3, 2) and the rotated attachment offsets R rho (k, 3, 2)."""
    rho = layout.attachment_array
    r_rho = np.stack([rotate(theta, rho[i]) for i in range(3)], axis=1)
    d = (u_g + u)[:, None, :] + r_rho - layout.anchor_array[None, :, :]
    return d, r_rho


def string_pot_lengths(layout: StringPotLayout, u: ArrayLike, theta: ArrayLike, u_g: ArrayLike) -> NDArray[np.float64]:
    """Exact string lengths for a platform pose and a table displacement.

    The attachment of pot i is at u_g + u + R(theta) rho_i in world coordinates; its length is the
    distance to the floor anchor A_i.

    Args:
        layout: string-pot geometry.
        u: (k, 2) platform translation relative to the table, table axes (m).
        theta: (k,) platform rotation, counterclockwise (rad).
        u_g: (k, 2) table displacement relative to the strong floor (m).

    Returns:
        (k, 3) string lengths l_1, l_2, l_3 (m).

    Raises:
        SensorError: bad shapes or non-finite values, naming the argument.
    """
    u_a = check_array("u", u, (None, 2))
    th = check_array("theta", theta, (None,))
    ug = check_array("u_g", u_g, (None, 2))
    check_same_length(u=u_a, theta=th, u_g=ug)
    d, _ = _chords(layout, u_a, th, ug)
    return np.asarray(np.linalg.norm(d, axis=2))


def pose_from_string_pots_approx(
    layout: StringPotLayout, delta_l: ArrayLike, u_g_long: ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The thesis' small-angle pose from the string-pot length changes (implements eqs 2.1-2.4).

    - eq 2.1: u = dl1 - u_g.
    - eqs 2.2-2.3: v = (dl2 + dl3)/2 - dv with dv the positive root of dv^2 + 2 l0 dv - w^2 = 0,
      i.e. dv = sqrt(l0^2 + w^2) - l0: the lengthening of an initially perpendicular string of length l0
      whose floor-anchored end is passed by w along the loading axis. w is the TOTAL longitudinal
      motion of the attachment relative to the floor (u_g + u), which by eq 2.1 is dl1 itself; the
      platform displacement u alone would be wrong because the pots stand on the floor, not the table.
    - eq 2.4: theta = arcsin((dl2 - dl3)/s) (the printed arcsin(dl2 - dl3)/s is a typo); positive
      counterclockwise because pot 2 leads along +e_L.

    Exact when the platform and table move only along the loading axis.

    Args:
        layout: string-pot geometry; l0 is the mean initial length of pots 2 and 3.
        delta_l: (k, 3) length changes l - l0 of pots 1, 2, 3 (m), positive when the string pulls out.
        u_g_long: (k,) table displacement along e_L (m), from the LVDT.

    Returns:
        (u_long, v, theta): (k,) platform displacement along e_L and e_T relative to the table (m)
        and rotation (rad). v is relative to the floor anchors, which for a uniaxial table is the
        same as relative to the table.

    Raises:
        SensorError: bad shapes, or |dl2 - dl3| > s (no rotation produces it).
    """
    dl = check_array("delta_l", delta_l, (None, 3))
    ug = check_array("u_g_long", u_g_long, (None,))
    check_same_length(delta_l=dl, u_g_long=ug)
    l0 = float(np.mean(layout.initial_lengths[1:]))
    u_long = dl[:, 0] - ug
    w = dl[:, 0]
    dv = w * w / (np.sqrt(l0 * l0 + w * w) + l0)  # = sqrt(l0^2 + w^2) - l0 without cancellation
    v = 0.5 * (dl[:, 1] + dl[:, 2]) - dv
    ratio = (dl[:, 1] - dl[:, 2]) / layout.separation
    if np.any(np.abs(ratio) > 1.0):
        i = int(np.flatnonzero(np.abs(ratio) > 1.0)[0])
        raise SensorError(f"delta_l[{i}]", dl[i].tolist(), f"|dl2 - dl3| must be <= separation {layout.separation} m")
    return u_long, v, np.arcsin(ratio)


def _solve3(a: NDArray[np.float64], b: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """det(a) (m,) and the solutions x of a x = b (m, 3) of m 3x3 systems a (m, 3, 3), by the adjugate
    (Cramer's rule); x is 0 where det is 0 or not finite. Written out because ``np.linalg.solve`` on
    millions of 3x3 systems costs ~5x more (a LAPACK call per system); the Newton iteration corrects
    the round-off of the last step either way."""
    c = np.cross(a[:, [1, 2, 0], :], a[:, [2, 0, 1], :])  # c[:, i] = a[:, i+1] x a[:, i+2]: rows of adj(a)^T
    det = np.einsum("mj,mj->m", a[:, 0, :], c[:, 0, :])
    with np.errstate(all="ignore"):
        x = np.einsum("mij,mi->mj", c, b) / det[:, None]
    x[~np.isfinite(x).all(axis=1)] = 0.0
    return det, x


def _newton(layout: StringPotLayout, lengths: NDArray[np.float64], u_g: NDArray[np.float64],
            x: NDArray[np.float64], tol: float, max_iter: int) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Newton on f_i = |d_i| - l_i over x = (u_x, u_y, theta) (k, 3); returns x and converged.

    The compiled per-sample kernel ``_kernels.newton_poses``: the same iteration, stops and
    convergence test as ``_newton_ref`` (the tests hold them to 1e-12 m / rad), 14x faster on a long
    record (491k samples: 0.115 s against 1.64 s) and without NumPy's per-call overhead on the live
    twin's short blocks (64 samples: ~15 us against ~1.2 ms).
    """
    out = np.array(x, dtype=np.float64, order="C")  # a copy: the caller's start is not overwritten
    converged = np.zeros(len(out), dtype=np.bool_)
    newton_poses(np.ascontiguousarray(layout.anchor_array), np.ascontiguousarray(layout.attachment_array),
                 np.ascontiguousarray(lengths, dtype=np.float64), np.ascontiguousarray(u_g, dtype=np.float64),
                 out, float(tol), int(max_iter), converged)
    return out, converged


def _newton_ref(layout: StringPotLayout, lengths: NDArray[np.float64], u_g: NDArray[np.float64],
                x: NDArray[np.float64], tol: float, max_iter: int) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Vectorised NumPy Newton on f_i = |d_i| - l_i over x = (u_x, u_y, theta) (k, 3); returns x and
    converged. The reference the compiled ``_newton`` is tested against.

    Each iteration works on the samples still iterating only: a sample leaves after the step taken
    when its residual fell below ``tol`` (that one extra step polishes x to round-off), or when its
    Jacobian is singular (it would never move again). On a long record most samples converge in 3-4
    steps, so the later iterations touch a few samples instead of all of them.
    """
    x = x.copy()
    idx = np.arange(len(x))  # the samples still iterating
    for _ in range(max_iter):
        if idx.size == 0:
            break
        xa = x[idx]
        d, r_rho = _chords(layout, xa[:, :2], xa[:, 2], u_g[idx])
        norm = np.linalg.norm(d, axis=2)
        f = norm - lengths[idx]
        small = np.max(np.abs(f), axis=1) < tol
        n = d / norm[:, :, None]
        jac = np.empty((len(idx), 3, 3))
        jac[:, :, :2] = n
        jac[:, :, 2] = np.sum(n * perp(r_rho), axis=2)  # d|d|/dtheta = n . (J R rho)
        det, step = _solve3(jac, -f)
        ok = np.abs(det) > 1e-14  # noqa: PLR2004
        step[:, 2] = np.clip(step[:, 2], -0.2, 0.2)
        x[idx[ok]] = xa[ok] + step[ok]
        idx = idx[ok & ~small]
    d, _ = _chords(layout, x[:, :2], x[:, 2], u_g)
    f = np.linalg.norm(d, axis=2) - lengths
    converged = np.all(np.isfinite(x), axis=1) & (np.max(np.abs(f), axis=1) < tol)
    return x, converged


def pose_from_string_pots(
    layout: StringPotLayout,
    lengths: ArrayLike,
    u_g: ArrayLike,
    guess: tuple[ArrayLike, ArrayLike] | None = None,
    *,
    tol: float = 1e-10,
    max_iter: int = 30,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Exact platform pose from the three string lengths (the inverse of ``string_pot_lengths``).

    Solves |u_g + u + R(theta) rho_i - A_i| = l_i, i = 1..3, for every sample by Newton's method with the
    analytic Jacobian, one sample at a time in a compiled kernel (numba; plain Python without it),
    started from ``guess`` or else the eqs 2.1-2.4 approximation. A sample that does not converge is
    restarted from the solution of the previous sample (the trajectory is continuous), one at a time.

    Args:
        layout: string-pot geometry.
        lengths: (k, 3) string lengths (m), > 0 (add ``layout.initial_lengths`` to measured changes).
        u_g: (k, 2) table displacement relative to the floor (m).
        guess: optional (u (k, 2), theta (k,)) starting pose.
        tol: residual tolerance on every string length (m), > 0.
        max_iter: Newton iterations per attempt, >= 1.

    Returns:
        (u (k, 2) in m, theta (k,) in rad): translation relative to the table and rotation.

    Raises:
        SensorError: bad arrays, non-positive lengths, or a sample no pose near the trajectory fits.
    """
    lens = check_array("lengths", lengths, (None, 3))
    ug = check_array("u_g", u_g, (None, 2))
    k = check_same_length(lengths=lens, u_g=ug)
    if not tol > 0:
        raise SensorError("tol", tol, "must be > 0 (m)")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise SensorError("max_iter", max_iter, "must be an integer >= 1")
    if k == 0:
        return np.zeros((0, 2)), np.zeros(0)
    if np.any(lens <= 0):
        i = int(np.flatnonzero(np.any(lens <= 0, axis=1))[0])
        raise SensorError(f"lengths[{i}]", lens[i].tolist(), "string lengths must be > 0 (m)")
    e_l, e_t = layout.axes
    if guess is None:
        u_long, v, th0 = pose_from_string_pots_approx(
            layout, lens - layout.initial_lengths, ug @ e_l)
        u0 = u_long[:, None] * e_l + (v - ug @ e_t)[:, None] * e_t
    else:
        u0 = check_array("guess[0]", guess[0], (None, 2))
        th0 = check_array("guess[1]", guess[1], (None,))
        check_same_length(lengths=lens, **{"guess[0]": u0, "guess[1]": th0})
    x, conv = _newton(layout, lens, ug, np.column_stack([u0, th0]), tol, max_iter)
    for i in np.flatnonzero(~conv):
        starts = [x[i - 1]] if i > 0 and conv[i - 1] else []
        starts.append(np.zeros(3))
        for start in starts:
            xi, ci = _newton(layout, lens[i:i + 1], ug[i:i + 1], start[None, :], tol, max_iter)
            if ci[0]:
                x[i], conv[i] = xi[0], True
                break
        else:
            raise SensorError(f"lengths[{i}]", lens[i].tolist(),
                              f"no platform pose reproduces these string lengths to {tol} m")
    return x[:, :2], x[:, 2]
