# Why each observable checked against the paper is (or is not) reproduced, from the measurements
# cited. The verdicts and values are not written here: harness.paper_results takes them from
# comparison.json. Runs: paper_dt_k1e4 (the paper's step, a strain of 1e-7 per step, N = 4000,
# `harness compare cases/paper_dt_k1e4.yaml --out reports/paper`), paper_dt_yade_1000 (the same
# line at N = 1000 on both engines, `harness compare cases/paper_dt_yade_1000.yaml --out
# reports/paper`), paper_4000 (I = 1e-3, 3.6e-7 per step, N = 4000, `harness compare
# cases/paper_4000.yaml --out reports/paper --engines reference`) and paper_yade_2000 (I = 1e-3,
# N = 2000, both engines, `harness compare cases/paper_yade_2000.yaml --out reports/paper`), both
# rerun in this release with bursts and the alpha window fixed in the case. Homogeneity: the
# check in each summary (analysis version 4: index and phase test; paper_dt_k1e4 and
# paper_dt_yade_1000 were analysed before the phase test). This release adds, on the paper's
# step at N = 4000: paper_dt_k1e5 (kn/P0 = 1e5), paper_dt_k1e5_s2003 (the same from a second
# packing) and paper_dt_best (mu = 0.1), each `harness compare cases/CASE.yaml --out
# reports/paper`, analysed with the phase test. Sweeps:
# `harness sweep cases/sweeps/paper_friction.yaml` (the paper's line, N = 1000, mu varied),
# cases/sweeps/quasistatic_limit.yaml and cases/sweeps/friction.yaml (I = 1e-3 and above).
solid_fraction: >
  Insensitive to everything the paper leaves open: 0.8174 +- 0.0003 at N = 4000 and 0.8187 (reference)
  / 0.8165 (YADE) at N = 1000 on the paper's line, 0.816 at I = 1e-3 (N = 4000; N = 2000: 0.816
  reference, 0.817 YADE), 0.810 to 0.817 over the
  quasistatic sweep (I = 1e-2 to 1e-3, kn/P0 = 1e3 to 1e5) at mu = 0.5; it rises only as the friction
  falls (0.835 at mu = 0.1, paper_friction; 0.8353 +- 0.0003 at N = 4000, paper_dt_best). Stiffer
  contacts leave it where it is: 0.8167 +- 0.0004 at kn/P0 = 1e5 (paper_dt_k1e5), 0.8163 +-
  0.0002 from a second packing (paper_dt_k1e5_s2003).
coordination: >
  Z counts every disc, and about a fifth of them are rattlers (rattler fraction 0.19 at N = 4000
  on the paper's line; fewer than two contacts, removed iteratively). Z = 2.60 there, 3.19
  without rattlers, the same as at N = 1000 (2.58, 3.19; YADE 2.61, 3.19) and 0.07 above
  I = 1e-3 (2.53 at N = 4000 and 2000, YADE 2.54). On the paper's line no friction gives the paper's pair (paper_friction, N =
  1000): Z rises from 2.58 to 3.34 and Z without rattlers from 3.19 to 3.71 as mu falls from 0.5
  to 0.1, while phi rises from 0.819 to 0.835. The nearest point to (0.8, 3.8) is mu = 0.1:
  at N = 4000 (paper_dt_best) Z = 3.34 and 3.70 without rattlers, as at N = 1000, with phi
  0.835. Stiffer contacts lower Z: 2.35 (3.00 without rattlers, 24 % rattlers) at
  kn/P0 = 1e5 (paper_dt_k1e5). The paper states neither its friction nor whether it counts
  rattlers.
flatness_short: >
  flatness_short is the flatness of v_y at one time step, as the paper's Fig. 3 starts. On the
  paper's line it is 15 +- 3 (N = 4000; N = 1000: 15 +- 4 reference, 19 +- 7 YADE), three times
  the paper's 5. At I = 1e-3 it is 4.0 +- 1.6 (N = 4000) and 12 +- 5 (N = 2000; YADE 7.7 +- 1.9),
  F_y stays near 4 up to tau = 1e-3 at N = 4000 and rises from 12 to 24 near tau = 2e-4 at
  N = 2000: the one-step flatness rests on rare large velocities, and its error is large. The whole curve F_y(tau) from one step to tau = 1 (bursts below
  one frame): flat near 15 up to tau = 2e-6, a maximum of about 21 near tau = 1e-4, then a fall
  through 5 at tau = 6e-3, 1 at 0.05 and 0.5 at 0.2 (N = 4000). It has the paper's shape, a
  non-Gaussian pdf at short windows relaxing to a Gaussian one, but its plateau is higher: the
  paper's 5 is reached here at a window of about 6e-3. F_x is lower (11 at one step). Stiffer
  contacts lower it: 10 +- 5 at kn/P0 = 1e5 (F_x 3.6, paper_dt_k1e5); low friction raises it
  far: 224 +- 100 at mu = 0.1 (F_x 91, paper_dt_best).
flatness_long: >
  F_y at tau = 0.2 is 0.50 +- 0.12 at N = 4000 on the paper's line, at the edge of the band; F_y
  crosses 0 near tau = 0.7, while F_x is within 0.05 of 0 from tau = 0.07 to 0.4 (about 0.5
  at 0.55 and 0.74, from only three independent windows). At N = 1000 the
  value at 0.2 (0.60 reference, 0.35 YADE) has no error bar: the steady state of a strain-1 run
  holds fewer than 4 independent windows of 0.2. At I = 1e-3, F_y(0.2) is 0.57 at N = 4000 (no
  error: too few independent windows) and 0.01 +- 0.19 at N = 2000 (YADE 0.36 +- 0.31). The paper's "0
  above tau = 0.2" holds for F_x here, and for F_y only at windows of a few tenths. At
  kn/P0 = 1e5, F_y(0.2) = 0.40 +- 0.10 (F_x -0.32); at mu = 0.1, 0.8 +- 0.6.
spectral_exponent: >
  beta is fitted to E(k) of the one-step fluctuating velocities (the direct Fourier sum over the
  discs, sampling leakage removed: beta = 0 +- 0.05 on uncorrelated velocities, tests/
  test_spectrum.py): 0.53 +- 0.05 at N = 4000 and 0.40 (reference) / 0.49 (YADE) at N = 1000 on
  the paper's line. The paper calls E(k) independent of the window; here beta rises with it:
  0.53, 0.80, 1.39 for one step and tracer windows of 1e-3 and 0.1 along the flow (1.34 without
  the lowest mode; across the flow 0.65, 0.91, 1.59), N = 4000; 0.40, 0.65, 1.25 at N = 1000.
  The paper's 1.24 is met by the windows near 0.1, not by one step. At I = 1e-3 beta is 0.75,
  0.94, 1.46 (N = 4000) and 0.68, 0.89, 1.42 (N = 2000; YADE 0.68, 0.86, 1.45) at the same windows: the same
  within the errors (+- 0.04) at both sizes. The earlier values of paper_yade_2000 (0.96) and
  paper_4000 (1.02) came from the nearest-disc grid, which gives 0.24 on uncorrelated
  velocities; their rise with N is withdrawn. Stiffer contacts raise beta at one step: 0.80 +-
  0.04 at kn/P0 = 1e5 (0.95 at 1e-3, 1.41 at 0.1 along the flow; paper_dt_k1e5); mu = 0.1 gives
  0.83 +- 0.03 (paper_dt_best).
diffusion_exponent: >
  alpha is fitted over the three decades of tau ending at 0.1 (fixed in the case before the run,
  the same for every N): 0.831 +- 0.006 at N = 4000 on the paper's line, 0.80 +- 0.03 (reference)
  / 0.86 +- 0.02 (YADE) at N = 1000. Per decade (N = 4000): 0.99 from one step to 1e-6
  (ballistic), 0.79, 0.90 (1e-5 to 1e-4), 0.89 (1e-4 to 1e-3), 0.84, 0.76 (1e-2 to 1e-1): the
  paper's 0.9 holds over the two decades from 1e-5 to 1e-3, and the local slope falls below it
  at longer windows. Single particles: 0.84 +- 0.01. At I = 1e-3 on the same window: 0.871 +-
  0.003 (N = 4000) and 0.868 +- 0.004 (N = 2000; YADE 0.859 +- 0.004), per decade 0.97, 0.89, 0.93, 0.89,
  0.78 at both sizes: no size dependence. The earlier "alpha rises with N" (0.73 / 0.77 / 0.78)
  came from fit windows that differed between the runs and is withdrawn. Homogeneity (index and
  phase test): at I = 1e-3 and N = 4000 one window of three is a band, strain 1.11 to 1.61
  (index 0.97, amplitude 7.9 gdot D, 12 % of the imposed velocity difference across the cell,
  phase coherence R = 0.89 over its 10 parts, p < 1e-4); the windows before and after hold a
  strong lowest mode whose phase wanders (R = 0.23, 0.34): the band forms and dissolves. At
  N = 2000 the reference's run has no band (three of four windows energetic, R = 0.32 to 0.59,
  p >= 0.03), while YADE's run from the same packing has a persistent mode in three of four
  windows (R = 0.76 to 0.87, amplitude 3.1 to 4.1 gdot D) and agrees with it on all eight
  observables: whether a band forms depends on the realization, not on the engine. paper_dt_k1e4 and paper_dt_yade_1000 were analysed before the phase
  test (every window flagged by its index); `python benchmarks/band_persistence.py` on their
  trajectories gave R = 0.12 over the steady state at N = 4000 (no band) and R = 0.70 over the
  one window at N = 1000 (p = 0.005: a band by today's rule). With stiffer contacts
  (kn/P0 = 1e5, paper_dt_k1e5) alpha is the paper's: 0.892 +- 0.003, per decade 1.00, 0.93,
  0.96, 0.96, 0.91, 0.80 from one step to 0.1, and no band (every window energetic, the phase
  wandering: R = 0.14 to 0.43). mu = 0.1 (paper_dt_best) gives 0.845 +- 0.010 (per decade 1.00,
  0.99, 0.98, 0.95, 0.84, 0.74), no band. A second packing at kn/P0 = 1e5
  (paper_dt_k1e5_s2003) gives 0.894 +- 0.003 with the same slopes per decade to two digits.
