# The command socket's requests and replies (docs/commands.md) for both ends, and the client of it.
qarm_daemon_library(protocol
  SOURCES src/command_protocol.cpp src/command_client.cpp
  PUBLIC nlohmann_json::nlohmann_json)
