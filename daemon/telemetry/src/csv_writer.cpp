#include "qarm/daemon/telemetry/csv_writer.hpp"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "qarm/daemon/telemetry/output_file.hpp"

namespace qarm::daemon::telemetry {

CsvTelemetryWriter::CsvTelemetryWriter(const std::string& path, int joint_count)
    : path_(path), joint_count_(joint_count) {
  const int fd = create_output_file(path);  // never through a link planted at the name
  file_ = ::fdopen(fd, "w");
  if (file_ == nullptr) {
    const int err = errno;
    ::close(fd);
    throw std::runtime_error("cannot write telemetry to " + path + ": " + std::strerror(err));
  }
  const std::string h = header(joint_count);
  std::fputs(h.c_str(), file_);
}

CsvTelemetryWriter::~CsvTelemetryWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

std::string CsvTelemetryWriter::header(int joint_count) {
  std::string h = "t";
  for (int i = 1; i <= joint_count; ++i) {
    for (const char* c : {"xd", "q", "e", "bound", "dq", "dq_bound", "tau", "dhat", "d"}) {
      h += ',';
      h += c;
      h += '_';
      h += std::to_string(i);
    }
  }
  // Each motor's modelled heat after the joints' columns (1 = its limit; docs/daemon.md).
  for (int i = 1; i <= joint_count; ++i) h += ",heat_" + std::to_string(i);
  // Then the momentum observer's external torque [N m] (docs/safety.md).
  for (int i = 1; i <= joint_count; ++i) h += ",ext_" + std::to_string(i);
  // And, in simulation, the torque the plant's walls put on the joints [N m].
  for (int i = 1; i <= joint_count; ++i) h += ",contact_" + std::to_string(i);
  return h + "\n";
}

void CsvTelemetryWriter::write(const TelemetrySample& s) {
  std::fprintf(file_, "%.6f", s.t_s);
  for (Eigen::Index i = 0; i < joint_count_; ++i) {
    for (const JointVector* v : {&s.xd, &s.q, &s.e, &s.bound, &s.dq, &s.dq_bound, &s.tau, &s.dhat, &s.d}) {
      const double x = (*v)[i];
      if (std::isinf(x)) {
        std::fputs(x > 0 ? ",inf" : ",-inf", file_);
      } else {
        std::fprintf(file_, ",%.9g", x);
      }
    }
  }
  for (Eigen::Index i = 0; i < joint_count_; ++i) std::fprintf(file_, ",%.6g", i < s.heat.size() ? s.heat[i] : 0.0);
  for (Eigen::Index i = 0; i < joint_count_; ++i) {
    std::fprintf(file_, ",%.6g", i < s.external.size() ? s.external[i] : 0.0);
  }
  for (Eigen::Index i = 0; i < joint_count_; ++i)
    std::fprintf(file_, ",%.6g", i < s.contact.size() ? s.contact[i] : 0.0);
  std::fputc('\n', file_);
}

void CsvTelemetryWriter::close() {
  if (file_ == nullptr) return;
  const bool failed = std::ferror(file_) != 0;
  const int rc = std::fclose(file_);
  file_ = nullptr;
  if (failed || rc != 0) throw std::runtime_error("writing telemetry to " + path_ + " failed");
}

}  // namespace qarm::daemon::telemetry
