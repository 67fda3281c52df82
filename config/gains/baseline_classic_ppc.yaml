# Baseline for comparison with the adaptive PPC: classic_ppc. The performance section is the
# paper's simulation envelope, used for the run statistics (and by classic_ppc as its bound).
controller: classic_ppc

performance:
  preset_time_s: 1.0
  gamma_per_s: 2.0
  lambda0_rad: 0.2
  lambda_inf_rad: 0.005
  h_u: 3.0                          # not used by the baselines; statistics only
  velocity_bound_rad_s: [.inf, 2.5, 2.5, .inf]

classic_ppc:                       # Bechlioulis-Rovithakis low-complexity PPC
  k1: 5                            # rad/s: alpha = -k1 T(e1 / lambda)
  k2: [1, 10, 4, 0.05]             # N m: tau = -k2 T((dq - alpha) / rho2) + G(q), by link inertia
  rho2_0_rad_s: 40                 # velocity-error envelope, above any initial alpha
  rho2_inf_rad_s: 20               # wide: only the position envelope is the benchmark
  rho2_decay_per_s: 2
  gravity_compensation: true
