# The paper's own regime (strain per time step 1e-7, kn/P0 = 1e4) at the friction nearest the
# paper's solid fraction and coordination on that line (cases/sweeps/paper_friction.yaml).
name: paper_dt_best
description: >
  cases/paper_dt_k1e4.yaml with friction coefficient 0.1: 4000 frictional discs, diameters
  uniform in [Dmin, 3 Dmin], compacted isotropically to P0 = 10 and sheared to a strain of 2.2
  under constant sigma_yy with a shear strain of 1e-7 per step (derived I = 2.76e-4). The
  friction search on this line at N = 1000 (cases/sweeps/paper_friction.yaml, mu = 0.1 to 0.5)
  found no mu that gives the paper's phi about 0.8 and Z about 3.8 together; in units of the
  paper checks' bands (0.02 in phi, 0.3 in Z) mu = 0.1 is the nearest (phi 0.835, Z 3.34, Z
  without rattlers 3.71: 2.3 bands away counting every disc, 1.8 without rattlers; mu = 0.2:
  2.9, mu = 0.5: 4.2). Reference engine, checkpointed every 5 minutes.
tier: paper
engines: [reference]
packing:
  kind: generated
  n_particles: 4000
  diameter: {d_min: 1.0, d_max: 3.0}
  seed: 2002
material:
  density: 1.0
  thickness: 1.0
  young: 1.0e5
  poisson: 0.5
  friction_coefficient: 0.1
protocol:
  pressure: 10.0
  preparation:
    strain_rate_max: 0.05
    damping: 0.2
  shear:
    strain: 2.2
    strain_rate_max: 0.01
    damping: 0.0
numerics:
  dt_factor: 0.1
  strain_per_step: 1.0e-7
  checkpoint_every_s: 300.0
  output:
    frame_strain: 0.001
    contacts_every: 5
    # bursts (s at 1, 2, 3, 4, 6, 10, ... steps after every 20th frame): the tracer windows
    # from one step (1e-7 strain) to one frame; ~110 bursts over the run
    bursts_every: 20
analysis:
  tau_max: 1.0
  n_tau: 24
  # fixed before the run, the same for every N compared: the three decades ending at 0.1
  diffusion_tau_min: 1.0e-4
  diffusion_tau_max: 0.1
  flatness_long_tau: 0.2
checks:
  paper:
    - observable: solid_fraction
      band: 0.02
      reason: "'about 0.8'; the paper's friction and stiffness are not stated (here mu = 0.1, the nearest on this line, kn/P0 = 1e4)"
    - observable: coordination
      band: 0.3
      reason: "'about 3.8'; Z depends on the unstated friction (cases/sweeps/friction.yaml) and on rattler counting"
    - observable: flatness_short
      band: 2.0
      reason: "F at one time step grows steeply as I falls (sweep: 1.5, 3.3, 8.5 at I = 1e-2, 3e-3, 1e-3); the paper's I is not stated"
    - observable: flatness_long
      band: 0.5
      reason: "consistent with 0 for tau > 0.2 in the paper; a strain of 2 holds about 10 independent windows"
    - observable: spectral_exponent
      band: 0.15
      reason: "one decade of k; the exponent rises with the stiffness number (sweep: 0.92 to 1.02 from kn/P0 = 1e4 to 1e5)"
    - observable: diffusion_exponent
      band: 0.1
      reason: "fitted over the 3 decades of tau from 1e-4 to 1e-1 (bursts below one frame); the paper: 0.9 'over nearly 3 decades'"
