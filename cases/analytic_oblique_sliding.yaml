# Oblique impact of equal discs that slides throughout the contact.
name: analytic_oblique_sliding
description: >
  Equal discs, just touching at the start, collide with a normal relative speed of 0.1 and a
  tangential one of 0.3, friction coefficient 0.3: the contact slides at every step
  (|Fs| = mu |Fn|; sliding needs v_t > 6 mu v_n) and the tangential impulse mu*J_n spins the discs
  up, J_n = 2 m* v_n. The stiff spring keeps the contact short, so the line of centres turns by
  less than 1e-3 rad.
tier: analytic
engines: [reference, yade]
packing:
  kind: explicit
  cell: [20.0, 20.0]
  bodies:
    - {radius: 0.5, position: [9.5, 10.0], velocity: [0.05, 0.15]}
    - {radius: 0.5, position: [10.5, 10.0], velocity: [-0.05, -0.15]}
material:
  density: 1.0
  young: 1.0e6
  poisson: 0.5
  friction_coefficient: 0.3
protocol:
  free: {duration: 0.006, damping: 0.0}
numerics:
  dt_factor: 0.02
  output: {frame_steps: 1}
checks:
  analytic:
    - quantity: sliding_force_ratio
      tolerance: 1.0e-9
      source: "Coulomb cap with radial return: |Fs| = mu |Fn| while sliding (Law2_ScGeom_FrictPhys_CundallStrack)"
    - quantity: final_spin
      tolerance: 0.01
      source: "spin-up by the tangential impulse mu*J_n at lever arm r, J_n = 2 m* v_n (e = 1)"
    - quantity: restitution_coefficient
      tolerance: 1.0e-2
      source: "no normal dissipation; measured along the initial line of centres, which turns by ~1e-3 rad as the discs slide past each other"
