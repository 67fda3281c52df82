#pragma once
// Large waypoint files for the tests of loading (a trajectory as big as the limits allow).

#include <cmath>
#include <sstream>
#include <string>

#include "test_paths.hpp"

namespace qarm::test {

/// A waypoint file of `points` waypoints 0.1 s apart, a slow wave inside every goal range from
/// the shipped start pose (0, 0.3, 0.3, 0), with its CSV beside it, both in the scratch
/// directory: 20,000 points are 0.95 MB of CSV. Returns the file's path.
inline std::string waypoint_file(const std::string& name, int points) {
  std::ostringstream csv;
  csv << "t_s,q1_rad,q2_rad,q3_rad,q4_rad\n" << std::fixed;
  csv.precision(6);
  for (int k = 0; k < points; ++k) {
    const double t = 0.1 * k;
    csv << t << ',' << 0.1 * (1 - std::cos(t / 5)) << ',' << 0.3 + 0.05 * (1 - std::cos(t / 7)) << ','
        << 0.3 + 0.05 * (1 - std::cos(t / 9)) << ',' << 0.1 * (1 - std::cos(t / 11)) << '\n';
  }
  write_file(name + ".csv", csv.str());
  return write_file(name + ".yaml", "trajectory:\n  type: waypoints\n  csv: " + name + ".csv\n");
}

}  // namespace qarm::test
