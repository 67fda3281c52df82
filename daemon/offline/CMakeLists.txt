# What qarm-sim and qarm-sweep add: a scenario run, and grids of them.
qarm_daemon_library(offline
  SOURCES src/simulation.cpp src/sweep.cpp
  PUBLIC qarm::loop qarm::setup qarm::backends qarm::telemetry Threads::Threads)
