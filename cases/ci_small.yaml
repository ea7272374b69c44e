# Small dense sheared packing: both engines in CI.
name: ci_small
description: >
  300 frictional discs, diameters uniform in [1, 3], compacted to P0 = 10 and sheared to a strain
  of 2 at inertial number 1e-2 under constant sigma_yy. Cheap enough for CI on both engines.
tier: ci
engines: [reference, yade]
packing:
  kind: generated
  n_particles: 300
  diameter: {d_min: 1.0, d_max: 3.0}
  seed: 2002
material:
  density: 1.0
  thickness: 1.0
  young: 1.0e4
  poisson: 0.5
  friction_coefficient: 0.5
protocol:
  pressure: 10.0
  preparation:
    strain_rate_max: 0.05
    damping: 0.2
  shear:
    inertial_number: 1.0e-2
    strain: 2.0
    strain_rate_max: 0.02
    damping: 0.0
numerics:
  dt_factor: 0.1
  output:
    frame_strain: 0.005
analysis:
  # Fit alpha on windows up to 0.15 strain: the steady state (~1.6 strain) then holds 4 or more
  # independent blocks of twice the longest fitted window, so alpha has a standard error
  # (harness/stats.py); with the default fit range (windows up to 1 strain) it has none.
  diffusion_tau_max: 0.15
checks:
  engines:
    - {observable: solid_fraction, k: 3.0}
    - {observable: coordination, k: 3.0}
    - {observable: coordination_nonrattler, k: 3.0}
    - {observable: friction_coefficient, k: 3.0}
    - {observable: flatness_short, k: 3.0}
    - {observable: flatness_long, k: 3.0}
    - {observable: spectral_exponent, k: 3.0}
    - {observable: diffusion_exponent, k: 3.0}
