# The paper's Fig. 8 run: x_d = 0.5 sin(2 pi t / 15) - 0.25 (1 - t / 30) on Q2 and Q3 from
# the home pose, on the simulated plant with friction, torque limits and 12-bit encoders.
name: paper_exp_ramp
robot: ../robots/qarm.yaml
gains: ../gains/paper_experiment.yaml
duration_s: 60
plant:
  model_error: {delta_M: 0.2, delta_C: 0.1, delta_G: 0.3}
  friction: true
  torque_saturation: true
  encoder_quantisation: true
initial_state:
  q_rad: [0.0, 0.0, 0.0, 0.0]
trajectory:
  - {type: constant, value_rad: 0.0}
  - {type: paper_experiment}
  - {type: paper_experiment}
  - {type: constant, value_rad: 0.0}
