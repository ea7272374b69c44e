# How large may the time step be? dt_factor (dt / sqrt(m_min/kn_max)) from 0.02 up to the
# stability bound, in both arithmetic flavours, at the demo's setting, over sixteen packings.
#
# The bound. Validation refuses dt_factor >= sqrt(2/(3 poisson)) = 1.1547 at poisson 0.5 (the
# linear bound of the tangential mode of two rolling discs: harness/case.py dt_factor_bound,
# enforced in harness/case_rules.py) unless numerics.beyond_linear_bound is true, as it is here.
# The measured bound is higher: 2.20 with friction and rotation, no damping (2.45 with the
# preparation's damping 0.2), bisected on 200 dense discs over 4000 steps by `python -m
# harness.stability` into reports/stability.json (critical_dt; README "Stability at the
# extremes"). The steps 1.3 and 1.5 lie between the two. 1.7 was tried and is left out: each
# point prepares its packing at its own step, and at 1.7 none of the 8 packings tried settled
# (the compaction ended its 2 M steps with an unbalanced force of 0.15 to 0.24, target 0.01).
# flatness_short is the flatness of the one-step (instantaneous) fluctuating velocity, so its
# window shrinks with the step; alpha is fitted on the same window [2e-4, 0.1] at every step.
#
# Compute (`harness sweep cases/sweeps/time_step.yaml --estimate`; 40 ns per particle-step on one
# free core): 320 runs (10 steps x 2 flavours x 16 packings), 5.1e10 particle-steps = 2060 s of
# stepping (dt_factor 0.02: 874 k steps per run, 35 s; 1.5: 12 k steps); measured for the first
# eight steps: 0.53 core-hours, 20 min on 2 workers (the fast flavour steps 1 to 26 % faster).
name: time_step
description: >
  The demo case (1000 discs, diameters in [1, 3], mu = 0.5, P0 = 10, I = 1e-2, kn/P0 = 1e3,
  strain 2) at ten time steps from dt_factor 0.02 to 1.5 (past the linear bound 1.155) and in
  the exact and fast (fastmath) flavours, each on the sixteen packings 101-116: every observable's paired difference from the
  finest exact step with its between-seed error, and the cost in seconds of stepping.
base: ../demo.yaml
engines: [reference]
axes:
  numerics.dt_factor: [0.02, 0.05, 0.1, 0.2, 0.4, 0.7, 1.0, 1.1, 1.3, 1.5]
  numerics.variant: [exact, fast]
  # lets validation accept 1.3 and 1.5, past the linear bound 1.155 and below the measured 2.20 (a
  # permission, not a setting: it renames no point, so the finished runs are reused)
  numerics.beyond_linear_bound: [true]
  # alpha on the same window at every step: the demo's 1e-4 is shorter than one step above
  # dt_factor 0.87 (1.26e-4 strain at 1.1), so the fit starts at 2e-4 (harness validate says so)
  analysis.diffusion_tau_min: [2.0e-4]
ensemble:
  seeds: [101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115, 116]
  level: 0.01
reference:
  numerics.dt_factor: 0.02
  numerics.variant: exact
  analysis.diffusion_tau_min: 2.0e-4
observables: [solid_fraction, coordination, coordination_nonrattler, friction_coefficient,
              flatness_short, flatness_long, spectral_exponent, diffusion_exponent]
