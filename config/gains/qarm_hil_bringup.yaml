# The first run on a new arm (docs/hardware.md, bring-up step 5): the gains of
# gains/qarm_hw.yaml with a wide envelope (lambda0 0.3 rad, lambda_inf 0.15 rad, T_p 2 s) and
# low speed (c2 = 0.3 rad/s on every joint), for holding the home pose
# (config/trajectories/home.yaml) with the arm started near it.
controller: adaptive_ppc

performance:                        # wide and slow: the first run on a new arm
  preset_time_s: 2.0
  gamma_per_s: 0.5
  lambda0_rad: 0.3
  lambda_inf_rad: 0.15
  h_u: 10.0                         # as gains/qarm_hw.yaml
  velocity_bound_rad_s: [0.3, 0.3, 0.3, 0.3]   # slow: a fifth of the servos' pi/2

adaptive_ppc:
  K1: [5, 11, 10, 5]                # paper's experiment [1, 25, 70, 1]
  K2: [50, 150, 150, 50]            # paper's experiment [1, 30, 55, 1]
  Kd: [1, 2000, 2000, 1]            # paper's experiment [1, 15, 15, 1]
  Bd: 2.0
  h2: 1.5
  alphadot: consistent_prediction
  adaptive_discretisation: exponential
  # Beyond the paper (docs/control.md):
  velocity_step: tangent            # the paper's; secant measured no better (docs/control.md)
  velocity_demand_limit: 0.7        # alpha_1 never asks for more than 0.7 c2
  clip_at_torque_limits: true       # the law clips at the robot file's limits, coupling-aware
  anti_windup: conditional_integration
  friction_compensation: true       # the robot file's friction at the reference velocity
