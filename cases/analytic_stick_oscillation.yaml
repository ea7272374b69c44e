# A compressed periodic chain of four equal discs whose neighbours shear below the Coulomb limit.
name: analytic_stick_oscillation
description: >
  Four discs of radius 0.5 in a cell 3.96 wide form a chain compressed by an overlap of 0.01.
  Neighbours get opposite tangential velocities 0.05: the contacts stick (|Fs| < mu |Fn|) and the
  chain oscillates tangentially with w^2 = 4 (ks alpha - kn delta/l)/m: alpha = 2r/(2r - delta) is
  YADE's anti-ratcheting factor on the shear increment, -Fn/l (l = 2r - delta) the geometric
  stiffness of the compressed chain.
tier: analytic
engines: [reference, yade]
packing:
  kind: explicit
  cell: [3.96, 10.0]
  bodies:
    - {radius: 0.5, position: [0.495, 5.0], velocity: [0.0, -0.05]}
    - {radius: 0.5, position: [1.485, 5.0], velocity: [0.0, 0.05]}
    - {radius: 0.5, position: [2.475, 5.0], velocity: [0.0, -0.05]}
    - {radius: 0.5, position: [3.465, 5.0], velocity: [0.0, 0.05]}
material:
  density: 1.0
  young: 1.0e4
  poisson: 0.5
  friction_coefficient: 0.5
protocol:
  free: {duration: 0.3, damping: 0.0}
numerics:
  dt_factor: 0.02
  skin: 0.1
  output: {frame_steps: 1}
checks:
  analytic:
    - quantity: stick_oscillation_period
      tolerance: 2.0e-3
      source: "alternating mode of a compressed chain: tangential spring ks*alpha and geometric stiffness -Fn/l per contact, w^2 = 4 (ks alpha - Fn/l)/m"
