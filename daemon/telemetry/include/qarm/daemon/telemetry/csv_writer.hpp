#pragma once
// telemetry.csv: a header, then one row a sample, in SI units (docs/operation.md, "The offline tools").

#include <cstdio>
#include <string>

#include "qarm/daemon/telemetry/sample.hpp"

namespace qarm::daemon::telemetry {

/// Writes telemetry.csv: a header, then one row a sample. Not real-time safe (file I/O).
class CsvTelemetryWriter {
 public:
  /// Opens `path` for writing; throws std::runtime_error naming the path on failure.
  CsvTelemetryWriter(const std::string& path, int joint_count);
  ~CsvTelemetryWriter();
  CsvTelemetryWriter(const CsvTelemetryWriter&) = delete;
  CsvTelemetryWriter& operator=(const CsvTelemetryWriter&) = delete;

  void write(const TelemetrySample& sample);
  /// Flushes and closes; throws std::runtime_error if the data did not reach the file.
  void close();

  static std::string header(int joint_count);

 private:
  std::FILE* file_ = nullptr;
  std::string path_;
  int joint_count_;
};

}  // namespace qarm::daemon::telemetry
