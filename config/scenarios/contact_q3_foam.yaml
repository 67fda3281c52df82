# The arm meets the world (docs/safety.md): qarm_hw's arm and gains, Q3 moving 0.6 rad up in a
# 3 s minimum-jerk move (0.375 rad/s at its peak, the tool at about 0.15 m/s) after the start's
# T_p, with a foam (3.5 N/mm at the tool) wall above Q3 at 0.55 rad, in the middle of the
# move: the reference goes 0.3 rad past it. qarmd's collision reflex with its defaults.
# scripts/study/contact.py runs it with and without the reflex, faster, and with the wall
# elsewhere.
name: contact_q3_foam
robot: ../robots/qarm.yaml
gains: ../gains/qarm_hw.yaml
duration_s: 6
control:
  period_s: 0.002
controller_model:
  rotor_inertia: true
plant:
  substeps: 5
  model_error: {delta_M: 0.2, delta_C: 0.1, delta_G: 0.3}
  friction: true
  rotor_inertia: true
  torque_saturation: true
  encoder_quantisation: true
  walls:
    - {joint: 3, position_rad: 0.55, side: above, stiffness_nm_per_rad: 560, damping_nm_s_per_rad: 2}
initial_state:
  q_rad: [0.0, 0.25, 0.25, 0.0]
trajectory:
  type: waypoints
  points:
    - {t_s: 0.0, q_rad: [0.0, 0.25, 0.25, 0.0]}
    - {t_s: 1.5, q_rad: [0.0, 0.25, 0.25, 0.0]}
    - {t_s: 4.5, q_rad: [0.0, 0.25, 0.85, 0.0]}
