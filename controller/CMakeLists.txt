add_library(qarm_controller
  src/baseline_controllers.cpp
  src/chain_dynamics.cpp
  src/dynamics.cpp
  src/joint_controller.cpp
  src/performance_envelope.cpp
  src/ppc_controller.cpp
  src/trajectory.cpp
  src/velocity_estimator.cpp)
add_library(qarm::controller ALIAS qarm_controller)
target_include_directories(qarm_controller PUBLIC include PRIVATE src)
target_link_libraries(qarm_controller PUBLIC Eigen3::Eigen PRIVATE qarm_kdl)
qarm_set_warnings(qarm_controller)
# The simulated plant evaluates these dynamics forty times a control period. Under the
# sanitizers the build's -O1 left every small Eigen operation of them an instrumented call
# (a plant period took 1.7 ms and the real-clock sandbox run overran); at -O2 they are inlined
# and still instrumented.
if(QARM_SANITIZE)
  set_source_files_properties(src/chain_dynamics.cpp PROPERTIES COMPILE_OPTIONS "-O2")
endif()
