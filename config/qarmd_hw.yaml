# qarmd on the robot PC: the QArm through the QFLEX-2-style USB bridge (docs/usb_protocol.md),
# with the hardware gains on the paper's experiment trajectory and envelope (c2 = 1 rad/s).
# This is the configuration systemd/qarmd.service runs (as /etc/qarmd/qarmd.yaml, with the
# robot and gain files beside it). Real time is required here: without SCHED_FIFO and locked
# memory qarmd refuses to start (exit 4) instead of driving the arm best-effort.
name: qarmd_hw
robot: robots/qarm.yaml
gains: gains/qarm_hw.yaml
controller_model:
  rotor_inertia: true

trajectory:
  - {type: constant, value_rad: 0.0}
  - {type: sinusoid, amplitude_rad: 0.5, period_s: 15.0}   # 0.5 sin(2 pi t / 15)
  - {type: sinusoid, amplitude_rad: 0.5, period_s: 15.0}
  - {type: constant, value_rad: 0.0}

backend:
  kind: usb
  usb: {vendor_id: 0x1209, product_id: 0x0001, transfer_timeout_ms: 1}   # serial: pick one board

loop:
  mode: service            # torque off at boot; runs start with qarmctl start
  rate_hz: 500
  clock: real
  duration_s: 0            # each run lasts until qarmctl stop (or the service is stopped)
  priority: 80
  cpu: 1
  realtime: required
  overruns: {max_consecutive: 3, max_in_window: 10, window_cycles: 500}

telemetry:
  directory: /var/lib/qarmd/telemetry
  decimation: 1

safety:
  velocity_limit_factor: 1.2
  position_margin_rad: 0.05
  torque_overload_s: 0.1
  envelope_fault: true
  encoder_jump_rad: 0.05
  frozen_sensor_motion_rad: 0.003
  hal_error_cycles: 3      # a CRC storm or timeouts: three failed reads in a row
  stop: {decelerate_s: 0.5, hold_s: 1.0}

commands:
  socket: /run/qarmd/qarmd.sock   # RuntimeDirectory=qarmd
  stream_socket: /run/qarmd/stream.sock   # setpoints from a program (docs/streaming.md)
  group: qarm                     # root and group qarm may use qarmctl
  reload_blend_s: 0.1
  client_idle_timeout_s: 5
  request_timeout_s: 2
  max_clients: 8                  # the last kept for root and qarmd's user
  max_tail_clients: 2
  # start FILE and reload FILE read only from these (docs/security.md): root's files beside this
  # one, and the operators' directory of systemd/qarmd.tmpfiles.
  allowed_directories: [gains, trajectories, /var/lib/qarmd/tuning]
