# Are the standard errors right at a slower setting? The demo case at I = 1e-3 from sixteen
# packings on the reference engine: the scatter of each observable across seeds against the
# standard error each single run claims.
name: seeds_slow
description: >
  The demo case at inertial number 1e-3 (1000 discs, diameters in [1, 3], mu = 0.5, P0 = 10,
  kn/P0 = 1e3, strain 2) from sixteen independent packings, on the reference engine.
base: ../demo.yaml
engines: [reference]
axes:
  protocol.shear.inertial_number: [1.0e-3]
  packing.seed: [201, 202, 203, 204, 205, 206, 207, 208, 209, 210, 211, 212, 213, 214, 215, 216]
observables: [solid_fraction, coordination, coordination_nonrattler, friction_coefficient,
              flatness_short, flatness_long, spectral_exponent, diffusion_exponent]
