# qarmd on the robot PC driving a stock Quanser QArm through Quanser's HIL SDK (board type
# qarm_usb, docs/hardware.md), with the hardware gains, every joint velocity-bounded at
# c2 = 1 rad/s (below the servos' pi/2 rad/s). The SDK is loaded when the backend opens:
# `qarmd --config config/qarmd_hil.yaml --check-config` validates this file on any machine,
# `--check-hardware` reads the arm with the torque never enabled. Real time is required.
name: qarmd_hil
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
  kind: hil
  hil:
    library: libhil.so          # Quanser's HIL SDK for Linux, found through ld.so.conf; or a full path
    board_type: qarm_usb
    board_identifier: "0"       # the first arm
    drive: pwm                  # duty through the robot file's motor model; current mode needs
                                # current_options and current_command_channels (docs/hardware.md)
    # The rest are the defaults, from Quanser's own driver (docs/hardware.md, to confirm on the arm):
    pwm_options: "j0_mode=1;j1_mode=1;j2_mode=1;j3_mode=1;gripper_mode=0;"
    safe_options: "j0_mode=0;j1_mode=0;j2_mode=0;j3_mode=0;gripper_mode=0;"
    supply_voltage_v: 12
    position_channels: [1000, 1001, 1002, 1003]
    speed_channels: [3000, 3001, 3002, 3003]
    current_channels: [5, 6, 7, 8]
    temperature_channels: [10000, 10001, 10002, 10003]
    pwm_channels: [11000, 11001, 11002, 11003]
    position_command_channels: [1000, 1001, 1002, 1003]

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
  hal_error_cycles: 3
  motor_temperature_max_c: 50      # the QArm's limit
  current_overload_s: 0.1          # the instantaneous rating for at most 0.1 s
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
