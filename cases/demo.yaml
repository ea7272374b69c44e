# The README's main job: both engines on one sheared packing, a few minutes on a 2-core machine.
name: demo
description: >
  1000 frictional discs, diameters uniform in [1, 3] (the paper's size ratio), compacted to
  P0 = 10 and sheared to a strain of 2 at inertial number 1e-2 under constant sigma_yy, on the
  reference engine and on YADE from the same initial state. The checks compare the engines with
  each other and, with wide bands, with Radjai & Roux (2002).
tier: demo
engines: [reference, yade]
packing:
  kind: generated
  n_particles: 1000
  diameter: {d_min: 1.0, d_max: 3.0}
  seed: 42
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
    contacts_every: 2
analysis:
  # fixed before the run (the paper cases' window): three decades ending at 0.1
  diffusion_tau_min: 1.0e-4
  diffusion_tau_max: 0.1
  flatness_long_tau: 0.2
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
  paper:
    - observable: solid_fraction
      band: 0.03
      reason: "I = 1e-2 is faster than the paper's quasistatic flow (dilation lowers phi) and kn/P0 = 1e3 is softer"
    - observable: coordination
      band: 0.3
      reason: "'about 3.8' (the paper cases' band); Z counts rattlers (23% here at N = 1000, I = 1e-2) and mu = 0.5 is assumed, see reports/paper/findings.yaml"
    - observable: flatness_long
      band: 0.5
      reason: "F(tau = 0.2) is consistent with 0 in the paper; strain 2 at N = 1000 gives few independent windows"
