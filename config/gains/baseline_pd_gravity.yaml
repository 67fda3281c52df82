# Baseline for comparison with the adaptive PPC: pd_gravity. The performance section is the
# paper's simulation envelope, used for the run statistics (and by classic_ppc as its bound).
controller: pd_gravity

performance:
  preset_time_s: 1.0
  gamma_per_s: 2.0
  lambda0_rad: 0.2
  lambda_inf_rad: 0.005
  h_u: 3.0                          # not used by the baselines; statistics only
  velocity_bound_rad_s: [.inf, 2.5, 2.5, .inf]

pd_gravity:                        # tau = Kp e + Kd (xdot_d - dq) + G(q)
  Kp: [20, 100, 30, 5]             # N m / rad
  Kd: [1.0, 6.0, 1.5, 0.1]         # N m s / rad, about 0.7 of critical on the home-pose inertia
