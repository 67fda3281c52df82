# Gains for the QArm itself (qarmd_hw.yaml, usb; qarmd_hil.yaml, hil) on the paper's experiment
# (Section V): its trajectory, envelope (gamma 0.5, lambda0 0.2, lambda_inf 0.05 rad) and
# velocity bound c2 = 1 rad/s on every joint, below the servos' pi/2 rad/s (a real device's
# configuration must bound every joint). Measured on the simulated arm of config/scenarios/qarm_hw.yaml (500 Hz,
# torque limits, 12-bit encoders, friction, rotor inertia, the paper's model error) over the
# grid q2, q3 in {-0.5, -0.4, ..., 0.5} rad: docs/reproduction.md gives the result and command.
# The paper's experiment gains fault within 40 ms on that plant, and hold once the velocity alpha_1
# asks for is capped (paper_experiment_capped.yaml; docs/control.md).
controller: adaptive_ppc

performance:                        # the paper's experiment, unchanged but for h_u
  preset_time_s: 1.0
  gamma_per_s: 0.5
  lambda0_rad: 0.2
  lambda_inf_rad: 0.05
  h_u: 10.0                         # paper 3: c2 = 1 rad/s cannot close 0.5 rad inside 3 lambda(t)
  velocity_bound_rad_s: [1.0, 1.0, 1.0, 1.0]   # every joint bounded, below pi/2

adaptive_ppc:
  K1: [5, 11, 10, 5]                # paper's experiment [1, 25, 70, 1]
  K2: [50, 150, 150, 150]           # paper's experiment [1, 30, 55, 1]; Q4 150, not 50: friction 0.5x (docs/robustness.md)
  Kd: [1, 500, 500, 1]              # paper's experiment [1, 15, 15, 1]; 2000 lost 2 cycles of read delay (docs/robustness.md)
  Bd: 2.0
  h2: 1.5
  alphadot: consistent_prediction
  adaptive_discretisation: exponential
  # Beyond the paper (docs/control.md):
  velocity_step: tangent            # the paper's; secant measured no better (docs/control.md)
  velocity_demand_limit: 0.5        # alpha_1 never asks for more than 0.5 c2 (0.7 lost Q4 to 1-2 cycles of read delay, docs/robustness.md)
  velocity_demand_rate_rad_s2: 10.0 # ... and its demand changes by at most 10 rad/s^2: no step of demand behind the servos' lag (docs/robustness.md)
  clip_at_torque_limits: true       # the law clips at the robot file's limits, coupling-aware
  anti_windup: conditional_integration
  friction_compensation: true       # the robot file's friction ...
  friction_velocity: demand         # ... at the velocity alpha_1 asks for, not xdot_d (docs/control.md)
