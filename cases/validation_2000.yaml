# Both engines, quasistatic, statistics against each other and against the paper (opt-in).
name: validation_2000
description: >
  2000 frictional discs, diameters uniform in [1, 3], kn/P0 = 1e3, sheared to a strain of 2 at
  inertial number 1e-3 under constant sigma_yy on both engines from the same initial state.
  Tens of minutes on a 2-core machine (YADE dominates).
tier: validation
engines: [reference, yade]
packing:
  kind: generated
  n_particles: 2000
  diameter: {d_min: 1.0, d_max: 3.0}
  seed: 2000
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
    inertial_number: 1.0e-3
    strain: 2.0
    strain_rate_max: 0.01
    damping: 0.0
numerics:
  dt_factor: 0.1
  output:
    frame_strain: 0.002
    contacts_every: 5
analysis:
  # fixed before the run (the paper cases' window): three decades ending at 0.1
  diffusion_tau_min: 1.0e-4
  diffusion_tau_max: 0.1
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
      band: 0.02
      reason: "kn/P0 = 1e3 is softer than the paper's stiff contacts (overlaps add about 0.5% to phi); N = 2000"
    - observable: coordination
      band: 1.2
      reason: "Z counts rattlers; the paper does not say whether it removed them"
    - observable: flatness_long
      band: 0.5
      reason: "consistent with 0 at tau >= 0.2 in the paper; strain 2 gives about 10 independent windows"
    - observable: diffusion_exponent
      band: 0.15
      reason: "fit range and finite N; the paper fits over nearly 3 decades, a strain of 2 sampled at 0.002 gives 3"
