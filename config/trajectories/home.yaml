# Hold the arm at the home pose (every joint at 0 rad). For `qarmctl start FILE`.
name: home
trajectory:
  - {type: constant, value_rad: 0.0}
  - {type: constant, value_rad: 0.0}
  - {type: constant, value_rad: 0.0}
  - {type: constant, value_rad: 0.0}
