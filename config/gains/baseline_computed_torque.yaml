# Baseline for comparison with the adaptive PPC: computed_torque. The performance section is the
# paper's simulation envelope, used for the run statistics (and by classic_ppc as its bound).
controller: computed_torque

performance:
  preset_time_s: 1.0
  gamma_per_s: 2.0
  lambda0_rad: 0.2
  lambda_inf_rad: 0.005
  h_u: 3.0                          # not used by the baselines; statistics only
  velocity_bound_rad_s: [.inf, 2.5, 2.5, .inf]

computed_torque:                   # tau = M (xddot_d + Kv edot + Kp e) + C dq + G
  Kp: 900                          # 1/s^2: 30 rad/s natural frequency
  Kv: 60                           # 1/s: critically damped
