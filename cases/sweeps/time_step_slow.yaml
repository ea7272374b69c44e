# How large may the time step be at a slower shear? dt_factor from 0.02 up to the stability bound,
# in both arithmetic flavours, at I = 1e-3 (the slower setting of seeds_slow.yaml), over eight
# packings.
#
# The bound: as in time_step.yaml (validation: dt_factor < sqrt(2/(3 poisson)) = 1.1547 unless
# numerics.beyond_linear_bound, granted here; measured 2.20 with friction and rotation, no
# damping: reports/stability.json, critical_dt), so the steps go on to 1.3 and 1.5 (at 1.7 the
# preparation does not settle: time_step.yaml). At I = 1e-3 one step of dt_factor 1.5 is 1.7e-5
# strain, so the demo's alpha window [1e-4, 0.1] fits every step.
#
# Compute (`--estimate`; 40 ns per particle-step on one free core): 160 runs (10 steps x 2
# flavours x 8 packings), 2.6e11 particle-steps = 10300 s of stepping (dt_factor 0.02: 8.7 M
# steps, 350 s per run; 1.5: 117 k steps); with ~8 s of preparation and analysis per run about
# 3.2 core-hours, 1.7 hours on 2 workers; measured: 2.90 core-hours, 91 min on 2 workers
# (reports/sweeps/time_step_slow/sweep.json, compute). Interrupted, a rerun reuses every
# finished run.
name: time_step_slow
description: >
  The demo case at inertial number 1e-3 (1000 discs, diameters in [1, 3], mu = 0.5, P0 = 10,
  kn/P0 = 1e3, strain 2) at ten time steps from dt_factor 0.02 to 1.5 (past the linear bound
  1.155) and in the exact and fast (fastmath) flavours, each on the eight packings 201-208: every observable's paired
  difference from the finest exact step with its between-seed error, and the cost.
base: ../demo.yaml
engines: [reference]
axes:
  numerics.dt_factor: [0.02, 0.05, 0.1, 0.2, 0.4, 0.7, 1.0, 1.1, 1.3, 1.5]
  numerics.variant: [exact, fast]
  # lets validation accept 1.3 and 1.5, past the linear bound 1.155 and below the measured 2.20 (a
  # permission, not a setting: it renames no point, so the finished runs are reused)
  numerics.beyond_linear_bound: [true]
  protocol.shear.inertial_number: [1.0e-3]
ensemble:
  seeds: [201, 202, 203, 204, 205, 206, 207, 208]
  level: 0.01
reference:
  numerics.dt_factor: 0.02
  numerics.variant: exact
  protocol.shear.inertial_number: 1.0e-3
observables: [solid_fraction, coordination, coordination_nonrattler, friction_coefficient,
              flatness_short, flatness_long, spectral_exponent, diffusion_exponent]
