# The deployed case of the paper's simulation, without a velocity sensor: the law sampled at 500 Hz with its torque held
# for each 2 ms period, the QArm's instantaneous torque limits, 12-bit encoders, Quanser's
# friction and the paper's model error, on the paper's simulation trajectory and envelope.
# The law's velocity comes from the encoder angle through a tracking observer, not from a
# velocity channel. Initial positions: Q2 = Q3 = 0.3 rad here; qarm-sweep varies them.
name: qarm_sim_500hz_encoder_velocity
robot: ../robots/qarm.yaml
gains: ../gains/qarm_sim_500hz.yaml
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
  q_rad: [0.0, 0.3, 0.3, 0.0]
trajectory:
  - {type: constant, value_rad: 0.0}
  - {type: sinusoid, amplitude_rad: 0.5, period_s: 7.5}    # 0.5 sin(4 pi t / 15)
  - {type: sinusoid, amplitude_rad: 0.5, period_s: 15.0}   # 0.5 sin(2 pi t / 15)
  - {type: constant, value_rad: 0.0}
velocity_estimator:
  kind: tracking_observer             # qhat' = vhat + l1 r, vhat' = l2 r, r = q - qhat
  bandwidth_rad_s: 200                # l2 = 200^2, l1 = 2 * damping * 200
  damping: 1.0
# The collision reflex judges the momentum M(q) dq, and a velocity observed from 12-bit encoder
# angles moves it by about 4 N m on Q2 and Q3 in the start's transient, above any threshold that
# would still tell a contact (docs/safety.md): this run is without it.
collision:
  enabled: false
