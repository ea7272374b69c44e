# What do the physics a scene can drop change, and what do they save? No rotation, and no
# friction, against the full model, at I = 1e-3 over eight packings.
#
# material.rotation: false (reference engine only) integrates no torque: every disc keeps the
# mean-field spin of the imposed flow. Both switches are physics axes (harness/sweep_analysis.py
# PHYSICS_AXES): labelled "physics changed" in sweep.json and the report, and recommended for an
# observable only where its paired difference from the full model is not resolved.
#
# Compute (`--estimate`; 40 ns per particle-step on one free core): 24 runs (3 models x 8
# packings), 4.2e10 particle-steps = 1680 s of stepping (1.75 M steps, 70 s per run; the
# measured ns per particle-step of each model is the point of the sweep); with ~8 s of
# preparation and analysis per run about 0.5 core-hours, 15 min on 2 workers.
name: physics
description: >
  The demo case at inertial number 1e-3 (1000 discs, diameters in [1, 3], P0 = 10,
  kn/P0 = 1e3, strain 2, dt_factor 0.1) with the full model (mu = 0.5, rotation), without
  rotation (material.rotation false: every disc keeps the mean-field spin, mu = 0.5) and without
  friction (mu = 0), each on the eight packings 301-308. Both switches change the physics: they
  are labelled so, and never called cheaper at equal accuracy where an observable's paired
  difference is resolved.
base: ../demo.yaml
engines: [reference]
combine: zip
axes:
  material.friction_coefficient: [0.5, 0.5, 0.0]
  material.rotation: [true, false, true]
  protocol.shear.inertial_number: [1.0e-3, 1.0e-3, 1.0e-3]
ensemble:
  seeds: [301, 302, 303, 304, 305, 306, 307, 308]
  level: 0.01
reference:
  material.friction_coefficient: 0.5
  material.rotation: true
observables: [solid_fraction, coordination, coordination_nonrattler, friction_coefficient,
              flatness_short, flatness_long, spectral_exponent, diffusion_exponent]
