# Waypoints: from S1's start pose over to one side, down, across to the other side, down, and
# back, 14 s, then the arm holds at the last point. For `qarmctl start FILE`; the format is in
# docs/configuration.md ("A trajectory of waypoints").
name: pick_and_place
trajectory:
  type: waypoints
  points:
    - {t_s: 0.0, q_rad: [0.0, 0.3, 0.3, 0.0]}
    - {t_s: 3.0, q_rad: [0.6, 0.45, 0.05, 0.4]}
    - {t_s: 4.5, q_rad: [0.6, 0.6, -0.1, 0.4]}
    - {t_s: 6.0, q_rad: [0.6, 0.45, 0.05, 0.4]}
    - {t_s: 9.5, q_rad: [-0.6, 0.45, 0.05, -0.4]}
    - {t_s: 11.0, q_rad: [-0.6, 0.6, -0.1, -0.4]}
    - {t_s: 14.0, q_rad: [0.0, 0.3, 0.3, 0.0]}
