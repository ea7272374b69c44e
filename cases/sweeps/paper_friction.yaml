# Which friction coefficient gives the paper's solid fraction and coordination together?
# The paper names none; it reports phi "about 0.8" and Z "about 3.8". Searched on the paper's
# line (a strain of 1e-7 per time step, kn/P0 = 1e4) at N = 1000.
name: paper_friction
description: >
  cases/paper_dt_k1e4.yaml (strain per step 1e-7, kn/P0 = 1e4, derived I = 2.8e-4) at
  N = 1000 and a shear strain of 1, with the friction coefficient from 0.1 to 0.5: the solid
  fraction, the coordination and the coordination without rattlers against mu.
base: ../paper_dt_k1e4.yaml
engines: [reference]
axes:
  packing.n_particles: [1000]
  protocol.shear.strain: [1.0]
  material.friction_coefficient: [0.1, 0.2, 0.3, 0.4, 0.5]
observables: [solid_fraction, coordination, coordination_nonrattler,
              friction_coefficient, flatness_short, spectral_exponent, diffusion_exponent]
