# The configured backend built as a JointHardware: the simulated plant, or the USB device.
qarm_daemon_library(backends
  SOURCES src/simulated_backend.cpp src/backend.cpp
  PUBLIC qarm::loop qarm::sim_backend qarm::hal)
