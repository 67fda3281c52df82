# The paper's simulation, situation S3 (Section IV, Figs. 3-5): Q2 and Q3 start at -0.3 rad.
# Model error Delta M = 0.2 M, Delta C = 0.1 C, Delta G = 0.3 G; no friction, no actuator
# limits, ideal sensors, as the paper states its simulation.
name: paper_sim_s3
robot: ../robots/qarm.yaml
gains: ../gains/paper_sim.yaml
duration_s: 60
control:
  # The paper's result is a finely integrated continuous-time loop; this reproduces it with
  # the law evaluated every 0.2 ms. At a sampled 500 Hz with these gains S1 and S3 drive the
  # elbow velocity onto its barrier within 0.15 s (docs/control.md).
  period_s: 0.0002
plant:
  substeps: 1                         # one RK4 step of 0.2 ms per control period
  model_error: {delta_M: 0.2, delta_C: 0.1, delta_G: 0.3}
  friction: false
  torque_saturation: false
  encoder_quantisation: false
initial_state:
  q_rad: [0.0, -0.3, -0.3, 0.0]
  dq_rad_s: [0.0, 0.0, 0.0, 0.0]
trajectory:
  - {type: constant, value_rad: 0.0}
  - {type: sinusoid, amplitude_rad: 0.5, period_s: 7.5}    # 0.5 sin(4 pi t / 15)
  - {type: sinusoid, amplitude_rad: 0.5, period_s: 15.0}   # 0.5 sin(2 pi t / 15)
  - {type: constant, value_rad: 0.0}
telemetry:
  decimation: 10                      # one sample every 2 ms, the paper's step
