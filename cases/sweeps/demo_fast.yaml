# The null for engine-against-engine differences on the demo: the reference engine's fast
# (fastmath) flavour on the sixteen packings of demo_ensemble.yaml. Exact and fast start from the
# same state and differ only in rounding, so their per-seed differences show how far one engine
# drifts from itself once the trajectories have parted.
name: demo_fast
description: >
  The demo case from the sixteen packings of cases/sweeps/demo_ensemble.yaml on the reference
  engine's fast flavour (fastmath: same physics, other rounding).
base: ../demo.yaml
engines: [reference]
axes:
  numerics.variant: [fast]
  packing.seed: [101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115, 116]
observables: [solid_fraction, coordination, coordination_nonrattler, friction_coefficient,
              flatness_short, flatness_long, spectral_exponent, diffusion_exponent]
