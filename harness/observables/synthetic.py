"""Synthetic trajectories with known answers, written through the real ``TrajectoryWriter``.

Used by the tests and the benchmark. The cell follows simple shear with an optional
vertical strain rate (``L = [[0, gdot], [0, eps]]``, ``gdot = 1`` so that time is strain):
``H_k = [[l0, b0 + c0 * integral], [0, c_k]]`` exactly, and it is stored *flipped* the way the
engines store it (``H01`` brought back into ``(-H00/2, H00/2]``). Positions are unwrapped and
move as ``x_{k+1} = A_k x_k + inc_k`` with ``A_k = H_{k+1} H_k^{-1}`` (unflipped cells), so the
frame reconstruction of the non-affine displacement returns ``inc_k`` exactly; the optional
stored ``nonaffine_displacement`` is ``sum inc``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Optional, Union

import numpy as np

from harness.trajectory import ContactFrame, TrajectoryWriter


def sheared_cells(l0: float, h0: float, strains: np.ndarray, tilt0: float = 0.0,
                  eps_per_strain: float = 0.0) -> np.ndarray:
    """Unflipped cells ``[F,2,2]`` at the given strains (gdot = 1, eps = eps_per_strain)."""
    strains = np.asarray(strains, dtype=np.float64)
    g = strains - strains[0]
    if eps_per_strain == 0.0:
        c = np.full_like(g, h0)
        b = tilt0 * l0 + h0 * g
    else:
        c = h0 * np.exp(eps_per_strain * g)
        b = tilt0 * l0 + h0 * (np.exp(eps_per_strain * g) - 1.0) / eps_per_strain
    cells = np.zeros((strains.size, 2, 2))
    cells[:, 0, 0] = l0
    cells[:, 0, 1] = b
    cells[:, 1, 1] = c
    return cells


def flip(cell: np.ndarray) -> np.ndarray:
    """The engines' representation: column 1 shifted by whole column 0 into |H01/H00| <= 1/2."""
    out = cell.copy()
    m = np.round(cell[0, 1] / cell[0, 0])
    out[:, 1] -= m * cell[:, 0]
    return out


def write_synthetic(path: Union[str, Path], *, radius: np.ndarray, s0: np.ndarray,
                    l0: float, h0: float, n_frames: int, interval: float,
                    increments: Optional[Callable[[int], np.ndarray]] = None,
                    fluctuation: Optional[Callable[[int, np.ndarray, np.ndarray], np.ndarray]] = None,
                    contacts: Optional[Callable[[int, np.ndarray, np.ndarray], Optional[ContactFrame]]] = None,
                    stress: Optional[Callable[[int], np.ndarray]] = None,
                    phase: Optional[Callable[[int], int]] = None,
                    tilt0: float = 0.0, eps_per_strain: float = 0.0, strain0: float = 0.0,
                    store_optional: bool = False, steps_per_frame: int = 10,
                    engine: str = "synthetic",
                    increments_at: Optional[Callable[[int, np.ndarray, np.ndarray], np.ndarray]] = None
                    ) -> Path:
    """Write a synthetic trajectory; returns its path.

    ``increments(k)``: non-affine displacement [N,2] (length) added over interval k -> k+1;
    ``increments_at(k, x, cell)``: the same from the frame's positions and unflipped cell (added
    to ``increments``; e.g. a shear band ``u_x(y)``).
    ``fluctuation(k, x, cell)``: the one-step fluctuating velocity [N,2] at frame k (velocity is
    ``L x`` plus it). ``contacts(k, x, cell)``: a ContactFrame or None. ``stress(k)``: [2,2].
    ``phase(k)``: phase number (default 2, shear).
    """
    radius = np.asarray(radius, dtype=np.float64)
    n = radius.size
    strains = strain0 + interval * np.arange(n_frames)
    cells = sheared_cells(l0, h0, strains, tilt0, eps_per_strain)
    L = np.array([[0.0, 1.0], [0.0, eps_per_strain]])
    dt = interval / steps_per_frame
    opt = ("nonaffine_displacement", "fluctuating_velocity") if store_optional else ()
    w = TrajectoryWriter(path, n_particles=n, radius=radius, mass=np.pi * radius ** 2,
                         inertia=0.5 * np.pi * radius ** 4, case_text="name: synthetic\n",
                         case_hash="0" * 64, engine=engine, engine_version="0",
                         dt=dt, lz=1.0, optional_fields=opt)
    x = np.asarray(s0, dtype=np.float64) @ cells[0].T
    nad = np.zeros((n, 2))
    for k in range(n_frames):
        fl = fluctuation(k, x, cells[k]) if fluctuation is not None else np.zeros((n, 2))
        st = stress(k) if stress is not None else np.array([[-1.0, 0.3], [0.3, -1.0]])
        cf = contacts(k, x, cells[k]) if contacts is not None else None
        kw = {}
        if store_optional:
            kw = {"nonaffine_displacement": nad, "fluctuating_velocity": fl}
        w.write_frame(step=k * steps_per_frame, time=float(strains[k] - strain0),
                      strain=float(strains[k]), phase=int(phase(k)) if phase is not None else 2,
                      position=x, velocity=x @ L.T + fl, angular_velocity=np.zeros(n),
                      box=flip(cells[k]), velocity_gradient=L, stress=st, contacts=cf, **kw)
        if k + 1 < n_frames:
            inc = increments(k) if increments is not None else np.zeros((n, 2))
            if increments_at is not None:
                inc = inc + increments_at(k, x, cells[k])
            amap = cells[k + 1] @ np.linalg.inv(cells[k])
            x = x @ amap.T + inc
            nad = nad + inc
    return w.close()


def contacts_from_pairs(pairs: np.ndarray) -> ContactFrame:
    """A ContactFrame with the given pairs (i < j), zero images and forces."""
    p = np.sort(np.asarray(pairs, dtype=np.int32).reshape(-1, 2), axis=1)
    m = p.shape[0]
    return ContactFrame(p, np.zeros((m, 2), np.int32), np.zeros((m, 2)), np.zeros((m, 2)))


def power_law_modes(cell: np.ndarray, beta: float, k_max: float = 0.5
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The modes of :func:`power_law_field` in this cell: ``(n0 [mx+1], r [mx+1], j [2my+1],
    amp2 [mx+1, 2my+1])``, mode ``(n0, r(n0) + j)`` of the reciprocal lattice with expected
    power ``amp2`` (``r = round(n0 tilt)``, ``mx = floor(k_max l0)``, ``my = floor(k_max c)``)."""
    l0, b = float(cell[0, 0]), float(cell[0, 1])
    c = abs(float(np.linalg.det(cell))) / l0
    mx, my = int(np.floor(k_max * l0 + 1e-9)), int(np.floor(k_max * c + 1e-9))
    tilt = b / l0
    n0 = np.arange(mx + 1)
    r = np.round(n0 * tilt)
    j = np.arange(-my, my + 1)
    q = np.abs(j[None, :] - (n0 * tilt - r)[:, None])
    g = np.maximum(q, 1.0) ** -float(beta)
    amp2 = g / g.sum(axis=1, keepdims=True) * np.where(n0 > 0, np.maximum(n0, 1) ** -float(beta), 1.0)[:, None]
    amp2[0, my] = 0.0
    return n0, r, j, amp2


def power_law_field(rng: np.random.Generator, x: np.ndarray, cell: np.ndarray, beta: float,
                    k_max: float = 0.5, components: int = 2) -> np.ndarray:
    """A Gaussian random field, periodic in the (sheared) cell, sampled at ``x``: [N, components].

    Its modes are the window of :mod:`harness.observables.spectrum` (``|k_x| <= k_max``,
    ``|k_y| <= My / c`` around ``k_y = 0``, ``My = floor(k_max c)``), with power
    ``|n0|^-beta g(|q|) / Z(n0)`` (``q = k_y c``, ``g(q) = max(|q|, 1)^-beta``, ``Z`` the sum of
    ``g`` over the row, so that the spectrum of the x lines is ``|k_x|^-beta`` exactly; the
    ``n0 = 0`` row has weight 1). The y-line spectrum is then ``~ |k_y|^-beta`` up to the
    ``|q| < 1`` plateau; :func:`power_law_line_spectra` gives both exactly, binned as the
    estimator bins them. ``x`` and ``cell`` in the same length unit.
    """
    n0, r, j, amp2 = power_law_modes(cell, beta, k_max)
    s = np.asarray(x, dtype=np.float64) @ np.linalg.inv(cell).T
    a = np.exp(2j * np.pi * (np.outer(s[:, 0], n0) + np.outer(s[:, 1], r)))       # [N, mx+1]
    bj = np.exp(2j * np.pi * np.outer(s[:, 1], j))                                 # [N, 2my+1]
    out = np.empty((s.shape[0], components))
    for comp in range(components):
        coef = np.sqrt(amp2) * (rng.normal(size=amp2.shape) + 1j * rng.normal(size=amp2.shape))
        out[:, comp] = np.real(np.einsum("ia,ab,ib->i", a, coef, bj))
    return out


def power_law_line_spectra(cells: np.ndarray, beta: float, k_max: float = 0.5
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The expected line spectra of :func:`power_law_field` over the frames ``cells`` [F,2,2],
    on the bins of :class:`~harness.observables.spectrum.VelocitySpectrum`: ``(k_along,
    E_along, k_across, E_across)`` (k in 1/length, E up to one constant factor shared by both).

    The exact answer for the test field (its mode powers binned with the estimator's own
    across-flow weights), so a test can tell the estimator's bias from the test field's
    departure from a pure power law near the lowest modes.
    """
    from harness.observables._fourier import EXTRA_ROWS, across_weights

    e_along, e_across = 0.0, 0.0
    for cell in np.asarray(cells, dtype=np.float64):
        n0, _, j, amp2 = power_law_modes(cell, beta, k_max)
        my = (j.size - 1) // 2
        l0 = float(cell[0, 0])
        c = abs(float(np.linalg.det(cell))) / l0
        # the real field: power |coef|^2 / 4 at +G and -G; the n0 = 0 row holds j and -j
        p = amp2.copy()
        p[0] += amp2[0, ::-1]
        jy = my + EXTRA_ROWS                           # the estimator's window (_FieldSet)
        pw = np.zeros((n0.size, 2 * jy + 1))
        pw[:, EXTRA_ROWS:EXTRA_ROWS + j.size] = p
        w = across_weights(float(cell[0, 1]) / l0, n0.size - 1, jy, my + 1)[1:]
        e_along = e_along + 2.0 * l0 * p[1:].sum(axis=1)
        e_across = e_across + c * np.einsum("mab,ab->m", w, pw)
    f = len(cells)
    return np.arange(1, n0.size) / l0, e_along / f, np.arange(1, my + 1) / c, e_across / f


def jittered_packing(rng: np.random.Generator, n: int, spacing: float = 1.08,
                     jitter: float = 0.2) -> tuple[np.ndarray, np.ndarray, float, float]:
    """A dense jittered hexagonal packing of polydisperse discs (D in [0.5, 1.5], mean 1):
    ``(radius [n], s0 [n,2] fractional, l0, h0)``."""
    nx = int(round(np.sqrt(n / (np.sqrt(3) / 2))))
    ny = int(np.ceil(n / nx))
    i, k = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    s0 = np.stack([(i + 0.5 * (k % 2)).ravel() / nx, k.ravel() / ny], axis=1)[:n]
    s0 = np.mod(s0 + rng.uniform(-jitter, jitter, s0.shape) * [1 / nx, 1 / ny], 1.0)
    radius = rng.uniform(0.25, 0.75, n)
    radius *= 0.5 / radius.mean()
    return radius, s0, nx * spacing, ny * spacing * np.sqrt(3) / 2
