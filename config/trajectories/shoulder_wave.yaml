# A gentle wave of the shoulder and elbow about 0.3 rad, for trying start/hold/resume. For
# `qarmctl start FILE`.
name: shoulder_wave
trajectory:
  - {type: constant, value_rad: 0.0}
  - {type: sinusoid, amplitude_rad: 0.2, period_s: 6.0, offset_rad: 0.3}
  - {type: sinusoid, amplitude_rad: 0.2, period_s: 6.0, offset_rad: 0.3, phase_rad: 1.5708}
  - {type: constant, value_rad: 0.0}
