# The paper's experiment (Section V) as the hardware will see it, on the simulated QArm: the
# law sampled at 500 Hz with its torque held 2 ms, the QArm's torque limits, 12-bit encoders,
# Quanser's friction, the reflected rotor inertia of the geared servos (in the plant and in the
# law's model, since it is known), and the paper's model error on top. Velocity bound c2 =
# 1 rad/s, below the servos' pi/2 rad/s. qarm-sweep varies the initial positions.
name: qarm_hw
robot: ../robots/qarm.yaml
gains: ../gains/qarm_hw.yaml
duration_s: 60
control:
  period_s: 0.002
controller_model:
  rotor_inertia: true
plant:
  substeps: 5                         # RK4 steps of 0.4 ms; within 6e-6 rad of 10 steps (docs/control.md)
  model_error: {delta_M: 0.2, delta_C: 0.1, delta_G: 0.3}
  friction: true
  rotor_inertia: true
  torque_saturation: true
  encoder_quantisation: true
initial_state:
  q_rad: [0.0, 0.25, 0.25, 0.0]
trajectory:
  - {type: constant, value_rad: 0.0}
  - {type: sinusoid, amplitude_rad: 0.5, period_s: 15.0}   # 0.5 sin(2 pi t / 15)
  - {type: sinusoid, amplitude_rad: 0.5, period_s: 15.0}
  - {type: constant, value_rad: 0.0}
