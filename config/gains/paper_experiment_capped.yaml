# The paper's experiment gains (config/gains/paper_experiment.yaml) with one addition: the velocity
# alpha_1 asks for is capped at 0.7 c2. Without it, K1 = 25 and 70 against c2 = 1 rad/s ask, from the
# paper's own initial errors, for 2.6 and 7.5 rad/s, beyond the law's barrier h2 c2 = 1.5 rad/s, and
# the law faults within 40 ms on config/scenarios/qarm_hw.yaml (docs/control.md, "The paper's
# experiment gains"). A simulation file: Q1 and Q4 are unbounded, so a real device refuses it.
controller: adaptive_ppc

performance:
  preset_time_s: 1.0
  gamma_per_s: 0.5
  lambda0_rad: 0.2
  lambda_inf_rad: 0.05
  h_u: 3.0
  envelope_start: fixed                 # the paper's h_u and T_p, whatever the start (Remark 2 checked)
  velocity_bound_rad_s: [.inf, 1.0, 1.0, .inf]

adaptive_ppc:
  K1: [1, 25, 70, 1]
  K2: [1, 30, 55, 1]
  Kd: [1, 15, 15, 1]
  Bd: 2.0
  h2: 1.5
  alphadot: consistent_prediction
  adaptive_discretisation: exponential
  velocity_demand_limit: 0.7        # the one addition
