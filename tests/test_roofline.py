"""harness.roofline: the per-particle-step counts follow the engine's arrays and the pair and
body counts; the bounds are counts over rates."""
from __future__ import annotations

import ast
import inspect
import math
import re
import textwrap

import numpy as np
import pytest

from harness.roofline import (DIVS_PER_BODY, DIVS_PER_CONTACT, FLOPS_PER_BODY, FLOPS_PER_CONTACT,
                              FLOPS_PER_SLOT, INDIRECT_ADDS_PER_CONTACT,
                              INDIRECT_LOADS_PER_CONTACT, INDIRECT_LOADS_PER_SLOT,
                              INDIRECT_STORES_PER_CONTACT, MULADD_FLOPS_PER_ELEMENT,
                              SQRTS_PER_CONTACT, SQRTS_PER_SLOT, THREADED_INDIRECT, bounds_ns,
                              engine_counts, format_roofline, machine_bounds)


@pytest.fixture(scope="module")
def sheared():
    from reference_engine.prepare import CompactionSpec, PackingSpec, compact, loose_packing
    from reference_engine.simulate import MODE_SHEAR, EngineParams, Simulation

    dt = 0.1 * math.sqrt(math.pi * 0.25 / (1e4 * 1.5))
    p = EngineParams(dt=dt, young=1e4, poisson=0.5, friction_angle=math.atan(0.5), lz=10.0)
    state = compact(loose_packing(PackingSpec(n=200, d_min=1.0, d_max=3.0, seed=3)), p,
                    CompactionSpec(pressure=10.0, strain_rate_max=0.05))
    sim = Simulation(state, p)
    sim.run(300, mode=MODE_SHEAR, p0=10.0, gain=1.0, rate_max=0.02, shear_rate=0.01)
    return sim


def test_counts_follow_the_slots_contacts_and_array_layout(sheared):
    c = engine_counts(sheared)
    slots, contacts = c["slots_per_particle"], c["contacts_per_particle"]
    assert 1.0 < slots < 4.0 and 0.5 < contacts <= slots
    assert c["flops"] == pytest.approx(slots * FLOPS_PER_SLOT + contacts * FLOPS_PER_CONTACT
                                       + FLOPS_PER_BODY)
    assert c["divs"] == pytest.approx(contacts * DIVS_PER_CONTACT + DIVS_PER_BODY)
    assert c["sqrts"] == pytest.approx(slots * SQRTS_PER_SLOT + contacts * SQRTS_PER_CONTACT)
    # per slot int32 i, j, image (2), uint8 flag: 17 B; per contact float64 pairs: n_old and
    # F_s read and written, kn ks read, Fn written: 96 B; per body 304 B (the module's tables)
    assert c["bytes_serial"] == pytest.approx(17 * slots + 96 * contacts + 304)
    assert c["bytes_threaded"] > c["bytes_serial"]
    a = c["indirect_serial"]
    assert a["loads"] == pytest.approx(slots * INDIRECT_LOADS_PER_SLOT
                                       + contacts * INDIRECT_LOADS_PER_CONTACT)
    assert a["stores"] == pytest.approx(contacts * INDIRECT_STORES_PER_CONTACT)
    assert a["adds"] == pytest.approx(contacts * INDIRECT_ADDS_PER_CONTACT)
    # threaded: no adds into bodies (per-slot stores and a per-body gather instead)
    t = c["indirect_threaded"]
    assert t["adds"] == pytest.approx(0.0)
    assert t["loads"] == pytest.approx(a["loads"] + slots * THREADED_INDIRECT["loads_per_slot"])
    assert t["stores"] > a["stores"]


def test_bounds_are_counts_over_rates():
    counts = {"flops": 200.0, "sqrts": 2.0, "divs": 6.0, "bytes_serial": 600.0,
              "bytes_threaded": 900.0, "n": 4000, "slots_per_particle": 2.0,
              "contacts_per_particle": 1.2, "memory_bytes_per_particle": 1000.0}
    machine = {"bandwidth_gb_s": {"footprint, 1 thread": 100.0, "footprint, 2 threads": 150.0,
                                  "main memory, 1 thread": 15.0, "main memory, 2 threads": 20.0},
               "flops_g_s": {"1 thread": 20.0, "2 threads": 40.0}, "sqrt_ns": 1.0, "div_ns": 1.5}
    one = bounds_ns(counts, machine, 1)
    assert one["memory_ns"] == pytest.approx(6.0)
    assert one["arithmetic_ns"] == pytest.approx(10.0 + 2.0 + 9.0)
    two = bounds_ns(counts, machine, 2)
    assert two["memory_ns"] == pytest.approx(6.0) and two["arithmetic_ns"] == pytest.approx(10.5)
    text = format_roofline({"counts": counts, "machine": machine, "flavours": [
        {"variant": "exact", "threads": 1, "ns_per_particle_step": 42.0, **one,
         "times_the_bound": 2.0}]})
    assert "| exact | 1 | 42.0 | 6.0 | 21.0 | 2.0 |" in text
    assert "200 adds and multiplies" in text and not np.isnan(one["memory_ns"])


def test_indirect_bound_is_counts_times_costs():
    counts = {"flops": 200.0, "sqrts": 2.0, "divs": 6.0, "bytes_serial": 600.0,
              "bytes_threaded": 900.0, "n": 4000, "slots_per_particle": 2.0,
              "contacts_per_particle": 1.2, "memory_bytes_per_particle": 1000.0,
              "indirect_serial": {"loads": 50.0, "stores": 6.0, "adds": 8.0},
              "indirect_threaded": {"loads": 60.0, "stores": 10.0, "adds": 0.0}}
    machine = {"bandwidth_gb_s": {"footprint, 1 thread": 100.0, "footprint, 2 threads": 150.0},
               "flops_g_s": {"1 thread": 20.0, "2 threads": 40.0}, "sqrt_ns": 1.0, "div_ns": 1.5,
               "indirect_load_ns": 0.5, "indirect_store_ns": 1.0, "indirect_add_ns": 2.0}
    one = bounds_ns(counts, machine, 1)
    assert one["indirect_ns"] == pytest.approx(25.0 + 6.0 + 16.0)
    two = bounds_ns(counts, machine, 2)
    assert two["indirect_ns"] == pytest.approx((30.0 + 10.0) / 2)
    text = format_roofline({"counts": counts, "machine": machine, "flavours": [
        {"variant": "exact", "threads": 1, "ns_per_particle_step": 94.0, **one,
         "times_the_bound": 2.0}]})
    assert "| exact | 1 | 94.0 | 6.0 | 21.0 | 47.0 | 2.0 |" in text
    assert "50.0 loads, 6.0 stores, 8.0 adds" in text


def test_indirect_costs_are_measured_on_the_engines_lists(sheared):
    m = int(sheared.iv[0])
    got = machine_bounds(1e6, threads=(1,), slot_bodies=(sheared.lst_i[:m], sheared.lst_j[:m]),
                         contact_slots=np.flatnonzero(sheared.act[:m]), n_bodies=sheared.n)
    for key in ("indirect_load_ns", "indirect_store_ns", "indirect_add_ns"):
        # a real access costs more than nothing and less than a main-memory miss (~100 ns)
        assert 0.0 < got[key] < 100.0
    assert "indirect_load_ns" not in machine_bounds(1e6, threads=(1,))


def test_division_and_sqrt_kernels_use_the_engines_error_model():
    # numba's default error model checks each division for zero, which keeps the measuring loop
    # scalar (3.8x the cost of the engine's vectorised divisions, measured): the bound would
    # then not be the engine's
    from harness.roofline import _kernels
    from reference_engine import kernels

    _, _, _, sqrts, divs, *_ = _kernels()
    for fn in (sqrts, divs):
        assert fn.targetoptions.get("error_model") == "numpy"
    assert kernels.advance_exact.targetoptions.get("error_model") == "numpy"


def test_arithmetic_rate_loop_has_the_flops_it_is_credited_with():
    # the rate is MULADD_FLOPS_PER_ELEMENT x elements / time: the constant must be the adds,
    # subtractions and multiplies written in the loop's body
    from harness.roofline import _kernels

    muladd = _kernels()[2]
    tree = ast.parse(textwrap.dedent(inspect.getsource(muladd.py_func)))
    inner = [f for f in ast.walk(tree) if isinstance(f, ast.For)
             and not any(isinstance(g, ast.For) for b in f.body for g in ast.walk(b))]
    assert len(inner) == 1
    ops = [n for b in inner[0].body for n in ast.walk(b)
           if isinstance(n, ast.BinOp) and isinstance(n.op, (ast.Add, ast.Sub, ast.Mult))]
    assert len(ops) == MULADD_FLOPS_PER_ELEMENT


def test_arithmetic_rate_loop_vectorises_without_fused_multiply_add():
    # a scalar loop would measure a rate the engine's vectorised law beats, and a fused
    # multiply-add one the exact flavour may not use (no contraction)
    from numba import njit

    from harness.roofline import _kernels

    # compiled again, uncached: numba inspects no code loaded from its cache
    measured = _kernels()[2]
    muladd = njit(cache=False, **{k: v for k, v in measured.targetoptions.items()
                                  if k not in ("cache", "nopython")})(measured.py_func)
    muladd(np.ones((1, 64)), np.ones((1, 64)), 0.5, 0.25, 1, 1)
    ir = "".join(muladd.inspect_llvm().values())
    assert re.search(r"fmul[^\n]*<\d+ x double>", ir)
    assert re.search(r"fadd[^\n]*<\d+ x double>", ir)
    # contraction would be allowed by fast-math flags and done by the backend (vfmadd)
    assert not re.search(r"fmul (fast|contract)", ir)
    assert "vfmadd" not in "".join(muladd.inspect_asm().values())
