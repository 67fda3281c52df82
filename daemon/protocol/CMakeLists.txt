# The command socket's requests and replies (docs/commands.md) for both ends, and the client of it.
qarm_daemon_library(protocol
  SOURCES src/command_protocol.cpp src/command_client.cpp
  PUBLIC nlohmann_json::nlohmann_json)
# The setpoint stream's C++ example, built against the installable header alone, so a change
# that breaks a user's program breaks the build (it is installed as source).
add_executable(qarm-stream-circle-example examples/stream_circle.cpp)
target_link_libraries(qarm-stream-circle-example PRIVATE qarm::stream)
qarm_set_warnings(qarm-stream-circle-example)
