# How slow and how stiff must the shear be for the granulence observables to converge?
name: quasistatic_limit
description: >
  The demo packing (1000 discs, diameters in [1, 3], mu = 0.5, P0 = 10) sheared to a strain of 2
  at three inertial numbers and three stiffness numbers kn/P0, on the reference engine. The
  slowest, stiffest point (I = 1e-3, kn/P0 = 1e5) is taken as converged.
base: ../demo.yaml
engines: [reference]
axes:
  protocol.shear.inertial_number: [1.0e-2, 3.0e-3, 1.0e-3]
  stiffness_number: [1.0e3, 1.0e4, 1.0e5]
observables: [solid_fraction, coordination, coordination_nonrattler, friction_coefficient,
              flatness_short, flatness_long, spectral_exponent, diffusion_exponent]
tolerances:
  solid_fraction: [0.002, 0.005]
  coordination: [0.05, 0.1]
  friction_coefficient: [0.01, 0.02]
  flatness_short: [0.3, 0.6]
  spectral_exponent: [0.05, 0.1]
  diffusion_exponent: [0.02, 0.05]
