"""The reference engine's Python face: a :class:`Simulation` holds the state and runs compiled
chunks of steps (:mod:`reference_engine.kernels`), watches for blow-up, and saves checkpoints.

Usage::

    sim = Simulation(initial_state, EngineParams(dt=..., young=..., poisson=..., friction_angle=..., lz=...))
    sim.run(1000, mode=MODE_SHEAR, damping=0.0, p0=10.0, gain=1.0, rate_max=0.02, shear_rate=0.01)
    frame = sim.frame()    # arrays for the trajectory writer
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Optional, Union

os.environ.setdefault("NUMBA_THREADING_LAYER", "omp")  # docs/performance.md §4.1: TBB degraded 10x, workqueue 20x

import numpy as np  # noqa: E402

from reference_engine import kernels as K  # noqa: E402
from reference_engine.control import MODE_FIXED, MODE_ISO, MODE_SHEAR  # noqa: E402
from reference_engine.partition import build_incidence  # noqa: E402
from reference_engine.space import advanced_cell  # noqa: E402
from reference_engine.state import InitialState  # noqa: E402
from reference_engine.threads import ThreadChooser  # noqa: E402

__all__ = ["EngineParams", "Simulation", "BlowUp", "MODE_FIXED", "MODE_ISO", "MODE_SHEAR"]

CHECKPOINT_FORMAT = "reference_engine.checkpoint/1"


class BlowUp(Exception):
    """The run became unphysical. ``step``, ``quantity`` and ``value`` say where and what."""

    def __init__(self, step: int, strain: float, quantity: str, value: float, cause: str):
        self.step, self.strain, self.quantity, self.value, self.cause = step, strain, quantity, value, cause
        super().__init__(f"blow-up at step {step} (shear strain {strain:.6g}): {quantity} = {value:.4g}; "
                         f"likely cause: {cause}")


@dataclass(frozen=True)
class EngineParams:
    """Fixed parameters of a run (units as in harness.case)."""

    dt: float                  # time step [time]
    young: float               # YADE young E [force/length^2]
    poisson: float             # ks/kn [-]
    friction_angle: float      # [rad]
    lz: float = 1.0            # depth used in the stress formula (YADE's Lz; cancels out)
    skin: float = 0.3          # Verlet skin [length]
    overlap_limit: float = 0.5  # blow-up when an overlap exceeds this fraction of the smaller radius
    variant: str = "exact"     # 'exact' (YADE's arithmetic) or 'fast' (fastmath)
    threads: int = 1
    # with threads > 1 and the exact variant: 'adaptive' runs each chunk on the flavour
    # (threaded or serial) measured faster (same bits, reference_engine/threads.py); 'fixed'
    # always threaded (the fast variant always is: its two loops differ in the last bits)
    thread_policy: str = "adaptive"
    energy_jump: float = 1e4   # blow-up when the fluctuating kinetic energy grows this much in a chunk
    rotation: bool = True      # False: torques not integrated, discs keep the mean-field spin

    @property
    def tan_friction(self) -> float:
        return math.tan(self.friction_angle)

    @property
    def frictional(self) -> bool:
        return self.friction_angle > 0.0

    @property
    def rotating(self) -> bool:
        """Torques are integrated: frictional discs (a frictionless disc feels none) with the
        rotation on."""
        return self.frictional and self.rotation


class Simulation:
    """State of N discs in a bi-periodic cell, advanced by the compiled step loop."""

    def __init__(self, initial: InitialState, params: EngineParams, *, track_nonaffine: bool = True,
                 capacity: Optional[int] = None):
        initial.validate()
        if params.variant not in ("exact", "fast"):
            raise ValueError(f"variant must be 'exact' or 'fast', not {params.variant!r}")
        if params.thread_policy not in ("adaptive", "fixed"):
            raise ValueError(f"thread_policy must be 'adaptive' or 'fixed', not "
                             f"{params.thread_policy!r}")
        self.params = params
        self.track_nonaffine = bool(track_nonaffine)
        n = initial.n
        self.n = n
        self.radius = initial.radius.copy()
        self.mass = initial.mass.copy()
        self.inertia = initial.inertia.copy()
        self.pos = np.ascontiguousarray(initial.position, dtype=np.float64).copy()
        self.vel = np.ascontiguousarray(initial.velocity, dtype=np.float64).copy()
        self.omega = initial.angular_velocity.copy()
        self.force = np.zeros((n, 2))
        self.torque = np.zeros(n)
        self.nonaffine = np.zeros((n, 2))
        self.vfluct = np.zeros((n, 2))
        self.xref = np.zeros((n, 2))
        self.cell = np.zeros((K.N_CELL, 2, 2))
        self.cell[K.C_H] = initial.cell
        self.cell[K.C_F] = np.eye(2)
        self.iv = np.zeros(K.N_INT, dtype=np.int64)
        self.iv[K.I_M] = -1  # no list yet
        self.fv = np.zeros(K.N_FLOAT)
        fv = self.fv
        fv[K.F_DT] = params.dt
        fv[K.F_YOUNG] = params.young
        fv[K.F_POISSON] = params.poisson
        t = params.tan_friction
        fv[K.F_TAN2] = t * t
        fv[K.F_SKIN] = params.skin
        fv[K.F_RMAX] = float(self.radius.max())
        fv[K.F_LZ] = params.lz
        fv[K.F_OVERLAP] = params.overlap_limit
        self.row_ptr = np.zeros(n + 1, dtype=np.int64)  # each body's slots (partition.build_incidence)
        self.jinc_ptr = np.zeros(n + 1, dtype=np.int64)
        self._allocate(capacity or max(64, 4 * n))
        self.wall_loop_s = 0.0
        self._last_ke: Optional[float] = None
        # which flavour runs each chunk when threaded and adaptive (None: one flavour throughout).
        # Only the exact variant: its serial and threaded loops give the same bits, the fast
        # (fastmath) ones do not, and a run must not depend on the machine's load.
        self.thread_chooser: Optional[ThreadChooser] = (
            ThreadChooser() if params.threads > 1 and params.thread_policy == "adaptive"
            and params.variant == "exact" else None)

    # -- storage -----------------------------------------------------------------------------------
    def _allocate(self, cap: int, keep: int = 0) -> None:
        """(Re)allocate the list buffers for ``cap`` slots, keeping the first ``keep`` slots."""
        old = getattr(self, "lst_i", None)
        new = {
            "lst_i": np.zeros(cap, np.int32), "lst_j": np.zeros(cap, np.int32),
            "lst_c": np.zeros((cap, 2), np.int32), "act": np.zeros(cap, np.uint8),
            "nold": np.zeros((cap, 2)), "fs": np.zeros((cap, 2)), "knks": np.zeros((cap, 2)),
            "out_fn": np.zeros((cap, 2)),
            # scratch of the threaded flavours, rewritten every step: per slot force, torques and
            # stress terms
            "out_f": np.zeros((cap, 2)), "out_t": np.zeros((cap, 2)), "out_s": np.zeros((cap, 4)),
            "alt_i": np.zeros(cap, np.int32), "alt_j": np.zeros(cap, np.int32),
            "alt_c": np.zeros((cap, 2), np.int32), "alt_act": np.zeros(cap, np.uint8),
            "alt_nold": np.zeros((cap, 2)), "alt_fs": np.zeros((cap, 2)), "alt_knks": np.zeros((cap, 2)),
            "jinc": np.zeros(cap, np.int64),
        }
        if old is not None and keep > 0:
            for name in ("lst_i", "lst_j", "lst_c", "act", "nold", "fs", "knks", "out_fn", "jinc"):
                new[name][:keep] = getattr(self, name)[:keep]
        for name, arr in new.items():
            setattr(self, name, arr)
        self.capacity = cap

    _STATE = ("pos", "vel", "omega", "force", "torque", "nonaffine", "vfluct", "xref", "cell", "iv",
              "fv")
    _SLOTS = ("lst_i", "lst_j", "lst_c", "act", "nold", "fs", "knks", "out_fn")

    def _snapshot(self) -> dict:
        m = max(0, int(self.iv[K.I_M]))
        snap = {k: getattr(self, k).copy() for k in self._STATE}
        snap.update({k: getattr(self, k)[:m].copy() for k in self._SLOTS})
        return snap

    def _restore(self, snap: dict) -> None:
        m = max(0, int(snap["iv"][K.I_M]))
        if m > self.capacity:
            self._allocate(m)
        for k in self._STATE:
            getattr(self, k)[...] = snap[k]
        for k in self._SLOTS:
            getattr(self, k)[:m] = snap[k]
        # where each body's slots are: a function of the list (older checkpoints stored another form)
        build_incidence(self.n, m, self.lst_i, self.lst_j, self.row_ptr, self.jinc_ptr, self.jinc)

    # -- stepping ----------------------------------------------------------------------------------
    @property
    def step(self) -> int:
        return int(self.iv[K.I_STEPS])

    @property
    def time(self) -> float:
        return float(self.fv[K.F_TIME])

    @property
    def strain(self) -> float:
        """Accumulated shear strain sum(L_xy dt) [-]."""
        return float(self.fv[K.F_STRAIN])

    def run(self, nsteps: int, *, mode: int, damping: float = 0.0, p0: float = 0.0,
            gain: float = 1.0, rate_max: float = 0.0, shear_rate: float = 0.0,
            fixed_gradient: Optional[np.ndarray] = None) -> None:
        """Advance ``nsteps`` steps in one mode; raises :class:`BlowUp` and keeps the state from
        before the call when the run becomes unphysical."""
        if nsteps <= 0:
            return
        p = self.params
        fv = self.fv
        fv[K.F_LAMBDA] = damping
        fv[K.F_P0] = p0
        fv[K.F_GAIN] = gain
        fv[K.F_RATE] = rate_max
        lfix = np.zeros((2, 2)) if fixed_gradient is None else np.asarray(fixed_gradient, np.float64)
        if mode == MODE_SHEAR:
            lfix = np.array([[0.0, shear_rate], [0.0, 0.0]])
        self.cell[K.C_LFIX] = lfix
        if mode in (MODE_ISO, MODE_SHEAR) and not p0 > 0:
            raise ValueError("a servo needs p0 > 0")
        if p.threads > 1:
            K.set_threads(p.threads)
        snap = self._snapshot()
        ke_before = self.fluctuating_kinetic_energy()
        rate = max(float(np.abs(self.cell[K.C_L]).max()), float(np.abs(lfix).max()),
                   rate_max if mode in (MODE_ISO, MODE_SHEAR) else 0.0)
        loop_s = 0.0  # the compiled loop only: compiling or loading a specialisation is not stepping
        done_before = self.step
        nchunks = K.numba.get_num_threads() if p.threads > 1 else 1  # one per thread
        chooser = self.thread_chooser
        flags = (int(mode), bool(p.frictional), bool(damping > 0.0), self.track_nonaffine,
                 bool(p.rotating))
        while True:
            remaining = nsteps - (self.step - done_before)
            if remaining <= 0:
                status = K.STATUS_OK
                break
            threaded = p.threads > 1 if chooser is None else chooser.next_flavour()
            chunk = remaining if chooser is None else chooser.chunk_steps(threaded, remaining)
            arrays = (np.int64(chunk), np.int64(nchunks), self.pos, self.vel, self.omega,
                      self.force, self.torque, self.mass, self.inertia, self.radius, self.nonaffine,
                      self.vfluct, self.cell, self.lst_i, self.lst_j, self.lst_c, self.act,
                      self.nold, self.fs, self.knks, self.out_f, self.out_t, self.out_fn,
                      self.out_s, self.alt_i, self.alt_j, self.alt_c, self.alt_act, self.alt_nold,
                      self.alt_fs, self.alt_knks, self.row_ptr, self.jinc_ptr, self.jinc,
                      self.xref, self.iv, fv)
            fn = K.entry_point(p.variant, threaded, arrays, *flags)
            before = self.step
            t0 = time.perf_counter()
            status = fn(*arrays, *flags)
            took = time.perf_counter() - t0
            loop_s += took
            if chooser is not None:
                chooser.record(threaded, self.step - before, took)
            if status == K.STATUS_CAPACITY:
                need = int(self.iv[K.I_NEED])
                self._allocate(int(need * 1.25) + 16, keep=max(0, int(self.iv[K.I_M])))
                continue
            if status != K.STATUS_OK or chooser is None:
                break
        self.wall_loop_s += loop_s
        if status != K.STATUS_OK:
            step, strain = int(self.iv[K.I_STATUS_STEP]), self.strain
            bad = int(self.iv[K.I_BAD])
            self._restore(snap)
            raise self._blowup(status, step, strain, bad)
        ke = self.fluctuating_kinetic_energy()
        if not math.isfinite(ke):
            self._restore(snap)
            raise BlowUp(self.step, self.strain, "fluctuating kinetic energy", ke, self._dt_hint())
        rate = max(rate, float(np.abs(self.cell[K.C_L]).max()))
        # A jump only counts above what the contacts store and what the driven cell can give
        # (compaction of a loose, very stiff packing raises the energy 1e7-fold in one chunk while
        # storing almost nothing in its stiff contacts).
        if ke_before > 0 and ke > p.energy_jump * ke_before and \
                ke > self.elastic_energy() + self.driving_energy_scale(rate):
            step = self.step
            self._restore(snap)
            raise BlowUp(step, self.strain, "fluctuating kinetic energy jump (ratio)", ke / ke_before,
                         self._dt_hint())

    def _dt_hint(self) -> str:
        p = self.params
        m_min = float(self.mass.min())
        kn_max = p.young * float(self.radius.max())
        f = p.dt / math.sqrt(m_min / kn_max)
        return (f"dt = {p.dt:.4g} is {f:.3g} x sqrt(m_min/kn_max); leapfrog is unstable above about "
                f"sqrt(2) (normal) or sqrt(2/(3 poisson)) (tangential with rotation): lower dt_factor")

    def _blowup(self, status: int, step: int, strain: float, bad: int) -> BlowUp:
        if status == K.STATUS_OVERLAP:
            return BlowUp(step, strain, "overlap / smaller radius above", self.params.overlap_limit,
                          f"{bad} contact(s) overlapping deeply: too soft for the pressure (raise "
                          f"young) or {self._dt_hint()}")
        if status == K.STATUS_NONFINITE:
            return BlowUp(step, strain, "non-finite velocities (bodies)", bad, self._dt_hint())
        if status == K.STATUS_CELL:
            return BlowUp(step, strain, "cell width / (2 r_max + skin)", 2.0,
                          "the cell became narrower than twice the contact cutoff: too few particles "
                          "for the cell, or the servo collapsed the cell")
        return BlowUp(step, strain, "status", status, "unknown")

    # -- observation -------------------------------------------------------------------------------
    @property
    def n_contacts(self) -> int:
        m = max(0, int(self.iv[K.I_M]))
        return int(np.count_nonzero(self.act[:m]))

    @property
    def n_rebuilds(self) -> int:
        return int(self.iv[K.I_REBUILDS])

    @property
    def n_flips(self) -> int:
        return int(self.iv[K.I_FLIPS])

    @property
    def H(self) -> np.ndarray:
        """The cell as stored (YADE's hSize: one prologue behind the positions)."""
        return self.cell[K.C_H].copy()

    @property
    def L(self) -> np.ndarray:
        return self.cell[K.C_L].copy()

    @property
    def stress(self) -> np.ndarray:
        """2D stress of the last force evaluation where it was computed (tension > 0)."""
        return self.cell[K.C_STRESS].copy()

    def synced_cell(self) -> np.ndarray:
        """The cell the current positions belong to (H advanced by the pending prologue)."""
        return advanced_cell(self.cell[K.C_H], self.cell[K.C_L], self.params.dt)

    def contact_arrays(self) -> dict:
        """Real contacts of the last force evaluation, rows sorted by (i, j)."""
        m = max(0, int(self.iv[K.I_M]))
        sel = np.nonzero(self.act[:m])[0]
        return {"pairs": np.stack([self.lst_i[sel], self.lst_j[sel]], axis=1).astype(np.int32),
                "image": self.lst_c[sel].astype(np.int32),
                "normal_force": self.out_fn[sel].copy(), "shear_force": self.fs[sel].copy()}

    def fluctuating_kinetic_energy(self) -> float:
        """sum m |v - L x|^2/2 + I (w - w_mean)^2/2, with w_mean = -L_xy/2 [energy]."""
        L = self.cell[K.C_L]
        vf = self.vel - self.pos @ L.T
        w = self.omega - (-(0.5 * (L[0, 1] - L[1, 0])))
        return float(0.5 * np.sum(self.mass * np.einsum("ij,ij->i", vf, vf)) + 0.5 * np.sum(self.inertia * w * w))

    def driving_energy_scale(self, rate: float) -> float:
        """0.5 M (rate w)^2 [energy]: the whole mass moving at the largest velocity difference a
        cell deforming at ``rate`` [1/time] imposes across its widest dimension w."""
        w = float(np.abs(self.cell[K.C_H]).sum(axis=0).max())
        return 0.5 * float(self.mass.sum()) * (rate * w) ** 2

    def elastic_energy(self) -> float:
        """sum over contacts of |Fn|^2/(2 kn) + |Fs|^2/(2 ks) [energy]."""
        m = max(0, int(self.iv[K.I_M]))
        a = self.act[:m] != 0
        fn2 = np.einsum("ij,ij->i", self.out_fn[:m][a], self.out_fn[:m][a])
        e = 0.5 * np.sum(fn2 / self.knks[:m, 0][a])
        ks = self.knks[:m, 1][a]
        fs2 = np.einsum("ij,ij->i", self.fs[:m][a], self.fs[:m][a])
        ok = ks > 0
        return float(e + 0.5 * np.sum(fs2[ok] / ks[ok]))

    def unbalanced_force(self) -> float:
        """Mean |net force| over bodies / mean |contact force| over contacts (YADE's definition)."""
        m = max(0, int(self.iv[K.I_M]))
        a = self.act[:m] != 0
        if not np.any(a):
            return float("inf")
        fc = self.out_fn[:m][a] + self.fs[:m][a]
        mean_contact = float(np.mean(np.hypot(fc[:, 0], fc[:, 1])))
        net = float(np.mean(np.hypot(self.force[:, 0], self.force[:, 1])))
        return net / mean_contact if mean_contact > 0 else float("inf")

    def pressure(self) -> float:
        """-(s_xx + s_yy)/2 of the last computed stress [force/length]."""
        s = self.cell[K.C_STRESS]
        return float(-(s[0, 0] + s[1, 1]) / 2.0)

    def frame(self) -> dict:
        """Arrays of one trajectory frame (see harness.run_plan for what a frame holds)."""
        out = {"position": self.pos.copy(), "velocity": self.vel.copy(),
               "angular_velocity": self.omega.copy(), "box": self.synced_cell(),
               "velocity_gradient": self.L, "stress": self.stress}
        if self.track_nonaffine:
            out["nonaffine_displacement"] = self.nonaffine.copy()
            out["fluctuating_velocity"] = self.vfluct.copy()
        return out

    def to_initial_state(self, meta: Optional[dict] = None) -> InitialState:
        """The current configuration at rest: zero velocities, the synced cell, no history."""
        return InitialState(radius=self.radius.copy(), mass=self.mass.copy(), inertia=self.inertia.copy(),
                            position=self.pos.copy(), velocity=np.zeros((self.n, 2)),
                            angular_velocity=np.zeros(self.n), cell=self.synced_cell(), meta=meta or {})

    # -- checkpoints -------------------------------------------------------------------------------
    def save_checkpoint(self, path: Union[str, Path], extra: Optional[dict] = None) -> None:
        """Everything the step loop reads, so that a resumed run is bitwise identical."""
        import json

        snap = self._snapshot()
        snap.update(radius=self.radius, mass=self.mass, inertia=self.inertia)
        meta = {"format": CHECKPOINT_FORMAT, "params": asdict(self.params),
                "track_nonaffine": self.track_nonaffine, "extra": extra or {}}
        path = Path(path)
        tmp = path.with_name(path.name + ".partial")
        with open(tmp, "wb") as fh:
            np.savez(fh, meta=np.array(json.dumps(meta, sort_keys=True)), **snap)
        os.replace(tmp, path)

    @classmethod
    def load_checkpoint(cls, path: Union[str, Path]) -> tuple["Simulation", dict]:
        import json

        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            if meta.get("format") != CHECKPOINT_FORMAT:
                raise ValueError(f"{path}: not a {CHECKPOINT_FORMAT} file")
            data = {k: z[k] for k in z.files if k != "meta"}
        params = EngineParams(**meta["params"])
        n = data["radius"].shape[0]
        init = InitialState(radius=data["radius"], mass=data["mass"], inertia=data["inertia"],
                            position=data["pos"], velocity=data["vel"], angular_velocity=data["omega"],
                            cell=data["cell"][K.C_H])
        m = max(0, int(data["iv"][K.I_M]))
        sim = cls(init, params, track_nonaffine=meta["track_nonaffine"], capacity=max(64, int(m * 1.25) + 16, 4 * n))
        sim._restore(data)
        return sim, meta["extra"]
