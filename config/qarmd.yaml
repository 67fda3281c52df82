# qarmd on the simulated QArm: the 500 Hz gains on the paper's simulation trajectory and
# envelope (scenario S1: Q2 = Q3 = 0.3 rad at start), with the torque held 2 ms, the QArm's
# torque limits, 12-bit encoders, Quanser's friction and the paper's model error. The same
# run as config/scenarios/qarm_sim_500hz.yaml, through the daemon. docs/configuration.md
# describes every key.
name: qarmd_sim
robot: robots/qarm.yaml
gains: gains/qarm_sim_500hz.yaml

trajectory:
  - {type: constant, value_rad: 0.0}
  - {type: sinusoid, amplitude_rad: 0.5, period_s: 7.5}    # 0.5 sin(4 pi t / 15)
  - {type: sinusoid, amplitude_rad: 0.5, period_s: 15.0}   # 0.5 sin(2 pi t / 15)
  - {type: constant, value_rad: 0.0}

backend:
  kind: simulated
  simulated:
    plant:
      substeps: 5                         # RK4 steps of 0.4 ms; within 6e-6 rad of 10 steps (docs/control.md)
      model_error: {delta_M: 0.2, delta_C: 0.1, delta_G: 0.3}
      friction: true
      torque_saturation: true
      encoder_quantisation: true
    initial_state:
      q_rad: [0.0, 0.3, 0.3, 0.0]

loop:
  mode: run                # run: start at launch, exit when the run ends; service: wait for qarmctl start
  rate_hz: 500
  clock: real              # real: 500 Hz wall time; virtual: as fast as it computes
  duration_s: 0            # 0: until SIGTERM / SIGINT (Ctrl-C)
  priority: 80             # SCHED_FIFO
  cpu: 1                   # the loop thread's CPU; -1: any
  realtime: best_effort    # best_effort: warn and run without; required: refuse to start
  # count: on the simulated arm a missed deadline is counted and reported, not a fault, and a
  # stall pauses the simulated run (docs/daemon.md); every hardware configuration faults.
  overruns: {max_consecutive: 3, max_in_window: 10, window_cycles: 500, action: count}

telemetry:
  directory: out/qarmd     # relative to the working directory
  decimation: 1            # every cycle

safety:
  velocity_limit_factor: 1.2      # hard limit 1.2 c2 (1.2 x the rated speed where c2 = inf)
  position_margin_rad: 0.0
  torque_overload_s: 0.1          # the law at the instantaneous rating or more for longer: fault (below it, the motor heat model)
  envelope_fault: true            # |e| >= lambda after T_p: fault
  encoder_jump_rad: 0.05          # one cycle's step larger than this: fault
  frozen_sensor_motion_rad: 0.003 # about 2 counts implied by the velocity with no count change
  hal_error_cycles: 1
  stop: {decelerate_s: 0.5, hold_s: 0.5}

commands:                         # qarmctl and hot reload (docs/commands.md)
  socket: out/qarmd/qarmd.sock    # relative to the working directory; absent: no socket
  stream_socket: out/qarmd/stream.sock  # setpoints from a program (docs/streaming.md); absent: none
  stream_timeout_s: 0.1           # no setpoint this long: slow to rest and hold
  # group: qarm                   # absent: qarmd's own group may connect (and root, and qarmd's user)
  reload_blend_s: 0.1             # a reload moves the torque from the old law's to the new one's over this
  client_idle_timeout_s: 5
  max_clients: 8
