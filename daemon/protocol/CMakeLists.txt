# The command socket's requests and replies (docs/commands.md), for both ends.
qarm_daemon_library(protocol
  SOURCES src/command_protocol.cpp
  PUBLIC nlohmann_json::nlohmann_json)
