# Are the standard errors right? The same case from eight packings (seeds): the scatter of each
# observable across seeds against the standard error each single run claims.
name: seeds
description: >
  The demo case (1000 discs, diameters in [1, 3], mu = 0.5, P0 = 10, I = 1e-2, kn/P0 = 1e3,
  strain 2) from eight independent packings, on the reference engine. Each run's block-jackknife
  standard error should match the standard deviation of the run values across seeds.
base: ../demo.yaml
engines: [reference]
axes:
  packing.seed: [101, 102, 103, 104, 105, 106, 107, 108]
observables: [solid_fraction, coordination, coordination_nonrattler, friction_coefficient,
              flatness_short, flatness_long, spectral_exponent, diffusion_exponent]
