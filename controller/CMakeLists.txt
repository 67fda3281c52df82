add_library(qarm_controller
  src/baseline_controllers.cpp
  src/chain_dynamics.cpp
  src/dynamics.cpp
  src/envelope_start.cpp
  src/joint_controller.cpp
  src/momentum_observer.cpp
  src/performance_envelope.cpp
  src/ppc_controller.cpp
  src/trajectory.cpp
  src/velocity_estimator.cpp)
add_library(qarm::controller ALIAS qarm_controller)
target_include_directories(qarm_controller PUBLIC include PRIVATE src)
target_link_libraries(qarm_controller PUBLIC Eigen3::Eigen PRIVATE qarm_kdl)
qarm_set_warnings(qarm_controller)
# The simulated plant evaluates these dynamics forty times a control period. Under the
# sanitizers they are built as the KDL they stand in for is (Debian's, optimised and not
# instrumented): instrumented, they were three quarters of a sanitized run's time (a 10 s
# qarm-sim run, 9.5 s of CPU against 2.4 s). They touch only fixed arrays of the joint count
# the constructor checks, and ChainDynamics.* holds them to KDL's values in every build.
if(QARM_SANITIZE)
  set_source_files_properties(src/chain_dynamics.cpp PROPERTIES COMPILE_OPTIONS "-O2;-fno-sanitize=all")
endif()
