"""Compiled kernel of the exact string-pot inverse: Newton's method on one sample at a time.

``newton_poses`` does, per sample, the iteration of the vectorised NumPy reference
``ris_twin.sensors.string_pot._newton_ref`` (the tests hold the two to 1e-12 m / rad): residuals
f_i = |u_g + u + R(theta) rho_i - A_i| - l_i, Jacobian rows (n_i, n_i . (J R(theta) rho_i)), the 3x3
step by the adjugate, the theta step clipped to +-0.2 rad, one polishing step after every |f_i| is
below ``tol``, a stop when |det| <= 1e-14 (the sample would never move again), and converged when x
is finite and every |f_i| < tol at the end.

numba is an optional import, as in ``ris_twin.model._kernels``: without it, or with
``NUMBA_DISABLE_JIT=1``, the same function runs as plain Python (the same poses, ~160x slower:
20000 samples in 1.8 s against 0.011 s). Why a per-sample loop rather than NumPy: the vectorised
iteration allocates a dozen (k, 3, 2) temporaries per step and, in the live twin, pays NumPy's
per-call overhead on 64-sample blocks.
"""
from __future__ import annotations

import math

import numpy as np

from ris_twin._jit import HAVE_NUMBA, njit

__all__ = ["HAVE_NUMBA", "newton_poses"]

DET_MIN = 1e-14  # |det J| at or below this: the step is not taken and the sample stops
THETA_STEP_MAX = 0.2  # rad, the largest rotation step


@njit
def newton_poses(anchors, rho, lengths, u_g, x, tol, max_iter, converged):  # type: ignore[no-untyped-def]
    """Newton on every sample in turn; updates ``x`` (k, 3) = (u_x, u_y, theta) and ``converged`` (k,).

    anchors (3, 2) floor anchors A_i (world), rho (3, 2) attachments (top frame), lengths (k, 3),
    u_g (k, 2), x (k, 3) the starts on entry and the solutions on exit, converged (k,) bool output.
    """
    k = x.shape[0]
    jac = np.empty(9)  # row-major 3x3 Jacobian
    f = np.empty(3)  # residuals
    for m in range(k):
        gx = u_g[m, 0]
        gy = u_g[m, 1]
        x0 = x[m, 0]
        x1 = x[m, 1]
        x2 = x[m, 2]
        for _ in range(max_iter):
            c = math.cos(x2)
            s = math.sin(x2)
            px = gx + x0
            py = gy + x1
            small = True
            for i in range(3):
                rx = c * rho[i, 0] - s * rho[i, 1]
                ry = s * rho[i, 0] + c * rho[i, 1]
                dx = (px + rx) - anchors[i, 0]
                dy = (py + ry) - anchors[i, 1]
                nrm = math.sqrt(dx * dx + dy * dy)
                fi = nrm - lengths[m, i]
                f[i] = fi
                if not abs(fi) < tol:
                    small = False
                nx = dx / nrm
                ny = dy / nrm
                jac[3 * i] = nx
                jac[3 * i + 1] = ny
                jac[3 * i + 2] = nx * -ry + ny * rx  # n . (J R rho)
            # rows of adj(J)^T: c_i = a_{i+1} x a_{i+2}
            c00 = jac[4] * jac[8] - jac[5] * jac[7]
            c01 = jac[5] * jac[6] - jac[3] * jac[8]
            c02 = jac[3] * jac[7] - jac[4] * jac[6]
            c10 = jac[7] * jac[2] - jac[8] * jac[1]
            c11 = jac[8] * jac[0] - jac[6] * jac[2]
            c12 = jac[6] * jac[1] - jac[7] * jac[0]
            c20 = jac[1] * jac[5] - jac[2] * jac[4]
            c21 = jac[2] * jac[3] - jac[0] * jac[5]
            c22 = jac[0] * jac[4] - jac[1] * jac[3]
            det = jac[0] * c00 + jac[1] * c01 + jac[2] * c02
            b0 = -f[0]
            b1 = -f[1]
            b2 = -f[2]
            s0 = (c00 * b0 + c10 * b1 + c20 * b2) / det
            s1 = (c01 * b0 + c11 * b1 + c21 * b2) / det
            s2 = (c02 * b0 + c12 * b1 + c22 * b2) / det
            if not (math.isfinite(s0) and math.isfinite(s1) and math.isfinite(s2)):
                s0 = 0.0
                s1 = 0.0
                s2 = 0.0
            if not abs(det) > DET_MIN:
                break
            s2 = min(max(s2, -THETA_STEP_MAX), THETA_STEP_MAX)
            x0 += s0
            x1 += s1
            x2 += s2
            if small:
                break
        x[m, 0] = x0
        x[m, 1] = x1
        x[m, 2] = x2
        ok = math.isfinite(x0) and math.isfinite(x1) and math.isfinite(x2)
        c = math.cos(x2)
        s = math.sin(x2)
        px = gx + x0
        py = gy + x1
        for i in range(3):
            rx = c * rho[i, 0] - s * rho[i, 1]
            ry = s * rho[i, 0] + c * rho[i, 1]
            dx = (px + rx) - anchors[i, 0]
            dy = (py + ry) - anchors[i, 1]
            if not abs(math.sqrt(dx * dx + dy * dy) - lengths[m, i]) < tol:
                ok = False
        converged[m] = ok
