# The 500 Hz gains of qarm_sim_500hz.yaml with the envelope widened to lambda_inf = 0.01 rad
# (6.5 encoder counts), for runs whose velocity is estimated from the 12-bit encoder
# (config/scenarios/qarm_sim_500hz_encoder_velocity.yaml): with an estimated velocity,
# lambda_inf = 0.005 rad does not hold (docs/reproduction.md, section 4).
controller: adaptive_ppc

performance:                        # the paper's, unchanged
  preset_time_s: 1.0
  gamma_per_s: 2.0
  lambda0_rad: 0.2
  lambda_inf_rad: 0.01               # paper 0.005
  h_u: 5.0                          # paper 3: a start at |e| = 0.5 rad sits at s = 0.5, not 0.83
  velocity_bound_rad_s: [.inf, 2.5, 2.5, .inf]

adaptive_ppc:
  K1: [5, 11, 10, 5]                # paper [1, 11, 10, 1]
  K2: [50, 150, 150, 50]            # paper [1, 19, 21, 1]: damps the (z2, d_hat) loop at 2 ms
  Kd: [1, 2000, 2000, 1]            # paper [1, 2000, 5000, 1]
  Bd: 2.0
  h2: 1.5
  alphadot: consistent_prediction
  adaptive_discretisation: exponential
  # Beyond the paper (docs/control.md):
  velocity_step: secant             # aim psi_2 one period ahead instead of dividing by omega_2
  velocity_demand_limit: 0.6        # alpha_1 never asks for more than 0.6 c2
  clip_at_torque_limits: true       # the law clips at the robot file's limits, coupling-aware
  anti_windup: conditional_integration
  friction_compensation: true       # the robot file's friction at the reference velocity
