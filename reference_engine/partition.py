"""Neighbour lists: a Verlet list with a skin, built from a cell list in fractional coordinates.

The list holds candidate pairs (i < j, image c) with ``|x_j + H c - x_i| < r_i + r_j + skin``,
sorted by (i, j). It stays valid while no pair outside it can have come into contact; the test
(:func:`list_still_valid`) allows for the cell deformation since the build: with
``A = H H_ref^-1`` every branch vector changes to ``A d_ref + (delta_j - delta_i)`` where
``delta = x - A x_ref`` is a particle's non-affine motion, so no contact can be missed while
``sigma_min(A)(2 r_max + skin) - 2 r_max > 2 max|delta|`` (the worst pair is the largest one).
The build is conservative: it finds every pair within the cutoff. Contact history lives in the
list's slots and is carried to the new list by a merge on (i, j, image).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from reference_engine.space import perpendicular_widths, smallest_singular_value


@njit(cache=True)
def _fractional(pos, H):
    """Wrapped fractional coordinates f in [0,1)^2 and the integer cell of each position."""
    n = pos.shape[0]
    det = H[0, 0] * H[1, 1] - H[0, 1] * H[1, 0]
    i00 = H[1, 1] / det
    i01 = -H[0, 1] / det
    i10 = -H[1, 0] / det
    i11 = H[0, 0] / det
    f = np.empty((n, 2))
    img = np.empty((n, 2), dtype=np.int64)
    for k in range(n):
        s0 = i00 * pos[k, 0] + i01 * pos[k, 1]
        s1 = i10 * pos[k, 0] + i11 * pos[k, 1]
        a0 = math.floor(s0)
        a1 = math.floor(s1)
        f0 = s0 - a0
        f1 = s1 - a1
        if f0 >= 1.0:  # s0 just below an integer can round up
            f0 = 0.0
            a0 += 1.0
        if f1 >= 1.0:
            f1 = 0.0
            a1 += 1.0
        f[k, 0] = f0
        f[k, 1] = f1
        img[k, 0] = int(a0)
        img[k, 1] = int(a1)
    return f, img


@njit(cache=True, inline="always")
def _try_pair(i, j, c0, c1, pos, radius, H, skin, out_pi, out_pj, out_c, m):
    sx = H[0, 0] * c0 + H[0, 1] * c1
    sy = H[1, 0] * c0 + H[1, 1] * c1
    dx = (pos[j, 0] + sx) - pos[i, 0]
    dy = (pos[j, 1] + sy) - pos[i, 1]
    cut = radius[i] + radius[j] + skin
    if dx * dx + dy * dy < cut * cut:
        if m < out_pi.shape[0]:
            out_pi[m] = i
            out_pj[m] = j
            out_c[m, 0] = c0
            out_c[m, 1] = c1
        return m + 1
    return m


@njit(cache=True, inline="always")
def _sort_row(out_pi, out_pj, out_c, start, stop):
    """Insertion sort of one row by j (rows hold ~5-10 pairs)."""
    for a in range(start + 1, stop):
        pj = out_pj[a]
        c0 = out_c[a, 0]
        c1 = out_c[a, 1]
        b = a - 1
        while b >= start and out_pj[b] > pj:
            out_pj[b + 1] = out_pj[b]
            out_c[b + 1, 0] = out_c[b, 0]
            out_c[b + 1, 1] = out_c[b, 1]
            b -= 1
        out_pj[b + 1] = pj
        out_c[b + 1, 0] = c0
        out_c[b + 1, 1] = c1


@njit(cache=True)
def build_pairs(pos, radius, H, skin, r_max, out_pi, out_pj, out_c):
    """Fill the candidate list; returns the number of pairs (may exceed the capacity: then grow)."""
    n = pos.shape[0]
    cut = 2.0 * r_max + skin
    w0, w1 = perpendicular_widths(H)
    nb0 = int(w0 // cut)
    nb1 = int(w1 // cut)
    f, img = _fractional(pos, H)
    m = 0
    if nb0 < 3 or nb1 < 3:
        # Few cells across: every pair, the 9 images around the wrapped difference.
        for i in range(n):
            start = m
            for j in range(i + 1, n):
                for b0 in range(-1, 2):
                    for b1 in range(-1, 2):
                        c0 = b0 + img[i, 0] - img[j, 0]
                        c1 = b1 + img[i, 1] - img[j, 1]
                        m = _try_pair(i, j, c0, c1, pos, radius, H, skin, out_pi, out_pj, out_c, m)
            if m <= out_pi.shape[0]:
                _sort_row(out_pi, out_pj, out_c, start, m)
        return m
    nbins = nb0 * nb1
    bin_of = np.empty(n, dtype=np.int64)
    count = np.zeros(nbins + 1, dtype=np.int64)
    for k in range(n):
        b0 = int(f[k, 0] * nb0)
        b1 = int(f[k, 1] * nb1)
        if b0 >= nb0:
            b0 = nb0 - 1
        if b1 >= nb1:
            b1 = nb1 - 1
        bin_of[k] = b0 * nb1 + b1
        count[bin_of[k] + 1] += 1
    for b in range(nbins):
        count[b + 1] += count[b]
    members = np.empty(n, dtype=np.int64)
    fill = count[:nbins].copy()
    for k in range(n):
        members[fill[bin_of[k]]] = k
        fill[bin_of[k]] += 1
    # The pair test and the row sort are written out here: helpers taking the arrays leave NRT
    # reference counting in the loop (the build measured 3-4x slower that way).
    cap = out_pi.shape[0]
    h00 = H[0, 0]
    h01 = H[0, 1]
    h10 = H[1, 0]
    h11 = H[1, 1]
    for i in range(n):
        start = m
        bi0 = bin_of[i] // nb1
        bi1 = bin_of[i] % nb1
        xi = pos[i, 0]
        yi = pos[i, 1]
        ri = radius[i]
        gi0 = img[i, 0]
        gi1 = img[i, 1]
        for db0 in range(-1, 2):
            b0 = bi0 + db0
            w0s = 0
            if b0 < 0:
                b0 += nb0
                w0s = -1
            elif b0 >= nb0:
                b0 -= nb0
                w0s = 1
            for db1 in range(-1, 2):
                b1 = bi1 + db1
                w1s = 0
                if b1 < 0:
                    b1 += nb1
                    w1s = -1
                elif b1 >= nb1:
                    b1 -= nb1
                    w1s = 1
                b = b0 * nb1 + b1
                for q in range(count[b], count[b + 1]):
                    j = members[q]
                    if j <= i:
                        continue
                    c0 = w0s + gi0 - img[j, 0]
                    c1 = w1s + gi1 - img[j, 1]
                    # as _try_pair
                    dx = (pos[j, 0] + (h00 * c0 + h01 * c1)) - xi
                    dy = (pos[j, 1] + (h10 * c0 + h11 * c1)) - yi
                    cut_ij = ri + radius[j] + skin
                    if dx * dx + dy * dy < cut_ij * cut_ij:
                        if m < cap:
                            out_pi[m] = i
                            out_pj[m] = j
                            out_c[m, 0] = c0
                            out_c[m, 1] = c1
                        m += 1
        if m <= cap:
            # as _sort_row: insertion sort of the row by j (rows hold ~5-10 pairs)
            for a in range(start + 1, m):
                pj = out_pj[a]
                a0 = out_c[a, 0]
                a1 = out_c[a, 1]
                t = a - 1
                while t >= start and out_pj[t] > pj:
                    out_pj[t + 1] = out_pj[t]
                    out_c[t + 1, 0] = out_c[t, 0]
                    out_c[t + 1, 1] = out_c[t, 1]
                    t -= 1
                out_pj[t + 1] = pj
                out_c[t + 1, 0] = a0
                out_c[t + 1, 1] = a1
    return m


@njit(cache=True)
def transfer_history(m_old, pi, pj, c, active, nold, fs, knks,
                     m_new, qi, qj, qc, q_active, q_nold, q_fs, q_knks):
    """Copy the history of pairs in contact into the new list (both sorted by (i, j)); returns
    the number of contacts carried over.

    A contact of the old list that is not in the new one (same i, j and image) has moved apart
    by more than the skin since the last step, so it would open this step anyway (u < 0: YADE
    erases it and its history); dropping it here is the same thing. In a valid run that only
    happens after a blow-up-sized step, which the guard then reports.
    """
    s = 0
    carried = 0
    for t in range(m_new):
        q_active[t] = 0
        q_fs[t, 0] = 0.0
        q_fs[t, 1] = 0.0
        ki = qi[t]
        kj = qj[t]
        while s < m_old and (pi[s] < ki or (pi[s] == ki and pj[s] < kj)):
            s += 1
        if (s < m_old and pi[s] == ki and pj[s] == kj and active[s] != 0
                and c[s, 0] == qc[t, 0] and c[s, 1] == qc[t, 1]):
            q_active[t] = 1
            q_nold[t, 0] = nold[s, 0]
            q_nold[t, 1] = nold[s, 1]
            q_fs[t, 0] = fs[s, 0]
            q_fs[t, 1] = fs[s, 1]
            q_knks[t, 0] = knks[s, 0]
            q_knks[t, 1] = knks[s, 1]
            carried += 1
    return carried


@njit(cache=True)
def build_incidence(n, m, pi, pj, row_ptr, jinc_ptr, jinc):
    """Where each body's slots are: as i, the row ``row_ptr[k] .. row_ptr[k+1]-1`` of the list
    (sorted by (i, j)); as j, the slots ``jinc[jinc_ptr[k] .. jinc_ptr[k+1]-1]`` (ascending).

    Every slot with body k as j, (i', k) with i' < k, comes before k's row in the list, so summing
    a body's j slots and then its row adds its contributions in ascending slot order: the order
    of the serial flavour, so the threaded gather gives the same bits.
    """
    for k in range(n + 1):
        row_ptr[k] = 0
        jinc_ptr[k] = 0
    for s in range(m):
        row_ptr[pi[s] + 1] += 1
        jinc_ptr[pj[s] + 1] += 1
    for k in range(n):
        row_ptr[k + 1] += row_ptr[k]
        jinc_ptr[k + 1] += jinc_ptr[k]
    fill = jinc_ptr[:n].copy()
    for s in range(m):
        b = pj[s]
        jinc[fill[b]] = s
        fill[b] += 1


@njit(cache=True, inline="always")
def displacement_threshold(H, Href, skin, r_max):
    """Largest non-affine displacement since the build that keeps the list valid (<= 0: rebuild)."""
    det = Href[0, 0] * Href[1, 1] - Href[0, 1] * Href[1, 0]
    r00 = Href[1, 1] / det
    r01 = -Href[0, 1] / det
    r10 = -Href[1, 0] / det
    r11 = Href[0, 0] / det
    a00 = H[0, 0] * r00 + H[0, 1] * r10
    a01 = H[0, 0] * r01 + H[0, 1] * r11
    a10 = H[1, 0] * r00 + H[1, 1] * r10
    a11 = H[1, 0] * r01 + H[1, 1] * r11
    sig = smallest_singular_value(a00, a01, a10, a11)
    # 0.999: margin for the round-off of this estimate itself.
    return 0.5 * (0.999 * sig * (2.0 * r_max + skin) - 2.0 * r_max), a00, a01, a10, a11


@njit(cache=True)
def count_beyond(pos, xref, a00, a01, a10, a11, thr2):
    """How many particles moved (non-affinely) further than sqrt(thr2) since the build."""
    n = pos.shape[0]
    cnt = 0
    for k in range(n):
        dx = pos[k, 0] - (a00 * xref[k, 0] + a01 * xref[k, 1])
        dy = pos[k, 1] - (a10 * xref[k, 0] + a11 * xref[k, 1])
        cnt += 1 if dx * dx + dy * dy >= thr2 else 0
    return cnt
