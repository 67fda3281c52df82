# The paper's experiment, situation S1 (Section V, Figs. 6-7), on the simulated plant:
# Q2 and Q3 start at 0.25 rad. The real arm's friction, torque limits and 12-bit encoders are on;
# the model error is the simulation's, since the paper gives none for the hardware.
name: paper_exp_s1
robot: ../robots/qarm.yaml
gains: ../gains/paper_experiment.yaml
duration_s: 60
control:
  period_s: 0.002
plant:
  substeps: 5                         # RK4 steps of 0.4 ms; within 6e-6 rad of 10 steps (docs/control.md)
  model_error: {delta_M: 0.2, delta_C: 0.1, delta_G: 0.3}
  friction: true
  torque_saturation: true
  encoder_quantisation: true
initial_state:
  q_rad: [0.0, 0.25, 0.25, 0.0]
trajectory:
  - {type: constant, value_rad: 0.0}
  - {type: sinusoid, amplitude_rad: 0.5, period_s: 15.0}   # 0.5 sin(2 pi t / 15)
  - {type: sinusoid, amplitude_rad: 0.5, period_s: 15.0}
  - {type: constant, value_rad: 0.0}
