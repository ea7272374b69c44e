# How many discs does each observable need? N from 250 to 8000 at I = 1e-3 over eight packings,
# each observable against N with its cost and its large-N limit.
#
# Why this setting and not cases/paper_dt_k1e4.yaml scaled down: the paper's line (1e-7 strain
# per step) costs 2.2e7 steps per run, 12.6 times the 1.75e6 of the demo at I = 1e-3; eight
# packings at N = 8000 would alone take 16 core-hours. I = 1e-3 is the slowest inertial number
# of the quasistatic sweep (README "Speed against accuracy") and the setting of seeds_slow.yaml,
# whose error calibration it reuses; the fit is a + b N^-1/2 (finite_size_exponent).
#
# Compute (`--estimate`; 40 ns per particle-step on one free core; the ns grow ~10 % from 1000
# to 8000 discs): 48 runs (6 sizes x 8 packings), 2.2e11 particle-steps = 8810 s of stepping
# (N = 8000: 1.4e10 particle-steps, 560 s per run; N = 250: 17 s); with
# preparation and analysis (~5 s per 1000 discs) about 2.6 core-hours, 1.3 hours on 2 workers.
# YADE would need ~11.5 times as long (460 ns per particle-step): ~28 core-hours.
name: system_size
description: >
  The demo case at inertial number 1e-3 (diameters in [1, 3], mu = 0.5, P0 = 10, kn/P0 = 1e3,
  strain 2) with 250 to 8000 discs, each size on the eight packings 401-408: each observable
  against N, fitted as a + b N^-1/2 weighted by the between-seed errors (the limit a with its
  error and a chi^2 test; "no trend" or "poor fit" instead of an extrapolation where the data
  say so), and the smallest N within each tolerance of the limit.
base: ../demo.yaml
engines: [reference]
axes:
  packing.n_particles: [250, 500, 1000, 2000, 4000, 8000]
  protocol.shear.inertial_number: [1.0e-3]
ensemble:
  seeds: [401, 402, 403, 404, 405, 406, 407, 408]
  level: 0.01
reference:
  packing.n_particles: 8000
  protocol.shear.inertial_number: 1.0e-3
observables: [solid_fraction, coordination, coordination_nonrattler, friction_coefficient,
              flatness_short, flatness_long, spectral_exponent, diffusion_exponent]
