# From a validated configuration to the loop's settings and first law (the one place that reads
# config's structs and fills the loop's).
qarm_daemon_library(setup
  SOURCES src/loop_setup.cpp
  PUBLIC qarm::loop qarm::config)
