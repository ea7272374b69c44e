# How the paper's coordination (about 3.8) depends on the friction coefficient it does not state.
name: friction
description: >
  The demo packing (1000 discs, diameters in [1, 3], P0 = 10) sheared to a strain of 2 in the
  quasistatic regime (I = 1e-3, kn/P0 = 1e3) for four friction coefficients, on the reference
  engine: the coordination number and the solid fraction fall as friction rises.
base: ../demo.yaml
engines: [reference]
axes:
  material.friction_coefficient: [0.1, 0.2, 0.3, 0.5]
  protocol.shear.inertial_number: [1.0e-3]
observables: [solid_fraction, coordination, coordination_nonrattler, friction_coefficient,
              flatness_short, spectral_exponent, diffusion_exponent]
reference:
  material.friction_coefficient: 0.5
  protocol.shear.inertial_number: 1.0e-3
