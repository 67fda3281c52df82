# The paper's simulation trajectory (scenario S1): joints 2 and 3 on slow sinusoids, joints 1
# and 4 held at 0. For `qarmctl start FILE`; the same `trajectory:` list as in qarmd.yaml.
name: paper_sim
trajectory:
  - {type: constant, value_rad: 0.0}
  - {type: sinusoid, amplitude_rad: 0.5, period_s: 7.5}    # 0.5 sin(4 pi t / 15)
  - {type: sinusoid, amplitude_rad: 0.5, period_s: 15.0}   # 0.5 sin(2 pi t / 15)
  - {type: constant, value_rad: 0.0}
