# Two-disc head-on impact, no friction, no damping (LAMMPS-style analytic unit test).
name: analytic_normal_impact
description: >
  Discs of radius 0.5 and 0.7 approach along x with zero total momentum. Contact duration
  pi*sqrt(m*/kn) and restitution coefficient 1 (linear spring, no dissipation).
tier: analytic
engines: [reference, yade]
packing:
  kind: explicit
  cell: [20.0, 20.0]
  bodies:
    - {radius: 0.5, position: [8.0, 10.0], velocity: [0.06, 0.0]}
    - {radius: 0.7, position: [9.25, 10.0], velocity: [-0.030612244897959183, 0.0]}
material:
  density: 1.0
  young: 1.0e4
  poisson: 0.5
  friction_coefficient: 0.0
protocol:
  free: {duration: 0.7, damping: 0.0}
numerics:
  dt_factor: 0.014
  output: {frame_steps: 1}
checks:
  analytic:
    - quantity: contact_duration
      tolerance: 1.0e-3
      source: "linear spring: half period pi*sqrt(m*/kn), kn = 2E r1 r2/(r1 + r2) (YADE FrictPhys)"
    - quantity: restitution_coefficient
      tolerance: 1.0e-4
      source: "no dissipation: separation speed = approach speed"
