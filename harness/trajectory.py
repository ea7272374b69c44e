"""Trajectory format v1: ``trajectory.h5``, one format for both engines (docs/architecture.md §4.6).

Layout (H5MD 1.1 conventions; time-dependent elements are groups with ``step``, ``time`` and
``value`` datasets, time-independent ones plain datasets)::

    /h5md                         attrs version=[1,1]; author/, creator/ (name, version)
    /particles/discs/
        radius, mass, inertia     [N]                      length, mass, mass*length^2
        position/                 value [F,N,2]            unwrapped centres (length)
        velocity/                 value [F,N,2]            absolute velocities, L x included (length/time)
        angular_velocity/         value [F,N]              spin about z, mean spin included (rad/time)
        nonaffine_displacement/   value [F,N,2]  optional  sum over steps of dt*(v - L x) (length)
        fluctuating_velocity/     value [F,N,2]  optional  one-step v - L x (length/time)
        box/                      attrs dimension=2, boundary=[periodic, periodic]
            edges/                value [F,2,2]            cell matrix H, columns = cell vectors (length)
    /observables/
        strain/                   value [F]                accumulated shear strain sum(gdot*dt) (-)
        velocity_gradient/        value [F,2,2]            L in force at the frame (1/time)
        stress/                   value [F,2,2]            2D stress, tension > 0 (force/length)
        phase/                    value [F]                0 start, 1 compaction, 2 shear, 3 free
    /connectivity/contacts/       CSR over contact frames (a subset of the frames, see step):
        step, time                [C]
        offsets                   [C+1]  contacts of frame c are rows offsets[c]:offsets[c+1]
        pairs                     [M,2]  body ids i < j
        image                     [M,2]  integer image c: branch d = x_j + H c - x_i
        normal_force, shear_force [M,2]  force on body j (YADE convention), force units
    /bursts/                      optional: short per-step records after sparse shear frames
        lags                      [K]    steps after the origin (1, 2, 3, 4, 6, 10, ...; harness.run_plan)
        origin_step, origin_time  [B]    step and time of each burst's origin (a frame with contacts)
        nonaffine_increment       [B,K,N,2] float32  s(origin + lags[k]) - s(origin), s the
                                         accumulated non-affine displacement (length); rounded
                                         to float32 from float64 differences (relative 6e-8)
    /parameters                   attrs: format, format_version, engine, engine_version, case_hash,
                                  dt, lz, extra (JSON); dataset case_text

The bursts give the tracer windows between one time step and one frame interval
(harness.observables.bursts): everything the observables need is in the file.

All frames share one ``step``/``time`` axis (the datasets are repeated per element, as H5MD
allows). The file is written under ``trajectory.h5.partial`` and renamed when closed, so a reader
never sees a half-written file; an interrupted writer can be reopened to continue (resume).

Crash safety. The file is created with ``libver=("earliest", "v108")``: HDF5's superblock
version 3 (``libver="latest"``) carries a "file open for write" flag that a killed writer leaves
set, and HDF5 then refuses to reopen the file (even with file locking off) until ``h5clear`` is
run; version 2 has no such flag, and the flock HDF5 takes is released by the kernel when the
writer dies. HDF5 gives no crash consistency beyond the last flush, so the writer keeps a running
sha256 of every frame and contact frame it writes (:meth:`TrajectoryWriter.digests`); a
checkpoint records it, and a resume re-reads the frames it keeps and compares. A file that cannot
be reopened, or whose kept frames do not match, raises :class:`TrajectoryFormatError` and the
engine starts that run over (same bits, more time) instead of appending to a damaged file.
"""
from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Optional, Union

import h5py
import numpy as np

from harness import faults
from harness.atomic import partial_path

FORMAT = "granulence.trajectory"
FORMAT_VERSION = 1

#: HDF5 library-version bounds of new files: superblock v2, no write-access flag (module docstring).
LIBVER = ("earliest", "v108")

PHASES = {"start": 0, "compaction": 1, "shear": 2, "free": 3}

_FRAME_FIELDS_N2 = ("position", "velocity")
_OPTIONAL_N2 = ("nonaffine_displacement", "fluctuating_velocity")


class TrajectoryFormatError(Exception):
    """A file that is not a trajectory of this format and version."""


@dataclass
class ContactFrame:
    """Contacts of one frame (rows are contacts)."""

    pairs: np.ndarray          # [M,2] int32, i < j
    image: np.ndarray          # [M,2] int32
    normal_force: np.ndarray   # [M,2] float64, on body j
    shear_force: np.ndarray    # [M,2] float64, on body j

    @property
    def n(self) -> int:
        return int(self.pairs.shape[0])

    @staticmethod
    def empty() -> "ContactFrame":
        return ContactFrame(np.zeros((0, 2), np.int32), np.zeros((0, 2), np.int32),
                            np.zeros((0, 2)), np.zeros((0, 2)))


def _time_group(parent: h5py.Group, name: str, shape: tuple, dtype: Any) -> h5py.Group:
    g = parent.create_group(name)
    g.create_dataset("step", shape=(0,), maxshape=(None,), dtype=np.int64, chunks=(1024,))
    g.create_dataset("time", shape=(0,), maxshape=(None,), dtype=np.float64, chunks=(1024,))
    chunk = (1,) + shape if int(np.prod(shape)) >= 64 else (256,) + shape
    g.create_dataset("value", shape=(0,) + shape, maxshape=(None,) + shape, dtype=dtype, chunks=chunk)
    return g


def _append_rows(ds: h5py.Dataset, rows: np.ndarray) -> None:
    n = ds.shape[0]
    ds.resize(n + rows.shape[0], axis=0)
    if rows.shape[0]:
        ds[n:] = rows


class TrajectoryWriter:
    """Streams frames into ``path`` (under a ``.partial`` name until :meth:`close`).

    ``resume_after_step``: reopen an interrupted partial file and drop every frame after that
    step (the state of a checkpoint), so that a resumed run appends exactly what an uninterrupted
    one would have written. ``resume_frames`` and ``resume_digests`` (what :meth:`digests` gave
    when the checkpoint was written) are checked against the frames kept; a file that cannot be
    opened, holds fewer frames or other bits raises :class:`TrajectoryFormatError`.
    """

    #: frames are buffered in memory and appended in blocks (one HDF5 resize per block, not per
    #: frame: a per-frame append of a dozen datasets costs ~10 ms); a block holds at most this
    #: many bytes of per-particle arrays.
    BUFFER_BYTES = 32 * 2**20

    def __init__(self, path: Union[str, Path], *, n_particles: int, radius: np.ndarray,
                 mass: np.ndarray, inertia: np.ndarray, case_text: str, case_hash: str,
                 engine: str, engine_version: str, dt: float, lz: float = 0.0,
                 extra: Optional[dict] = None, optional_fields: tuple[str, ...] = _OPTIONAL_N2,
                 resume_after_step: Optional[int] = None, resume_frames: Optional[int] = None,
                 resume_digests: Optional[dict] = None, burst_lags: tuple[int, ...] = ()):
        self.path = Path(path)
        self.tmp = partial_path(self.path)
        self.n = int(n_particles)
        self.optional_fields = tuple(optional_fields)
        self._frames: list[dict] = []
        self._contact_frames: list[tuple[int, float, ContactFrame]] = []
        frame_bytes = 8 * self.n * (5 + 2 * len(self.optional_fields)) + 256
        self._block = max(1, min(1024, self.BUFFER_BYTES // frame_bytes))
        for name in self.optional_fields:
            if name not in _OPTIONAL_N2:
                raise ValueError(f"unknown optional trajectory field {name!r}")
        self.burst_lags = tuple(int(m) for m in burst_lags)
        self._hash_frames = hashlib.sha256()
        self._hash_contacts = hashlib.sha256()
        if resume_after_step is not None:
            self._reopen(int(resume_after_step), resume_frames, resume_digests)
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.f = h5py.File(self.tmp, "w", libver=LIBVER)
        f = self.f
        h5 = f.create_group("h5md")
        h5.attrs["version"] = np.array([1, 1], dtype=np.int32)
        h5.create_group("author").attrs["name"] = "granulence-harness"
        cr = h5.create_group("creator")
        cr.attrs["name"] = engine
        cr.attrs["version"] = engine_version
        discs = f.create_group("particles/discs")
        discs.create_dataset("radius", data=np.asarray(radius, np.float64))
        discs.create_dataset("mass", data=np.asarray(mass, np.float64))
        discs.create_dataset("inertia", data=np.asarray(inertia, np.float64))
        for name in _FRAME_FIELDS_N2 + self.optional_fields:
            _time_group(discs, name, (self.n, 2), np.float64)
        _time_group(discs, "angular_velocity", (self.n,), np.float64)
        box = discs.create_group("box")
        box.attrs["dimension"] = 2
        box.attrs["boundary"] = np.array([b"periodic", b"periodic"])
        _time_group(box, "edges", (2, 2), np.float64)
        obs = f.create_group("observables")
        _time_group(obs, "strain", (), np.float64)
        _time_group(obs, "velocity_gradient", (2, 2), np.float64)
        _time_group(obs, "stress", (2, 2), np.float64)
        _time_group(obs, "phase", (), np.int8)
        con = f.create_group("connectivity/contacts")
        for name in ("step",):
            con.create_dataset(name, shape=(0,), maxshape=(None,), dtype=np.int64, chunks=(1024,))
        con.create_dataset("time", shape=(0,), maxshape=(None,), dtype=np.float64, chunks=(1024,))
        con.create_dataset("offsets", data=np.zeros(1, np.int64), maxshape=(None,), chunks=(1024,))
        con.create_dataset("pairs", shape=(0, 2), maxshape=(None, 2), dtype=np.int32, chunks=(8192, 2))
        con.create_dataset("image", shape=(0, 2), maxshape=(None, 2), dtype=np.int32, chunks=(8192, 2))
        for name in ("normal_force", "shear_force"):
            con.create_dataset(name, shape=(0, 2), maxshape=(None, 2), dtype=np.float64, chunks=(8192, 2))
        par = f.create_group("parameters")
        par.attrs["format"] = FORMAT
        par.attrs["format_version"] = FORMAT_VERSION
        par.attrs["engine"] = engine
        par.attrs["engine_version"] = engine_version
        par.attrs["case_hash"] = case_hash
        par.attrs["dt"] = float(dt)
        par.attrs["lz"] = float(lz)
        par.attrs["extra"] = json.dumps(extra or {}, sort_keys=True)
        par.create_dataset("case_text", data=case_text, dtype=h5py.string_dtype("utf-8"))
        if self.burst_lags:
            bu = f.create_group("bursts")
            bu.create_dataset("lags", data=np.asarray(self.burst_lags, np.int64))
            bu.create_dataset("origin_step", shape=(0,), maxshape=(None,), dtype=np.int64, chunks=(1024,))
            bu.create_dataset("origin_time", shape=(0,), maxshape=(None,), dtype=np.float64, chunks=(1024,))
            k = len(self.burst_lags)
            bu.create_dataset("nonaffine_increment", shape=(0, k, self.n, 2),
                              maxshape=(None, k, self.n, 2), dtype=np.float32, chunks=(1, k, self.n, 2))
        f.flush()

    # -- bursts ----------------------------------------------------------------------------------
    def write_burst(self, *, origin_step: int, origin_time: float, increments: np.ndarray) -> None:
        """Append one burst: ``increments`` [K,N,2] = s(origin + lags[k]) - s(origin) (length)."""
        if "bursts" not in self.f:
            raise ValueError("this trajectory was opened without burst_lags")
        bu = self.f["bursts"]
        inc = np.asarray(increments, np.float64)
        if inc.shape != bu["nonaffine_increment"].shape[1:]:
            raise ValueError(f"burst increments of shape {inc.shape}, expected "
                             f"{bu['nonaffine_increment'].shape[1:]}")
        _append_rows(bu["origin_step"], np.array([int(origin_step)], np.int64))
        _append_rows(bu["origin_time"], np.array([float(origin_time)]))
        _append_rows(bu["nonaffine_increment"], inc[None].astype(np.float32))

    def _truncate_bursts(self, last_step: int) -> None:
        """Drop the bursts from ``last_step`` on: they are recorded after their origin frame,
        i.e. after the checkpoint a resume starts from."""
        bu = self.f.get("bursts")
        if bu is None:
            return
        keep = int(np.searchsorted(bu["origin_step"][...], last_step, side="left"))
        for name in ("origin_step", "origin_time", "nonaffine_increment"):
            bu[name].resize(keep, axis=0)
        self.f.flush()

    # -- resume ----------------------------------------------------------------------------------
    def _reopen(self, last_step: int, frames: Optional[int], digests: Optional[dict]) -> None:
        if not self.tmp.exists():
            raise TrajectoryFormatError(f"{self.tmp}: missing (nothing to resume)")
        try:
            self.f = h5py.File(self.tmp, "r+")
        except Exception as exc:  # HDF5 reports damage as OSError, KeyError, ValueError, ...
            raise TrajectoryFormatError(f"{self.tmp}: cannot reopen ({type(exc).__name__}: "
                                        f"{str(exc).splitlines()[0] if str(exc) else ''})") from None
        try:
            _check_format(self.f, str(self.tmp))
            self._truncate(last_step)
            self._truncate_bursts(last_step)
            kept = int(self.f["particles/discs/position/step"].shape[0])
            if frames is not None and kept != frames:
                raise TrajectoryFormatError(f"{self.tmp}: {kept} frames up to step {last_step}, "
                                            f"the checkpoint recorded {frames}")
            steps = self.f["particles/discs/position/step"][...]
            for group in self._time_groups():  # the repeated step axes must agree
                if not np.array_equal(group["step"][...], steps) or group["value"].shape[0] != kept:
                    raise TrajectoryFormatError(f"{self.tmp}: {group.name} disagrees with the "
                                                "frames of particles/discs/position")
            self._rehash()
            if digests is not None and digests != self.digests():
                raise TrajectoryFormatError(f"{self.tmp}: the frames kept differ from those the "
                                            "checkpoint recorded (damaged by the interruption)")
        except TrajectoryFormatError:
            self.abandon()
            raise
        except Exception as exc:
            self.abandon()
            raise TrajectoryFormatError(f"{self.tmp}: damaged ({type(exc).__name__}: {exc})") from None

    def _rehash(self) -> None:
        """Recompute the running digests from the frames in the file (in write order)."""
        discs, obs = self.f["particles/discs"], self.f["observables"]
        fields = [discs[k]["value"] for k in ("position", "velocity", "angular_velocity") + self.optional_fields]
        scal = [discs["position/step"], discs["position/time"], obs["strain/value"], obs["phase/value"],
                discs["box/edges/value"], obs["velocity_gradient/value"], obs["stress/value"]]
        n = int(discs["position/step"].shape[0])
        scal_data = [ds[...] for ds in scal]
        for k in range(n):
            self._hash_frame([ds[k] for ds in fields] + [a[k] for a in scal_data])
        con = self.f["connectivity/contacts"]
        offsets = con["offsets"][...]
        steps, times = con["step"][...], con["time"][...]
        for c in range(steps.shape[0]):
            a, b = int(offsets[c]), int(offsets[c + 1])
            self._hash_contact(steps[c], times[c], [con[k][a:b] for k in
                                                    ("pairs", "image", "normal_force", "shear_force")])

    def _hash_frame(self, arrays: list) -> None:
        for a in arrays:
            self._hash_frames.update(np.ascontiguousarray(a).tobytes())

    def _hash_contact(self, step: Any, time: Any, arrays: list) -> None:
        h = self._hash_contacts
        h.update(np.int64(step).tobytes())
        h.update(np.float64(time).tobytes())
        for a in arrays:
            h.update(np.ascontiguousarray(a).tobytes())

    def digests(self) -> dict:
        """sha256 of every frame and contact frame written so far (for a checkpoint)."""
        return {"frames": self._hash_frames.hexdigest(), "contacts": self._hash_contacts.hexdigest()}

    def _truncate(self, last_step: int) -> None:
        f = self.f
        steps = f["particles/discs/position/step"][...]
        keep = int(np.searchsorted(steps, last_step, side="right"))
        for group in self._time_groups():
            for name in ("step", "time", "value"):
                group[name].resize(keep, axis=0)
        con = f["connectivity/contacts"]
        csteps = con["step"][...]
        ckeep = int(np.searchsorted(csteps, last_step, side="right"))
        offsets = con["offsets"][: ckeep + 1]
        con["step"].resize(ckeep, axis=0)
        con["time"].resize(ckeep, axis=0)
        con["offsets"].resize(ckeep + 1, axis=0)
        for name in ("pairs", "image", "normal_force", "shear_force"):
            con[name].resize(int(offsets[-1]), axis=0)
        f.flush()

    def _time_groups(self) -> Iterator[h5py.Group]:
        discs = self.f["particles/discs"]
        for name in ("position", "velocity", "angular_velocity") + self.optional_fields:
            yield discs[name]
        yield discs["box/edges"]
        for name in ("strain", "velocity_gradient", "stress", "phase"):
            yield self.f["observables"][name]

    # -- writing ---------------------------------------------------------------------------------
    @property
    def n_frames(self) -> int:
        return int(self.f["particles/discs/position/step"].shape[0]) + len(self._frames)

    def write_frame(self, *, step: int, time: float, strain: float, phase: int,
                    position: np.ndarray, velocity: np.ndarray, angular_velocity: np.ndarray,
                    box: np.ndarray, velocity_gradient: np.ndarray, stress: np.ndarray,
                    nonaffine_displacement: Optional[np.ndarray] = None,
                    fluctuating_velocity: Optional[np.ndarray] = None,
                    contacts: Optional[ContactFrame] = None) -> None:
        """Append one frame; ``contacts`` adds a contact frame at the same step."""
        values = {"position": position, "velocity": velocity, "angular_velocity": angular_velocity,
                  "nonaffine_displacement": nonaffine_displacement,
                  "fluctuating_velocity": fluctuating_velocity}
        for name in self.optional_fields:
            if values[name] is None:
                raise ValueError(f"this trajectory stores {name}; pass it with every frame")
        frame = {k: np.array(values[k], dtype=np.float64)
                 for k in ("position", "velocity", "angular_velocity") + self.optional_fields}
        frame.update(step=int(step), time=float(time), strain=float(strain), phase=int(phase),
                     box=np.array(box, np.float64), velocity_gradient=np.array(velocity_gradient, np.float64),
                     stress=np.array(stress, np.float64))
        self._frames.append(frame)
        # the same bytes, in the same order, as _rehash reads back from the file
        self._hash_frame([frame[k] for k in ("position", "velocity", "angular_velocity") + self.optional_fields]
                         + [np.int64(frame["step"]), np.float64(frame["time"]), np.float64(frame["strain"]),
                            np.int8(frame["phase"]), frame["box"], frame["velocity_gradient"], frame["stress"]])
        if contacts is not None:
            cf = ContactFrame(np.asarray(contacts.pairs, np.int32).reshape(-1, 2),
                              np.asarray(contacts.image, np.int32).reshape(-1, 2),
                              np.asarray(contacts.normal_force, np.float64).reshape(-1, 2),
                              np.asarray(contacts.shear_force, np.float64).reshape(-1, 2))
            self._contact_frames.append((int(step), float(time), cf))
            self._hash_contact(int(step), float(time), [cf.pairs, cf.image, cf.normal_force, cf.shear_force])
        if len(self._frames) >= self._block:
            self._write_block()

    def _write_block(self) -> None:
        frames, self._frames = self._frames, []
        if frames:
            steps = np.array([fr["step"] for fr in frames], np.int64)
            times = np.array([fr["time"] for fr in frames], np.float64)
            discs = self.f["particles/discs"]
            obs = self.f["observables"]
            targets = [(discs[k], k) for k in ("position", "velocity", "angular_velocity") + self.optional_fields]
            targets += [(discs["box/edges"], "box"), (obs["strain"], "strain"),
                        (obs["velocity_gradient"], "velocity_gradient"), (obs["stress"], "stress"),
                        (obs["phase"], "phase")]
            for k, (g, key) in enumerate(targets):
                _append_rows(g["step"], steps)
                _append_rows(g["time"], times)
                if k == 1:
                    faults.point("frame_write")  # halfway through a block (tests)
                _append_rows(g["value"], np.array([fr[key] for fr in frames]))
        cframes, self._contact_frames = self._contact_frames, []
        if cframes:
            con = self.f["connectivity/contacts"]
            _append_rows(con["step"], np.array([c[0] for c in cframes], np.int64))
            _append_rows(con["time"], np.array([c[1] for c in cframes], np.float64))
            off = con["offsets"]
            last = int(off[off.shape[0] - 1])
            _append_rows(off, last + np.cumsum([c[2].n for c in cframes]).astype(np.int64))
            for name in ("pairs", "image", "normal_force", "shear_force"):
                _append_rows(con[name], np.concatenate([getattr(c[2], name) for c in cframes]))

    def flush(self) -> None:
        """Write the buffered frames, flush the file and fsync it (before a checkpoint: the
        checkpoint must never be on disk ahead of the frames it counts)."""
        self._write_block()
        self.f.flush()
        _fsync_h5(self.f)

    def set_attr(self, key: str, value: Any) -> None:
        """Record run metadata (wall time, ...) in /parameters."""
        self.f["parameters"].attrs[key] = value

    def close(self) -> Path:
        """Finish the file and move it to its final name; returns that name."""
        self._write_block()
        self.f.flush()
        _fsync_h5(self.f)
        self.f.close()
        faults.point("publish")  # closed, not yet renamed (tests)
        os.replace(self.tmp, self.path)
        _fsync_dir(self.path.parent)
        return self.path

    def abandon(self) -> None:
        """Close without publishing (the partial file stays for a resume; unflushed frames are lost)."""
        self._frames, self._contact_frames = [], []
        try:
            self.f.close()
        except Exception:  # pragma: no cover - already closed
            pass


def _fsync_h5(f: h5py.File) -> None:
    """fsync an open HDF5 file (sec2 driver: the handle is the POSIX descriptor)."""
    try:
        fd = f.id.get_vfd_handle()
    except Exception:  # pragma: no cover - another driver; flush() is all we can do
        return
    if isinstance(fd, int) and fd >= 0:
        os.fsync(fd)


def _fsync_dir(folder: Path) -> None:
    """fsync a folder, so that a rename in it survives a power loss."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # pragma: no cover
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _check_format(f: h5py.File, name: str) -> None:
    par = f.get("parameters")
    fmt = par.attrs.get("format") if par is not None else None
    if fmt != FORMAT:
        raise TrajectoryFormatError(f"{name}: not a {FORMAT} file (parameters/format = {fmt!r})")
    ver = int(par.attrs.get("format_version", -1))
    if ver != FORMAT_VERSION:
        raise TrajectoryFormatError(
            f"{name}: trajectory format version {ver}, this harness reads version {FORMAT_VERSION}; "
            f"re-run the engine or convert the file")


class Trajectory:
    """Reader of ``trajectory.h5``. Per-frame particle arrays are read lazily, frame by frame."""

    def __init__(self, path: Union[str, Path]):
        self.path = Path(path)
        try:
            self.f = h5py.File(self.path, "r")
        except OSError as exc:
            raise TrajectoryFormatError(f"{self.path}: cannot open as HDF5 ({exc})") from None
        try:
            _check_format(self.f, str(self.path))
        except Exception:
            self.f.close()
            raise
        discs = self.f["particles/discs"]
        par = self.f["parameters"]
        self.radius: np.ndarray = discs["radius"][...]
        self.mass: np.ndarray = discs["mass"][...]
        self.inertia: np.ndarray = discs["inertia"][...]
        self.step: np.ndarray = discs["position/step"][...]
        self.time: np.ndarray = discs["position/time"][...]
        self.box: np.ndarray = discs["box/edges/value"][...]
        obs = self.f["observables"]
        self.strain: np.ndarray = obs["strain/value"][...]
        self.velocity_gradient: np.ndarray = obs["velocity_gradient/value"][...]
        self.stress: np.ndarray = obs["stress/value"][...]
        self.phase: np.ndarray = obs["phase/value"][...]
        self.engine: str = str(par.attrs["engine"])
        self.engine_version: str = str(par.attrs["engine_version"])
        self.case_hash: str = str(par.attrs["case_hash"])
        self.dt: float = float(par.attrs["dt"])
        self.lz: float = float(par.attrs["lz"])
        self.extra: dict = json.loads(par.attrs.get("extra", "{}"))
        self.attrs: dict = {k: par.attrs[k] for k in par.attrs}
        raw = par["case_text"][()]
        self.case_text: str = raw.decode() if isinstance(raw, bytes) else str(raw)
        con = self.f["connectivity/contacts"]
        self.contact_step: np.ndarray = con["step"][...]
        self.contact_time: np.ndarray = con["time"][...]
        self._offsets: np.ndarray = con["offsets"][...]

    # -- shape -----------------------------------------------------------------------------------
    @property
    def n_frames(self) -> int:
        return int(self.step.shape[0])

    @property
    def n_particles(self) -> int:
        return int(self.radius.shape[0])

    def has(self, name: str) -> bool:
        """Whether the optional per-frame field ``name`` is stored."""
        return name in self.f["particles/discs"]

    # -- bursts ----------------------------------------------------------------------------------
    @property
    def has_bursts(self) -> bool:
        """Whether the file holds at least one burst (``/bursts``)."""
        bu = self.f.get("bursts")
        return bu is not None and bu["origin_step"].shape[0] > 0

    @property
    def burst_lags(self) -> np.ndarray:
        """Steps after the origin of each burst record [K] (empty without bursts)."""
        bu = self.f.get("bursts")
        return bu["lags"][...] if bu is not None else np.zeros(0, np.int64)

    @property
    def burst_origin_step(self) -> np.ndarray:
        bu = self.f.get("bursts")
        return bu["origin_step"][...] if bu is not None else np.zeros(0, np.int64)

    def burst_increment(self, b: int) -> np.ndarray:
        """[K,N,2] non-affine increments of burst ``b`` (length units, float64)."""
        return np.asarray(self.f["bursts/nonaffine_increment"][b], np.float64)

    # -- frames ----------------------------------------------------------------------------------
    def _frame(self, name: str, k: Union[int, slice]) -> np.ndarray:
        return self.f["particles/discs"][name]["value"][k]

    def position(self, k: Union[int, slice]) -> np.ndarray:
        return self._frame("position", k)

    def velocity(self, k: Union[int, slice]) -> np.ndarray:
        return self._frame("velocity", k)

    def angular_velocity(self, k: Union[int, slice]) -> np.ndarray:
        return self._frame("angular_velocity", k)

    def nonaffine_displacement(self, k: Union[int, slice]) -> Optional[np.ndarray]:
        return self._frame("nonaffine_displacement", k) if self.has("nonaffine_displacement") else None

    def fluctuating_velocity(self, k: Union[int, slice]) -> Optional[np.ndarray]:
        return self._frame("fluctuating_velocity", k) if self.has("fluctuating_velocity") else None

    def contacts(self, c: int) -> ContactFrame:
        """Contacts of contact frame ``c`` (see ``contact_step`` for its step)."""
        con = self.f["connectivity/contacts"]
        a, b = int(self._offsets[c]), int(self._offsets[c + 1])
        return ContactFrame(con["pairs"][a:b], con["image"][a:b], con["normal_force"][a:b],
                            con["shear_force"][a:b])

    def contacts_at_step(self, step: int) -> Optional[ContactFrame]:
        """Contacts stored at ``step``, or None."""
        idx = np.searchsorted(self.contact_step, step)
        if idx < self.contact_step.shape[0] and self.contact_step[idx] == step:
            return self.contacts(int(idx))
        return None

    def close(self) -> None:
        self.f.close()

    def __enter__(self) -> "Trajectory":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
