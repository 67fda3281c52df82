# The configured backend built as a JointHardware: the simulated plant, the USB device, or a
# stock QArm through the HIL SDK; and the hardware check that reads it with the torque off.
qarm_daemon_library(backends
  SOURCES src/simulated_backend.cpp src/backend.cpp src/hardware_check.cpp
  PUBLIC qarm::loop qarm::config qarm::sim_backend qarm::hal)
