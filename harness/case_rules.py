"""Rules of a case that involve several fields (:func:`cross_field_problems`), and the cell-size
bounds they use; the schema itself is :mod:`harness.case`.

Each rule returns the field path it concerns, so that the loader (:mod:`harness.caseio`) can
point at the YAML line.
"""
from __future__ import annotations

import math

from harness.case import (Case, ExplicitPacking, GeneratedPacking, dt_factor_bound, mean_diameter,
                          radius_bounds)


def estimated_dense_cell(case: Case) -> tuple[float, float]:
    """Cell width and height [length] once compacted (solid fraction 0.85, an upper bound)."""
    p = case.packing
    if isinstance(p, ExplicitPacking):
        return p.cell[0], p.cell[1]
    area = p.n_particles * p.diameter.mean_area / 0.85
    width = math.sqrt(area / p.aspect_ratio)
    return width, width * p.aspect_ratio


def minimum_cell_size(case: Case) -> float:
    """Smallest cell side [length] the engines accept for this case.

    The reference engine needs every pair to have a unique image within the cutoff
    ``2 r_max + skin``, i.e. a cell wider than twice that. YADE's collider throws when a body's
    swept box spans more than half the cell (docs/yade_step.md §6.4): with the sheared-box enlargement at
    |H_xy/H_xx| <= 1/2 (factor 1.125 on the half size) and its sweep (YADE's default verletDist,
    half the smallest radius, see harness.run_plan), that is ``4 (1.125 r_max + r_min/2)``.
    """
    r_min, r_max = radius_bounds(case)
    skin = case.numerics.skin * mean_diameter(case)
    need = 2.0 * (2.0 * r_max + skin)
    if "yade" in case.engines:
        need = max(need, 4.0 * (1.125 * r_max + 0.5 * r_min))
    return need


def cross_field_problems(case: Case) -> list[tuple[tuple, str]]:
    """Rules that involve several fields: a list of (field path, message); empty when valid."""
    out: list[tuple[tuple, str]] = []
    p, m, pr, nu = case.packing, case.material, case.protocol, case.numerics

    if isinstance(p, GeneratedPacking) and p.diameter.d_max < p.diameter.d_min:
        out.append((("packing", "diameter", "d_max"),
                    f"must be >= d_min = {p.diameter.d_min:g} (found {p.diameter.d_max:g})"))
    if (m.friction_coefficient is None) == (m.friction_angle is None):
        out.append((("material",), "give exactly one of friction_coefficient and friction_angle"))

    phases = [k for k in ("compaction", "shear", "free") if getattr(pr, k) is not None]
    if not phases:
        out.append((("protocol",), "give at least one of compaction, shear, free"))
    if pr.free is not None and (pr.shear is not None or pr.compaction is not None):
        out.append((("protocol", "free"), "free motion cannot be combined with compaction or shear"))
    if isinstance(p, GeneratedPacking) and pr.preparation is None:
        out.append((("protocol",), "a generated packing needs protocol.preparation (compaction to P0)"))
    if isinstance(p, ExplicitPacking) and pr.preparation is not None:
        out.append((("protocol", "preparation"), "an explicit scene is used as given; remove preparation"))
    if not m.rotation:
        if m.friction_angle_rad == 0.0:
            out.append((("material", "rotation"),
                        "has no effect without friction (a frictionless disc feels no torque); "
                        "remove it or give a friction coefficient > 0"))
        others = [e for e in case.engines if e != "reference"]
        if others:
            out.append((("material", "rotation"),
                        f"false is implemented by the reference engine only; drop "
                        f"{', '.join(others)} from engines"))
    if "yade" in case.engines and m.poisson == 0.0:
        out.append((("material", "poisson"),
                    "YADE computes ks = 2 ksa ksb/(ksa + ksb) = 0/0 = NaN when poisson is 0; "
                    "use a small positive value or drop yade from engines"))
    needs_p0 = pr.preparation is not None or pr.compaction is not None or (
        pr.shear is not None and (pr.shear.volume == "servo" or pr.shear.inertial_number is not None))
    if nu.strain_per_step is not None and pr.shear is None:
        out.append((("numerics", "strain_per_step"), "needs a shear phase (protocol.shear); remove it"))
    if needs_p0 and pr.pressure is None:
        out.append((("protocol",), "the servo and the inertial number need protocol.pressure (P0)"))
    if pr.shear is not None:
        s = pr.shear
        if nu.strain_per_step is not None:
            given = [k for k in ("inertial_number", "shear_rate") if getattr(s, k) is not None]
            if given:
                out.append((("protocol", "shear", given[0]),
                            "over-specified: numerics.strain_per_step with dt (numerics.dt_factor and "
                            "material.young) already fixes the shear rate and the inertial number; "
                            f"remove {given[0]} (or strain_per_step)"))
        elif (s.inertial_number is None) == (s.shear_rate is None):
            out.append((("protocol", "shear"), "give exactly one of inertial_number, shear_rate and "
                        "numerics.strain_per_step"))
        if s.volume == "servo" and s.strain_rate_max is None:
            out.append((("protocol", "shear"), "the sigma_yy servo needs strain_rate_max"))
        if s.volume == "fixed" and s.strain_rate_max is not None:
            out.append((("protocol", "shear", "strain_rate_max"), "not used with volume: fixed; remove it"))

    bound = dt_factor_bound(m)
    if nu.dt_factor >= bound and not nu.beyond_linear_bound:
        out.append((("numerics", "dt_factor"),
                    f"must be < {bound:.4f}, the leapfrog stability bound for poisson={m.poisson:g}"
                    f"{'' if m.rotation else ' without rotation'} "
                    f"(found {nu.dt_factor:g}); typical values are 0.05-0.3 (set "
                    "numerics.beyond_linear_bound: true to measure a larger step)"))

    o = nu.output
    if (o.frame_steps is None) == (o.frame_strain is None):
        out.append((("numerics", "output"), "give exactly one of frame_steps and frame_strain"))
    if o.frame_strain is not None and pr.shear is None:
        out.append((("numerics", "output", "frame_strain"), "needs a shear phase; use frame_steps"))

    width, height = estimated_dense_cell(case)
    need = minimum_cell_size(case)
    if not min(width, height) >= need:  # also when the size is nan (extreme diameters)
        if isinstance(p, GeneratedPacking):
            scale = (need / min(width, height)) ** 2 if min(width, height) > 0 else math.inf
            n_need = p.n_particles * scale
            hint = f"use n_particles >= {math.ceil(n_need)} or" if math.isfinite(n_need) else "use"
            out.append((("packing", "n_particles"),
                        f"N={p.n_particles} gives a compacted cell about {min(width, height):.3g} wide; "
                        f"the engines need at least {need:.3g} (unique periodic images; YADE's collider): "
                        f"{hint} a smaller d_max"))
        else:
            out.append((("packing", "cell"),
                        f"cell {min(width, height):.3g} is smaller than {need:.3g} "
                        f"(twice the contact cutoff 2 r_max + skin, or YADE's collider limit)"))

    a = case.analysis
    if a.tau_min is not None and a.tau_min >= a.tau_max:
        out.append((("analysis", "tau_min"), f"must be < tau_max = {a.tau_max:g} (found {a.tau_min:g})"))
    if a.spectrum_k_min is not None and a.spectrum_k_min >= a.spectrum_k_max:
        out.append((("analysis", "spectrum_k_min"),
                    f"must be < spectrum_k_max = {a.spectrum_k_max:g} (found {a.spectrum_k_min:g})"))
    if (a.diffusion_tau_min is not None and a.diffusion_tau_max is not None
            and a.diffusion_tau_min >= a.diffusion_tau_max):
        out.append((("analysis", "diffusion_tau_min"),
                    f"must be < diffusion_tau_max = {a.diffusion_tau_max:g} (found {a.diffusion_tau_min:g})"))
    if len(set(case.engines)) != len(case.engines):
        out.append((("engines",), "an engine is listed twice"))
    e = case.ensemble
    if e is not None:
        if (e.seeds is None) == (e.n_seeds is None):
            out.append((("ensemble",), "give exactly one of seeds and n_seeds"))
        if e.seeds is not None and len(set(e.seeds)) != len(e.seeds):
            out.append((("ensemble", "seeds"), "a seed is listed twice"))
        if e.seeds is not None and e.first_seed is not None:
            out.append((("ensemble", "first_seed"), "only with n_seeds; remove it or use n_seeds"))
        if not isinstance(p, GeneratedPacking):
            out.append((("ensemble",), "an ensemble varies packing.seed: it needs a generated "
                                       "packing (packing.kind: generated)"))
        if case.checks.analytic:
            out.append((("ensemble",), "analytic checks compare one scene with a closed form; "
                                       "remove the ensemble or the analytic checks"))
    if case.checks.engines and len(set(case.engines)) < 2:
        out.append((("checks", "engines"), "engine-against-engine checks need at least two engines in 'engines'"))
    return out
