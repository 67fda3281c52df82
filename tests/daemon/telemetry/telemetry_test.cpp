#include "qarm/daemon/telemetry/csv_writer.hpp"
#include "qarm/daemon/telemetry/run_statistics.hpp"
#include "qarm/daemon/telemetry/run_summary.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "test_paths.hpp"

namespace qarm::daemon::telemetry {
namespace {

controller::PerformanceSpec two_joint_spec() {
  controller::PerformanceSpec spec;
  spec.preset_time_s = 1.0;
  spec.joints = {{{0.2, 0.005, 2.0}, 3.0, 2.5}, {{0.2, 0.005, 2.0}, 3.0, std::numeric_limits<double>::infinity()}};
  return spec;
}

TEST(CsvTelemetry, HeaderNamesEveryColumnPerJoint) {
  const std::string h = CsvTelemetryWriter::header(2);
  EXPECT_EQ(h,
            "t,xd_1,q_1,e_1,bound_1,dq_1,dq_bound_1,tau_1,dhat_1,d_1,"
            "xd_2,q_2,e_2,bound_2,dq_2,dq_bound_2,tau_2,dhat_2,d_2,heat_1,heat_2,ext_1,ext_2,contact_1,contact_2\n");
}

TEST(CsvTelemetry, WritesOneRowPerSampleWithInfinityForAnUnboundedJoint) {
  const std::string path = (test::scratch_directory() / "telemetry.csv").string();
  TelemetrySample s;
  s.resize(2);
  s.t_s = 0.5;
  s.dq_bound[0] = 2.5;
  s.dq_bound[1] = std::numeric_limits<double>::infinity();
  s.tau[1] = -1.25;
  s.heat[1] = 0.625;
  s.external[0] = -0.375;
  s.contact[1] = 1.5;
  {
    CsvTelemetryWriter w(path, 2);
    w.write(s);
    w.write(s);
    w.close();
  }
  std::ifstream in(path);
  std::string header, row, second, extra;
  std::getline(in, header);
  std::getline(in, row);
  std::getline(in, second);
  EXPECT_FALSE(std::getline(in, extra));
  EXPECT_EQ(row, "0.500000,0,0,0,0,0,2.5,0,0,0,0,0,0,0,0,inf,-1.25,0,0,0,0.625,-0.375,0,0,1.5");
  EXPECT_EQ(row, second);
}

TEST(CsvTelemetry, UnwritablePathIsAClearError) {
  try {
    CsvTelemetryWriter w("/nonexistent-dir/x/telemetry.csv", 2);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/x/telemetry.csv"), std::string::npos);
  }
}

TEST(RunStatistics, CountsEnvelopeViolationsOnlyFromTp) {
  RunStatistics stats(two_joint_spec(), {21.2, 10.6});
  TelemetrySample s;
  s.resize(2);
  s.t_s = 0.5;
  s.e[0] = 0.15;  // outside lambda(0.5) = 0.077 but before T_p: not a violation
  stats.add(s);
  s.t_s = 2.0;
  s.e[0] = 0.01;  // lambda(2) = 0.0085: a violation, ratio 1.17
  s.e[1] = -0.004;
  stats.add(s);
  const auto j = stats.joints();
  EXPECT_EQ(j[0].envelope_violations_after_tp, 1);
  EXPECT_NEAR(j[0].max_error_ratio_after_tp, 0.01 / (0.195 * std::exp(-4.0) + 0.005), 1e-12);
  EXPECT_EQ(j[1].envelope_violations_after_tp, 0);
  EXPECT_NEAR(j[0].rms_error_after_tp, 0.01, 1e-15);
  EXPECT_EQ(stats.samples(), 2);
}

TEST(RunStatistics, TracksPeaksBoundsAndUncertaintyError) {
  RunStatistics stats(two_joint_spec(), {21.2, 10.6});
  TelemetrySample s;
  s.resize(2);
  for (int k = 0; k < 4; ++k) {
    s.t_s = 1.0 + k;
    s.dq[0] = k == 2 ? -2.6 : 1.0;  // one sample beyond c_2 = 2.5
    s.dq[1] = 100.0;                // no bound on joint 2
    s.tau[1] = k == 3 ? -30.0 : 1.0;
    s.d[0] = 1.0;
    s.dhat[0] = k % 2 == 0 ? 0.5 : 1.5;
    stats.add(s);
  }
  const auto j = stats.joints();
  EXPECT_EQ(j[0].velocity_bound_violations, 1);
  EXPECT_DOUBLE_EQ(j[0].peak_abs_velocity, 2.6);
  EXPECT_EQ(j[1].velocity_bound_violations, 0);
  EXPECT_DOUBLE_EQ(j[1].peak_abs_torque, 30.0);
  EXPECT_DOUBLE_EQ(j[1].torque_limit, 10.6);
  EXPECT_DOUBLE_EQ(j[0].mean_abs_uncertainty_error, 0.5);
}

TEST(Summary, HasEveryFieldAndNullForNoFault) {
  RunStatistics stats(two_joint_spec(), {21.2, 10.6});
  const nlohmann::json ok = summary_json(stats.joints(), std::nullopt, 10, 10, 0.02, 0.001);
  EXPECT_TRUE(ok["fault"].is_null());
  EXPECT_EQ(ok["samples"], 10);
  EXPECT_EQ(ok["cycles"], 10);
  ASSERT_EQ(ok["joints"].size(), 2u);
  for (const char* key :
       {"envelope_violations_after_tp", "max_error_ratio_after_tp", "peak_abs_velocity", "velocity_bound",
        "velocity_bound_violations", "peak_abs_torque", "torque_limit", "mean_abs_uncertainty_error"}) {
    EXPECT_TRUE(ok["joints"][0].contains(key)) << key;
  }
  EXPECT_EQ(ok["joints"][0]["velocity_bound"], 2.5);
  EXPECT_TRUE(ok["joints"][1]["velocity_bound"].is_null());  // unconstrained
  const nlohmann::json bad =
      summary_json(stats.joints(), FaultRecord{0.142, Finding::of(Reason::VelocityBarrier, 2)}, 71, 71, 0.142, 0.01);
  EXPECT_EQ(bad["fault"]["joint"], 3);  // 1-based in files
  EXPECT_EQ(bad["fault"]["reason"], "velocity_barrier");
  EXPECT_DOUBLE_EQ(bad["fault"]["time"].get<double>(), 0.142);
}

}  // namespace
}  // namespace qarm::daemon::telemetry
