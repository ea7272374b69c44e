# Two-disc head-on impact with YADE's non-viscous (Cundall) damping.
name: analytic_damped_impact
description: >
  As analytic_normal_impact with damping 0.3: the acceleration is scaled by 1+lambda while the
  discs compress and 1-lambda while they separate, giving closed forms for the contact duration
  and the restitution coefficient sqrt((1-lambda)/(1+lambda)).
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
  free: {duration: 0.7, damping: 0.3}
numerics:
  dt_factor: 0.014
  output: {frame_steps: 1}
checks:
  analytic:
    - quantity: contact_duration
      tolerance: 1.0e-3
      source: "pi/2 (1/w+ + 1/w-), w+- = sqrt((1 +- lambda) kn/m*): YADE NewtonIntegrator damping (docs/yade_step.md §2)"
    - quantity: restitution_coefficient
      tolerance: 1.0e-3
      source: "sqrt((1 - lambda)/(1 + lambda)) for a linear spring with non-viscous damping"
