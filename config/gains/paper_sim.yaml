# The paper's simulation parameters (Section IV), verbatim. Joints Q1..Q4.
controller: adaptive_ppc

performance:
  preset_time_s: 1.0                  # T_p: error inside lambda from here on
  gamma_per_s: 2.0                    # (3) envelope decay rate, all joints
  lambda0_rad: 0.2                    # (3) initial envelope
  lambda_inf_rad: 0.005               # (3) final envelope
  h_u: 3.0                            # (12) h_1(0)
  envelope_start: fixed                 # the paper's h_u and T_p, whatever the start (Remark 2 checked)
  velocity_bound_rad_s: [.inf, 2.5, 2.5, .inf]   # c_2; the paper bounds Q2 and Q3 only

adaptive_ppc:
  K1: [1, 11, 10, 1]                  # (20)
  K2: [1, 19, 21, 1]                  # (25)
  Kd: [1, 2000, 5000, 1]              # (24)
  Bd: 2.0                             # (24), B_d - I positive definite
  h2: 1.5                             # (11)
  alphadot: consistent_prediction     # see docs/control.md
  adaptive_discretisation: exponential
