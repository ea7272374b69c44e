"""The bi-periodic cell: H (columns are the cell vectors), its deformation and its flips.

Positions are never wrapped (as in YADE): a pair (i, j) with integer image c has branch vector
``d = (x_j + H c) - x_i``. Every expression below evaluates in the order YADE's Eigen code does
(left to right, no fused multiply-add), so that products with the zero entries of the 3D
matrices vanish exactly and the 2D results carry the same bits (docs/yade_step.md §2, §6.1).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

MAT = np.ndarray  # a (2, 2) float64 array


@njit(cache=True, inline="always")
def matmul2(a, b, out):
    """out = a @ b for 2x2, each entry ``a_i0 b_0j + a_i1 b_1j`` (Eigen's order)."""
    o00 = a[0, 0] * b[0, 0] + a[0, 1] * b[1, 0]
    o01 = a[0, 0] * b[0, 1] + a[0, 1] * b[1, 1]
    o10 = a[1, 0] * b[0, 0] + a[1, 1] * b[1, 0]
    o11 = a[1, 0] * b[0, 1] + a[1, 1] * b[1, 1]
    out[0, 0] = o00
    out[0, 1] = o01
    out[1, 0] = o10
    out[1, 1] = o11


@njit(cache=True, inline="always")
def cell_prologue(H, F, L, dt, Hprev, K):
    """YADE's Cell::integrateAndUpdate(dt): F += (dt L) F; Hprev = H; K = L Hprev; H += (dt L) H.

    ``K`` is the velocity of the image shift per unit image vector (``intrShiftVel``).
    """
    g00 = dt * L[0, 0]
    g01 = dt * L[0, 1]
    g10 = dt * L[1, 0]
    g11 = dt * L[1, 1]
    f00 = F[0, 0] + (g00 * F[0, 0] + g01 * F[1, 0])
    f01 = F[0, 1] + (g00 * F[0, 1] + g01 * F[1, 1])
    f10 = F[1, 0] + (g10 * F[0, 0] + g11 * F[1, 0])
    f11 = F[1, 1] + (g10 * F[0, 1] + g11 * F[1, 1])
    F[0, 0] = f00
    F[0, 1] = f01
    F[1, 0] = f10
    F[1, 1] = f11
    for a in range(2):
        for b in range(2):
            Hprev[a, b] = H[a, b]
    matmul2(L, Hprev, K)
    advance_h(H, L, dt, H)


@njit(cache=True, inline="always")
def advance_h(H, L, dt, out):
    """out = H + (dt L) H, the prologue's update of the cell (``out`` may be ``H``)."""
    g00 = dt * L[0, 0]
    g01 = dt * L[0, 1]
    g10 = dt * L[1, 0]
    g11 = dt * L[1, 1]
    h00 = H[0, 0] + (g00 * H[0, 0] + g01 * H[1, 0])
    h01 = H[0, 1] + (g00 * H[0, 1] + g01 * H[1, 1])
    h10 = H[1, 0] + (g10 * H[0, 0] + g11 * H[1, 0])
    h11 = H[1, 1] + (g10 * H[0, 1] + g11 * H[1, 1])
    out[0, 0] = h00
    out[0, 1] = h01
    out[1, 0] = h10
    out[1, 1] = h11


def advanced_cell(H: MAT, L: MAT, dt: float) -> MAT:
    """The cell the current positions belong to: H + (dt L) H, as the next prologue computes it."""
    g = dt * np.asarray(L, dtype=np.float64)
    out = np.empty((2, 2))
    for i in range(2):
        for j in range(2):
            out[i, j] = H[i, j] + (g[i, 0] * H[0, j] + g[i, 1] * H[1, j])
    return out


@njit(cache=True, inline="always")
def flip_shift(H):
    """YADE's flip of the second cell vector: k = floor(H01/H00 + 1/2) (0: no flip needed)."""
    return int(math.floor(H[0, 1] / H[0, 0] + 0.5))


@njit(cache=True, inline="always")
def det2(H):
    return H[0, 0] * H[1, 1] - H[0, 1] * H[1, 0]


@njit(cache=True, inline="always")
def perpendicular_widths(H):
    """Distances between opposite cell faces [length]: across the lines parallel to h1 and h0."""
    det = abs(det2(H))
    n0 = math.sqrt(H[0, 0] * H[0, 0] + H[1, 0] * H[1, 0])
    n1 = math.sqrt(H[0, 1] * H[0, 1] + H[1, 1] * H[1, 1])
    return det / n1, det / n0


@njit(cache=True, inline="always")
def smallest_singular_value(a00, a01, a10, a11):
    """sigma_min of a 2x2 matrix (how much it can shrink a vector)."""
    s1 = a00 * a00 + a01 * a01 + a10 * a10 + a11 * a11
    d = a00 * a11 - a01 * a10
    disc = s1 * s1 - 4.0 * d * d
    if disc < 0.0:
        disc = 0.0
    lam = 0.5 * (s1 - math.sqrt(disc))
    if lam < 0.0:
        lam = 0.0
    return math.sqrt(lam)


def minimum_image(H: MAT, xi: np.ndarray, xj: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest image c and branch d = x_j + H c - x_i of one pair (tests and tools; not hot)."""
    Hinv = np.linalg.inv(H)
    s = Hinv @ (np.asarray(xj) - np.asarray(xi))
    base = -np.round(s)
    best_c, best_d = None, None
    for a in (-1, 0, 1):
        for b in (-1, 0, 1):
            c = base + np.array([a, b])
            d = np.asarray(xj) + H @ c - np.asarray(xi)
            if best_d is None or d @ d < best_d @ best_d:
                best_c, best_d = c, d
    return best_c.astype(np.int64), best_d
