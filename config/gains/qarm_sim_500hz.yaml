# Gains that keep the paper's simulation guarantees at a sampled 500 Hz on the simulated QArm
# (config/scenarios/qarm_sim_500hz.yaml: torque held 2 ms, the QArm's torque limits, 12-bit
# encoders, Quanser's friction, Delta M = 0.2 M, Delta C = 0.1 C, Delta G = 0.3 G), on the
# paper's trajectory and envelope, lambda_inf = 0.005 rad included. Measured on the whole grid
# q2, q3 in {-0.5, -0.4, ..., 0.5} rad (121 runs of 60 s): no fault, no envelope violation
# after T_p, no velocity-bound violation (docs/reproduction.md, with the command).
# What differs from the paper's simulation gains, and why, is in docs/control.md.
controller: adaptive_ppc

performance:                        # the paper's, unchanged
  preset_time_s: 1.0
  gamma_per_s: 2.0
  lambda0_rad: 0.2
  lambda_inf_rad: 0.005
  h_u: 5.0                          # paper 3: a start at |e| = 0.5 rad sits at s = 0.5, not 0.83
  velocity_bound_rad_s: [1.5, 2.5, 2.5, 1.5]   # paper: Q1, Q4 unbounded; bounded, a start anywhere is carried

adaptive_ppc:
  K1: [5, 11, 10, 5]                # paper [1, 25, 70, 1]; Q1, Q4 as qarm_hw.yaml
  K2: [50, 150, 150, 50]            # paper [1, 19, 21, 1]: keeps the (z2, d_hat) loop stable at 2 ms
  Kd: [1, 2000, 5000, 1]            # the paper's
  Bd: 2.0
  h2: 1.5
  alphadot: consistent_prediction
  adaptive_discretisation: exponential
  # Beyond the paper (docs/control.md):
  velocity_step: tangent            # the paper's; secant measured no better here (docs/control.md)
  velocity_demand_limit: 0.6        # alpha_1 never asks for more than 0.6 c2
  clip_at_torque_limits: true       # the law clips at the robot file's limits, coupling-aware
  anti_windup: conditional_integration
  friction_compensation: true       # the robot file's friction at the reference velocity
