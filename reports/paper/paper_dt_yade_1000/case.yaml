# The paper's own time step on both engines: the largest version of cases/paper_dt_k1e4.yaml that
# YADE runs in about three hours on this machine (1000 discs, a shear strain of 1).
name: paper_dt_yade_1000
description: >
  1000 frictional discs, diameters uniform in [Dmin, 3 Dmin], compacted isotropically to P0 = 10
  and sheared to a strain of 1 under constant sigma_yy with the paper's time step (a shear strain
  of 1e-7 per step, 1e7 steps) and kn/P0 = 1e4 (derived I = 2.8e-4): cases/paper_dt_k1e4.yaml at
  a quarter of the size and under half the strain, so that YADE (about 550 ns per particle-step
  here) finishes in about two hours. Friction coefficient 0.5 (the mu = 0.5 point of
  cases/sweeps/paper_friction.yaml). Both engines run it.
tier: paper
engines: [reference, yade]
packing:
  kind: generated
  n_particles: 1000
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
    strain: 1.0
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
    # from one step (1e-7 strain) to one frame; 50 bursts over the run
    bursts_every: 20
analysis:
  tau_max: 1.0
  n_tau: 24
  # the same fixed window as cases/paper_dt_k1e4.yaml: the three decades ending at 0.1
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
      band: 0.02
      reason: "'about 0.8'; the paper's friction and stiffness are not stated (here mu = 0.5, kn/P0 = 1e4)"
    - observable: coordination
      band: 0.3
      reason: "'about 3.8'; Z depends on the unstated friction (cases/sweeps/paper_friction.yaml) and on rattler counting"
    - observable: flatness_short
      band: 2.0
      reason: "the paper's F of v_y at one time step, about 5 (its Fig. 3)"
    - observable: flatness_long
      band: 0.5
      reason: "consistent with 0 for tau > 0.2 in the paper; a strain of 1 holds about 5 independent windows"
    - observable: spectral_exponent
      band: 0.15
      reason: "the paper's 1.24 over about one decade of k (its Fig. 4)"
    - observable: diffusion_exponent
      band: 0.1
      reason: "fitted over the 3 decades of tau from 1e-4 to 1e-1 (bursts below one frame); the paper: 0.9 'over nearly 3 decades'"
