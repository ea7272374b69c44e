# Engine against engine over an ensemble: the demo case from sixteen independent packings on both
# engines. Settles whether the demo's diffusion-exponent gap between the engines is larger than
# what either engine does across packings, and checks each run's claimed standard errors against
# the scatter across seeds.
name: demo_ensemble
description: >
  The demo case (1000 discs, diameters in [1, 3], mu = 0.5, P0 = 10, I = 1e-2, kn/P0 = 1e3,
  strain 2) from sixteen independent packings, on the reference engine and on YADE.
base: ../demo.yaml
engines: [reference, yade]
axes:
  packing.seed: [101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115, 116]
observables: [solid_fraction, coordination, coordination_nonrattler, friction_coefficient,
              flatness_short, flatness_long, spectral_exponent, diffusion_exponent]
