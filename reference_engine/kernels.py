"""The compiled step loop: many steps per call, Python only between chunks.

One step is YADE's (docs/yade_step.md §12.1): cell prologue; neighbour-list upkeep; forces of every
candidate pair with the stress sums; servo; dynamics-neutral flip; per-body force gather (threaded
flavours) and Newton, which also takes the next step's list check.

Variants are compile-time specialisations (``numba.literally``), never branches in the inner
loop: ``frictional`` (tangential history), ``rotating`` (torques integrated: frictional with the
rotation on), ``damped`` (Cundall damping), ``mode`` (fixed L, isotropic servo, shear servo) and
``track_nonaffine``. The arithmetic flavour is a
separate compiled function each: exact (as YADE: no fastmath, no FMA) or fast (fastmath), serial
or threaded. The loops are plain Python functions (contact.pair_forces, integrate.newton_update)
compiled four ways with the driver (see :func:`_flavour`).

The per-pair results are summed per body in ascending slot order (serial: in the pair loop;
threaded: stored per slot and gathered in the Newton loop), and so is the stress, so the serial
and threaded paths give the same bits, and a run is bitwise reproducible.

Two loops per step (forces with stress; Newton with the gather and the next step's list check),
so the threaded flavours open two parallel regions per step. libgomp's default wait (spin, then
sleep) is the fastest on an idle machine; when another process keeps a core busy, a thread that
loses its core stalls every region (2 threads measured 2-8x slower than serial then;
OMP_WAIT_POLICY=passive bounds that at ~1.5x but costs ~2x on an idle machine).
"""
from __future__ import annotations

import types
from typing import Optional

import numba
import numpy as np
from numba import literally, njit
from numba.core.compiler import CompilerBase, DefaultPassBuilder

from reference_engine.contact import (BLOCK, N_ROWS, contact_law, contact_sum, contact_test,
                                      pair_forces)
from reference_engine.control import next_velocity_gradient
from reference_engine.integrate import newton_update
from reference_engine.partition import (build_incidence, build_pairs, count_beyond,
                                        displacement_threshold, transfer_history)
from reference_engine.space import advance_h, cell_prologue, flip_shift, perpendicular_widths

# cell slots (cell[k] is a 2x2 matrix)
C_H, C_F, C_L, C_HREF, C_STRESS, C_LFIX, C_HTMP, C_FTMP, C_HPREV, C_K, C_LNEW = range(11)
N_CELL = 11
# integer counters
I_M, I_REBUILDS, I_FLIPS, I_STEPS, I_STATUS, I_STATUS_STEP, I_NEED, I_BAD = range(8)
N_INT = 8
# float parameters and scalars
(F_DT, F_YOUNG, F_POISSON, F_TAN2, F_P0, F_GAIN, F_RATE, F_LAMBDA, F_SKIN, F_RMAX, F_LZ,
 F_OVERLAP, F_TIME, F_STRAIN) = range(14)
N_FLOAT = 14

STATUS_OK, STATUS_CAPACITY, STATUS_OVERLAP, STATUS_NONFINITE, STATUS_CELL = range(5)


@njit(cache=True, inline="always")
def _step_begin(pos, radius, cell, lst_i, lst_j, lst_c, act, nold, fs, knks, out_fn, out_f, out_t,
                alt_i, alt_j, alt_c, alt_act, alt_nold, alt_fs, alt_knks, row_ptr, jinc_ptr, jinc,
                xref, iv, fv, beyond):
    """Prologue into temporaries, list upkeep, then commit. Returns a status (0: go on).

    ``beyond``: the list check's count of this step when the previous step's Newton pass took it
    (see :func:`_next_list_check`), -1 when unknown (first step of a call).
    Nothing is modified when the list has to grow (STATUS_CAPACITY): the caller enlarges the
    buffers and repeats the same step.
    """
    H = cell[C_H]
    Htmp = cell[C_HTMP]
    Ftmp = cell[C_FTMP]
    for a in range(2):
        for b in range(2):
            Htmp[a, b] = H[a, b]
            Ftmp[a, b] = cell[C_F][a, b]
    cell_prologue(Htmp, Ftmp, cell[C_L], fv[F_DT], cell[C_HPREV], cell[C_K])
    skin = fv[F_SKIN]
    r_max = fv[F_RMAX]
    rebuild = iv[I_M] < 0
    if not rebuild:
        thr, a00, a01, a10, a11 = displacement_threshold(Htmp, cell[C_HREF], skin, r_max)
        if thr <= 0.0:
            rebuild = True
        else:
            if beyond < 0:
                beyond = count_beyond(pos, xref, a00, a01, a10, a11, thr * thr)
            rebuild = beyond > 0
    if rebuild:
        w0, w1 = perpendicular_widths(Htmp)
        if min(w0, w1) < 2.0 * (2.0 * r_max + skin):
            return STATUS_CELL
        m_new = build_pairs(pos, radius, Htmp, skin, r_max, alt_i, alt_j, alt_c)
        if m_new > alt_i.shape[0]:
            iv[I_NEED] = m_new
            return STATUS_CAPACITY
        m_old = iv[I_M] if iv[I_M] > 0 else 0
        transfer_history(m_old, lst_i, lst_j, lst_c, act, nold, fs, knks,
                         m_new, alt_i, alt_j, alt_c, alt_act, alt_nold, alt_fs, alt_knks)
        for s in range(m_new):
            lst_i[s] = alt_i[s]
            lst_j[s] = alt_j[s]
            lst_c[s, 0] = alt_c[s, 0]
            lst_c[s, 1] = alt_c[s, 1]
            act[s] = alt_act[s]
            nold[s, 0] = alt_nold[s, 0]
            nold[s, 1] = alt_nold[s, 1]
            fs[s, 0] = alt_fs[s, 0]
            fs[s, 1] = alt_fs[s, 1]
            knks[s, 0] = alt_knks[s, 0]
            knks[s, 1] = alt_knks[s, 1]
            # a slot not in contact holds zero forces (contact.pair_forces skips it)
            out_fn[s, 0] = 0.0
            out_fn[s, 1] = 0.0
            out_f[s, 0] = 0.0
            out_f[s, 1] = 0.0
            out_t[s, 0] = 0.0
            out_t[s, 1] = 0.0
        iv[I_M] = m_new
        build_incidence(pos.shape[0], m_new, lst_i, lst_j, row_ptr, jinc_ptr, jinc)
        for k in range(pos.shape[0]):
            xref[k, 0] = pos[k, 0]
            xref[k, 1] = pos[k, 1]
        for a in range(2):
            for b in range(2):
                cell[C_HREF][a, b] = Htmp[a, b]
        iv[I_REBUILDS] += 1
    for a in range(2):
        for b in range(2):
            H[a, b] = Htmp[a, b]
            cell[C_F][a, b] = Ftmp[a, b]
    return STATUS_OK


@njit(cache=True, inline="always")
def _step_control(cell, lst_c, iv, fv, mode):
    """Next L (servo or fixed; the stress of this step is in place), then the dynamics-neutral
    flip (docs/yade_step.md §6.5)."""
    m = iv[I_M]
    next_velocity_gradient(mode, cell[C_STRESS], fv[F_P0], fv[F_GAIN], fv[F_RATE], cell[C_LFIX],
                           cell[C_LNEW])
    H = cell[C_H]
    k = flip_shift(H)
    if k != 0:
        # H <- H Phi with Phi = [[1, -k], [0, 1]]; images c <- Phi^-1 c; the list's reference too.
        H[0, 1] = H[0, 0] * float(-k) + H[0, 1]
        H[1, 1] = H[1, 0] * float(-k) + H[1, 1]
        R = cell[C_HREF]
        R[0, 1] = R[0, 0] * float(-k) + R[0, 1]
        R[1, 1] = R[1, 0] * float(-k) + R[1, 1]
        for s in range(m):
            lst_c[s, 0] += k * lst_c[s, 1]
        iv[I_FLIPS] += 1


@njit(cache=True, inline="always")
def _step_end(cell, iv, fv):
    L = cell[C_L]
    Ln = cell[C_LNEW]
    for a in range(2):
        for b in range(2):
            L[a, b] = Ln[a, b]
    fv[F_TIME] += fv[F_DT]
    fv[F_STRAIN] += Ln[0, 1] * fv[F_DT]
    iv[I_STEPS] += 1


@njit(cache=True, inline="always")
def _next_list_check(cell, fv):
    """The list check of the next step (its threshold and A = H' H_ref^-1, H' the cell its
    prologue will compute from this step's H and new L): the Newton pass counts the bodies beyond
    it with the positions it writes, which saves the next step a pass over the bodies."""
    Hn = cell[C_HTMP]
    advance_h(cell[C_H], cell[C_LNEW], fv[F_DT], Hn)
    return displacement_threshold(Hn, cell[C_HREF], fv[F_SKIN], fv[F_RMAX])


@njit(cache=True, inline="always")
def _d_omega(cell):
    """Mean-field spin kick -(dL_xy - dL_yx)/2 of YADE's dSpin."""
    L = cell[C_L]
    Ln = cell[C_LNEW]
    return -(0.5 * ((Ln[0, 1] - L[0, 1]) - (Ln[1, 0] - L[1, 0])))


def _advance(nsteps, nchunks, pos, vel, omega, force, torque, mass, inertia, radius, nonaffine,
             vfluct, cell, lst_i, lst_j, lst_c, act, nold, fs, knks, out_f, out_t, out_fn, out_s,
             alt_i, alt_j, alt_c, alt_act, alt_nold, alt_fs, alt_knks, row_ptr, jinc_ptr, jinc,
             xref, iv, fv, mode, frictional, damped, track_nonaffine, rotating):
    """Run ``nsteps`` steps. Returns a STATUS_* code; iv[I_STATUS_STEP] is the failing step.
    ``nchunks``: the threaded loops' work split, one chunk per thread (unused when serial).

    PAIR_FORCES, NEWTON_UPDATE and SERIAL are bound in the globals each flavour is compiled with
    (see :func:`_compile`). Serial flavours add forces to bodies inside the pair loop; threaded
    ones store them per slot and gather them per body in the Newton loop; both sum in ascending
    slot order (the stress too), and the other loops are element-independent (their only
    reductions are integer counts), so the exact flavours give the same bits.
    """
    literally(mode)
    literally(frictional)
    literally(damped)
    literally(track_nonaffine)
    literally(rotating)
    n = pos.shape[0]
    dt = fv[F_DT]
    # flat views (x at 2k, y at 2k + 1) for the Newton loop, see integrate.newton_update
    pos1 = pos.reshape(-1)
    vel1 = vel.reshape(-1)
    force1 = force.reshape(-1)
    nonaffine1 = nonaffine.reshape(-1)
    vfluct1 = vfluct.reshape(-1)
    xref1 = xref.reshape(-1)
    out_f1 = out_f.reshape(-1)
    out_t1 = out_t.reshape(-1)
    beyond = -1
    # the pair pass's scratch: one block per chunk (contact.scratch)
    nscratch = 1 if SERIAL else nchunks
    touch = np.zeros((nscratch, BLOCK), np.uint32)
    codes = np.zeros((nscratch, BLOCK), np.uint8)
    rows = np.zeros((nscratch, N_ROWS, BLOCK))
    for it in range(nsteps):
        st = _step_begin(pos, radius, cell, lst_i, lst_j, lst_c, act, nold, fs, knks, out_fn,
                         out_f, out_t, alt_i, alt_j, alt_c, alt_act, alt_nold, alt_fs, alt_knks,
                         row_ptr, jinc_ptr, jinc, xref, iv, fv, beyond)
        if st != STATUS_OK:
            iv[I_STATUS_STEP] = iv[I_STEPS]
            return st
        H = cell[C_H]
        Kc = cell[C_K]
        bad = PAIR_FORCES(iv[I_M], lst_i, lst_j, lst_c, pos, vel, omega, radius,
                          H[0, 0], H[0, 1], H[1, 0], H[1, 1], Kc[0, 0], Kc[0, 1], Kc[1, 0], Kc[1, 1],
                          dt, fv[F_YOUNG], fv[F_POISSON], fv[F_TAN2], act, nold, fs, knks,
                          out_f, out_t, out_fn, fv[F_OVERLAP], force, torque, frictional, SERIAL,
                          cell[C_STRESS], out_s, fv[F_LZ], nchunks, touch, codes, rows)
        _step_control(cell, lst_c, iv, fv, mode)
        if bad > 0:
            iv[I_STATUS_STEP] = iv[I_STEPS]
            iv[I_BAD] = bad
            return STATUS_OVERLAP
        Lp = cell[C_L]
        Ln = cell[C_LNEW]
        thr, a00, a01, a10, a11 = _next_list_check(cell, fv)
        nonfinite, beyond = NEWTON_UPDATE(n, pos1, vel1, omega, force1, torque, mass, inertia,
                                          Lp[0, 0], Lp[0, 1], Lp[1, 0], Lp[1, 1], Ln[0, 0], Ln[0, 1],
                                          Ln[1, 0], Ln[1, 1], _d_omega(cell), dt, fv[F_LAMBDA],
                                          nonaffine1, vfluct1, damped, rotating, track_nonaffine,
                                          xref1, a00, a01, a10, a11, thr * thr, row_ptr,
                                          jinc_ptr, jinc, out_f1, out_t1, nchunks)
        _step_end(cell, iv, fv)
        if nonfinite > 0:
            iv[I_STATUS_STEP] = iv[I_STEPS] - 1
            iv[I_BAD] = nonfinite
            return STATUS_NONFINITE
    return STATUS_OK


class _NoAliasCompiler(CompilerBase):
    """numba's nopython pipeline with the array arguments marked ``noalias`` (as numba does for
    the bodies of parallel loops): LLVM may then keep loaded values in registers across stores
    and schedule the loads of the next slot early (the pair loop measured ~15 % faster). Only for
    loop functions whose arrays are distinct allocations (never two views of one buffer)."""

    def define_pipelines(self):
        self.state.flags.noalias = True
        return [DefaultPassBuilder.define_nopython_pipeline(self.state)]


def _compile(py_fn, name: str, bind: Optional[dict] = None, noalias: bool = False,
             cache: bool = True, **flags):
    """Compile ``py_fn`` under its own name (numba's cache file is keyed by the qualified name,
    not by the parallel/fastmath flags, so each flavour needs a distinct one), with ``bind``
    added to the globals it sees (compile-time constants). ``cache=False`` for a function with
    no source file (benchmarks/bench_pair_passes.py's copies of the law)."""
    glb = dict(py_fn.__globals__)
    glb.update(bind or {})
    fn = types.FunctionType(py_fn.__code__, glb, name, py_fn.__defaults__, py_fn.__closure__)
    fn.__qualname__ = name
    fn.__doc__ = py_fn.__doc__
    if noalias:
        flags["pipeline_class"] = _NoAliasCompiler
    # error_model='numpy': a division by zero gives inf/nan as in YADE's C++ (and the blow-up
    # guard reports it) instead of a Python exception check on every division.
    return njit(cache=cache, error_model="numpy", **flags)(fn)


def _flavour(name: str, parallel: bool = False, **flags):
    # the three passes of the pair loop, each its own noalias function (contact.py)
    passes = {
        "CONTACT_TEST": _compile(contact_test, f"contact_test_{name}", noalias=True, **flags),
        "CONTACT_LAW": _compile(contact_law, f"contact_law_{name}", noalias=True, **flags),
        "CONTACT_SUM": _compile(contact_sum, f"contact_sum_{name}", noalias=True, **flags),
    }
    loops = {
        "PAIR_FORCES": _compile(pair_forces, f"pair_forces_{name}", passes, parallel=parallel,
                                noalias=True, **flags),
        "NEWTON_UPDATE": _compile(newton_update, f"newton_update_{name}", {"GATHER": parallel},
                                  parallel=parallel, noalias=True, **flags),
        "SERIAL": not parallel,
    }
    # The driver itself has no parallel loop; its threaded loops are the ones bound above.
    return _compile(_advance, f"advance_{name}", loops, **flags)


advance_exact = _flavour("exact")
advance_exact_threads = _flavour("exact_threads", parallel=True)
advance_fast = _flavour("fast", fastmath=True)
advance_fast_threads = _flavour("fast_threads", parallel=True, fastmath=True)

FLAVOURS = {
    ("exact", False): advance_exact,
    ("exact", True): advance_exact_threads,
    ("fast", False): advance_fast,
    ("fast", True): advance_fast_threads,
}


_ENTRIES: dict = {}


def entry_point(variant: str, threaded: bool, arrays: tuple, mode: int, frictional: bool,
                damped: bool, track_nonaffine: bool, rotating: bool):
    """The compiled specialisation for these flags, called directly.

    Calling the dispatcher with plain Python flags would redo type inference on every call
    (the literal specialisations do not match plain int/bool), costing ~1 s per call; the
    entry point of ``compile`` (which reads numba's on-disk cache) costs nothing.
    """
    import numba as nb
    from numba import types as nt

    fn = FLAVOURS[(variant, threaded)]
    key = (variant, threaded, tuple(nb.typeof(a) for a in arrays), mode, frictional, damped,
           track_nonaffine, rotating)
    ep = _ENTRIES.get(key)
    if ep is None:
        sig = key[2] + (nt.literal(int(mode)), nt.literal(bool(frictional)), nt.literal(bool(damped)),
                        nt.literal(bool(track_nonaffine)), nt.literal(bool(rotating)))
        ep = fn.compile(sig)
        _ENTRIES[key] = ep
    return ep


def set_threads(threads: int) -> None:
    """numba threads for the threaded flavours (OpenMP layer, docs/performance.md §4.1)."""
    numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
