# cases/paper_dt_k1e5.yaml from a second packing (seed 2003): how much of each observable is the
# realization of one packing, at the paper's own step.
name: paper_dt_k1e5_s2003
description: >
  cases/paper_dt_k1e5.yaml from another packing (packing.seed 2003 instead of 2002). 4000
  frictional discs, diameters uniform in [Dmin, 3 Dmin], compacted isotropically to P0 = 10 and
  sheared to a strain of 2.2 under constant sigma_yy with the paper's time step: a shear strain
  of 1e-7 per step (2.2e7 steps). With dt = 0.1 sqrt(m_min/kn_max) and the stiffness number
  kn/P0 = 1e5, the strain per step fixes the inertial number (derived: I = 8.74e-4). Friction
  coefficient 0.5. Reference engine, checkpointed every 5 minutes (harness run ... --resume
  continues).
tier: paper
engines: [reference]
packing:
  kind: generated
  n_particles: 4000
  diameter: {d_min: 1.0, d_max: 3.0}
  seed: 2003
material:
  density: 1.0
  thickness: 1.0
  young: 1.0e6
  poisson: 0.5
  friction_coefficient: 0.5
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
      reason: "'about 0.8'; the paper's friction and stiffness are not stated (here mu = 0.5, kn/P0 = 1e5)"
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
