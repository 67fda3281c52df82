# The paper's experiment parameters (Section V), verbatim. Joints Q1..Q4.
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
