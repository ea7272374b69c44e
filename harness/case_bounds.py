"""Bounds on what a valid case makes the engines do: time step, step and frame counts, memory.

Each field of a case can be in range while their combination is absurd (a density of 1e308 gives
``dt = inf``, a strain of 1e5 ten billion steps, a frame interval of 1e-300 one frame per step).
:func:`derived_problems` computes the derived quantities in floating point, the way
:func:`harness.run_plan.make_plan` will, and returns one ``(field path, message)`` per quantity
out of bounds, so that ``harness validate`` refuses the case before anything runs.

The memory estimate [bytes] is ``N * ENGINE_BYTES_PER_DISC`` (engine state, neighbour lists and
YADE's bodies: ``harness bench`` measures about 1 kB per disc) plus
``frames * N * ANALYSIS_BYTES_PER_DISC_FRAME`` (the observables hold the non-affine displacement
of every analysed frame, 16 bytes per disc, with working copies) plus the trajectory writer's
buffer, against ``MemTotal`` of ``/proc/meminfo``.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

from harness.case import Case, GeneratedPacking, shear_rate, time_step

MAX_TOTAL_STEPS = 10**9          # about 44 h for 4000 discs at 40 ns per particle-step
MAX_FRAMES = 10**6
ENGINE_BYTES_PER_DISC = 2048
ANALYSIS_BYTES_PER_DISC_FRAME = 64
WRITER_BUFFER_BYTES = 64 * 2**20
#: largest cell strain (servo) or shear strain per time step [-]; the shipped cases use < 1e-4
MAX_STRAIN_PER_STEP = 1e-2


def machine_memory_bytes(meminfo: Path = Path("/proc/meminfo")) -> Optional[int]:
    """``MemTotal`` [bytes] of this machine, or None where /proc/meminfo is not readable."""
    try:
        for line in meminfo.read_text().splitlines():
            if line.startswith("MemTotal:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def _n_particles(case: Case) -> int:
    p = case.packing
    return p.n_particles if isinstance(p, GeneratedPacking) else len(p.bodies)


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB"


def _servo_rate_problems(path: tuple, rate_max: float, dt: float) -> list[tuple[tuple, str]]:
    """The servo's largest cell strain per time step, ``rate_max * dt``, must stay within
    :data:`MAX_STRAIN_PER_STEP` (``rate_max`` [1/time], ``dt`` [time])."""
    rate = rate_max * dt
    if rate <= MAX_STRAIN_PER_STEP:
        return []
    return [(path, f"lets the servo strain the cell by {rate:.3g} per time step (dt = {dt:.3g}); "
                   f"it must stay <= {MAX_STRAIN_PER_STEP:g}: use strain_rate_max <= "
                   f"{MAX_STRAIN_PER_STEP / dt:.3g}")]


def derived_problems(case: Case, memory_bytes: Optional[int] = None) -> list[tuple[tuple, str]]:
    """Derived quantities out of bounds, as (field path, message); empty when all are sane.

    ``memory_bytes``: the machine's memory (default: read from /proc/meminfo)."""
    out: list[tuple[tuple, str]] = []
    pr, nu = case.protocol, case.numerics
    try:
        dt = time_step(case)
    except (ArithmeticError, ValueError):
        dt = math.nan
    if not (math.isfinite(dt) and dt > 0.0):
        return [(("material",), f"gives a time step dt = {dt:g} (dt = dt_factor sqrt(m_min/kn_max), "
                                "m = density pi r^2 thickness, kn = young r); keep density, "
                                "thickness, young and the diameters within a few decades of 1 "
                                "(choose the units)")]
    steps: list[tuple[tuple, float]] = []
    gdot = None
    if pr.compaction is not None:
        steps.append((("protocol", "compaction", "steps"), float(pr.compaction.steps)))
        out += _servo_rate_problems(("protocol", "compaction", "strain_rate_max"),
                                    pr.compaction.strain_rate_max, dt)
    if pr.shear is not None:
        s = pr.shear
        try:
            gdot = shear_rate(case)
            per_step = gdot * dt
        except (ArithmeticError, ValueError):
            per_step = math.nan
        if not (math.isfinite(per_step) and 0.0 < per_step <= MAX_STRAIN_PER_STEP):
            what = "inertial_number" if s.inertial_number is not None else "shear_rate"
            out.append((("protocol", "shear", what),
                        f"gives a shear strain per time step gdot*dt = {per_step:.3g}; it must be in "
                        f"(0, {MAX_STRAIN_PER_STEP:g}]: lower the rate, or check pressure, density and young"))
            return out
        steps.append((("protocol", "shear", "strain"), s.strain / per_step))
        if s.volume == "servo" and s.strain_rate_max is not None:
            out += _servo_rate_problems(("protocol", "shear", "strain_rate_max"),
                                        s.strain_rate_max, dt)
    if pr.free is not None:
        steps.append((("protocol", "free", "duration"), pr.free.duration / dt))
    for path, n in steps:
        if not n >= 0.5:  # make_plan rounds; below one half is zero steps
            out.append((path, f"is shorter than one time step (dt = {dt:.3g}, {n:.3g} steps)"))
    total = sum(n for _, n in steps)
    if not total <= MAX_TOTAL_STEPS:
        path = max(steps, key=lambda t: t[1])[0] if steps else ("protocol",)
        out.append((path, f"makes {total:.3g} time steps in all (dt = {dt:.3g}); at most "
                          f"{MAX_TOTAL_STEPS:.0e}: shorten the run, raise the rate or dt_factor"))
    if out:
        return out

    o = nu.output
    if o.frame_steps is not None:
        every = float(o.frame_steps)
        every_path: tuple = ("numerics", "output", "frame_steps")
    else:
        assert o.frame_strain is not None and gdot is not None
        every = o.frame_strain / (gdot * dt)
        every_path = ("numerics", "output", "frame_strain")
        if not every >= 0.5:
            return [(every_path, f"{o.frame_strain:g} is less than the shear strain of one time step "
                                 f"(gdot*dt = {gdot * dt:.3g}); use frame_strain >= {gdot * dt:.3g} "
                                 "or frame_steps: 1")]
        if not math.isfinite(every):
            return [(every_path, f"{o.frame_strain:g} is more than the whole run; use a frame_strain "
                                 "below the shear strain")]
    every_i = max(1, round(every))
    frames = 1 + sum(math.ceil(n / every_i) for _, n in steps if math.isfinite(n))
    if frames > MAX_FRAMES:
        return [(every_path, f"gives {frames:.3g} frames; at most {MAX_FRAMES:.0e}: write frames "
                             f"less often (every {math.ceil(total / MAX_FRAMES)} steps or more)")]

    n = _n_particles(case)
    need = n * ENGINE_BYTES_PER_DISC + frames * n * ANALYSIS_BYTES_PER_DISC_FRAME + WRITER_BUFFER_BYTES
    have = machine_memory_bytes() if memory_bytes is None else memory_bytes
    if have is not None and need > have:
        path = ("packing", "n_particles") if isinstance(case.packing, GeneratedPacking) else every_path
        out.append((path, f"{n} discs and {frames} frames need about {_gib(need)} of memory; this "
                          f"machine has {_gib(have)}: use fewer discs or fewer frames"))
    return out
