# Radjai & Roux (PRL 2002) at the paper's own scale: 4000 discs sheared to a strain above 2.
name: paper_4000
description: >
  4000 frictional discs, diameters uniform in [Dmin, 3 Dmin] (the paper's size distribution),
  compacted isotropically to P0 = 10 and sheared to a strain of 2.2 under constant sigma_yy at
  inertial number I = 1e-3 and stiffness number kn/P0 = 1e4 (gdot*dt = 3.6e-7; the paper: 1e-7).
  Chosen from cases/sweeps/quasistatic_limit.yaml (N = 1000): from I = 3e-3 to 1e-3 the solid
  fraction and the macroscopic friction move by less than 0.002 and 0.003, while Z, the one-step
  flatness and the exponents still change; kn/P0 = 1e5 would cost 3x more and lowers Z by a
  further 0.2. Friction coefficient 0.5 (the paper
  gives none). The reference engine runs it by default, YADE on request.
tier: paper
engines: [reference, yade]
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
  friction_coefficient: 0.5
protocol:
  pressure: 10.0
  preparation:
    strain_rate_max: 0.05
    damping: 0.2
  shear:
    inertial_number: 1.0e-3
    strain: 2.2
    strain_rate_max: 0.01
    damping: 0.0
numerics:
  dt_factor: 0.1
  checkpoint_every_s: 300.0
  output:
    frame_strain: 0.001
    contacts_every: 5
    # bursts (s at 1, 2, 3, 4, 6, 10, ... steps after every 20th frame): the tracer windows
    # from one step to one frame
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
      reason: "'about 0.8'; the paper's friction and stiffness are not stated (here mu = 0.5, kn/P0 = 1e4)"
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
