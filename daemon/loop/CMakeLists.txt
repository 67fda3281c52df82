# The real-time part: the cycle, its timer, the supervisor, the clocks, the latency histograms,
# the lock-free channels to the other threads and the real-time set-up. Nothing here allocates,
# logs or blocks once the loop runs; no JSON, sockets or spdlog (tests/daemon/layering_test.cpp).
qarm_daemon_library(loop
  SOURCES src/loop_clock.cpp src/latency_histogram.cpp src/cycle_timer.cpp src/reference_timing.cpp
          src/supervisor.cpp src/command_channel.cpp src/telemetry_channel.cpp src/control_loop.cpp
          src/loop_commands.cpp src/realtime.cpp src/stream_reference.cpp src/law_blend.cpp src/start_planner.cpp
          src/loop_reference.cpp src/status_publisher.cpp src/motor_heat.cpp
  PUBLIC qarm::telemetry qarm::stream qarm::controller qarm::hal Boost::headers Threads::Threads)
