# What a run records: one period's sample, the run's statistics, telemetry.csv, summary.json.
qarm_daemon_library(telemetry
  SOURCES src/reason.cpp src/sample.cpp src/run_statistics.cpp src/run_summary.cpp src/csv_writer.cpp src/output_file.cpp
  PUBLIC qarm::controller nlohmann_json::nlohmann_json)
