# Why each observable checked against the paper is (or is not) reproduced, from the measurements
# cited. The verdicts and values are not written here: harness.paper_results takes them from
# comparison.json. Sweeps: reports/sweeps/quasistatic_limit/sweep.json (N = 1000, mu = 0.5, I and
# kn/P0 varied) and reports/sweeps/friction/sweep.json (N = 1000, I = 1e-3, kn/P0 = 1e3, mu varied).
solid_fraction: >
  Insensitive to every parameter the paper leaves open: 0.810 to 0.817 over the nine points of the
  quasistatic sweep (I = 1e-2 to 1e-3, kn/P0 = 1e3 to 1e5) at mu = 0.5; it rises to 0.838 only at
  mu = 0.1 (friction sweep).
coordination: >
  Z counts every disc, and at mu = 0.5 about a fifth of them are rattlers (fewer than two contacts,
  removed iteratively). Z falls with the stiffness number (2.78, 2.53, 2.31 at kn/P0 = 1e3, 1e4, 1e5, I = 1e-3)
  and rises as friction falls (2.78, 3.06, 3.25, 3.49 at mu = 0.5, 0.3, 0.2, 0.1); 3.8 is reached
  only by the coordination of the non-rattlers at mu = 0.1 (3.81), where the solid fraction is
  0.838. The paper states neither its friction coefficient nor whether rattlers are counted, so
  3.8 fits a lower friction than the 0.5 assumed here, or a count without rattlers.
flatness_short: >
  The flatness at the finest window (one time step) is not a material constant. At the paper
  cases' settings (I = 1e-3, kn/P0 = 1e4, mu = 0.5) it falls with the system size, 8.5 +- 1.2,
  6.3 +- 0.5, 4.4 +- 0.6 at N = 1000 (quasistatic sweep), 2000 (paper_yade_2000), 4000
  (paper_4000); it grows steeply as the inertial number falls (1.5, 3.3, 8.5 at I = 1e-2, 3e-3,
  1e-3, N = 1000) and as friction falls (8, 14, 22, 59 at mu = 0.5, 0.3, 0.2, 0.1). Agreement
  with the paper's 5 at its N = 4000 holds at one point of a steep surface in I and mu, neither of
  which the paper states.
flatness_long: >
  At N = 4000 the flatness falls from 3.8 at a window of 1e-3 to 0.45 at 0.04, then shows a bump of
  0.6 +- 0.2 between windows of 0.1 and 0.3 before it crosses zero near 0.4. The steady part of the
  run (strain 0.6 to 2.2) holds only 8 independent windows of 0.2, hence the error; at N = 1000
  and 2000 the value at 0.2 is 0.2 +- 0.13 and 0.18 +- 0.12, within the band. The bump at N = 4000
  is 3 standard errors from 0: a longer run would tell whether it is real.
spectral_exponent: >
  beta rises with the system size (0.92, 0.97, 1.02 at N = 1000, 2000, 4000, I = 1e-3,
  kn/P0 = 1e4, mu = 0.5), with the stiffness number (0.88, 0.92, 1.02 at kn/P0 = 1e3, 1e4, 1e5,
  N = 1000; 1.19 at I = 1e-2, kn/P0 = 1e5) and as friction falls (1.10, 1.13, 1.16 at mu = 0.3,
  0.2, 0.1). The paper's 1.24 lies beyond every value measured here but on the side these trends
  point to (stiffer contacts, lower friction, larger N). The fit spans one decade of k up to 0.5/D,
  where a white-noise field already gives a slope of about 0.2 (finite grid).
diffusion_exponent: >
  alpha (pairs initially in contact, as in the paper) stays between 0.70 and 0.80 at all 13 sweep
  points (I = 1e-2 to 1e-3, kn/P0 = 1e3 to 1e5, mu = 0.1 to 0.5) and rises only slowly with the
  system size (0.73, 0.77, 0.78 at N = 1000, 2000, 4000). The single-particle exponent rises faster
  (0.69, 0.78, 0.87 +- 0.01), so at N = 4000 the self-diffusion is within the paper's 0.9 while
  the pair dispersion is not. The remaining difference is not explained by these measurements;
  the paper gives neither its fit range nor how it averages the x and y components.
