# qarmd around the loop: the command socket, the telemetry writer, the log, sd_notify, and the
# assembly of them all (Daemon).
qarm_daemon_library(service
  SOURCES src/daemon.cpp src/command_server.cpp src/command_listener.cpp src/client_connection.cpp
          src/command_jobs.cpp src/file_loader.cpp src/status_report.cpp src/telemetry_writer.cpp src/logging.cpp src/log_text.cpp
          src/service_notifier.cpp src/config_report.cpp src/stream_server.cpp
  PUBLIC qarm::loop qarm::setup qarm::telemetry qarm::protocol spdlog::spdlog Threads::Threads
  PRIVATE PkgConfig::SYSTEMD)
