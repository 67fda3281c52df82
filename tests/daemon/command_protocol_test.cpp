// The command socket's request lines: what a client writes is what qarmd reads.

#include "qarm/daemon/protocol/command_protocol.hpp"

#include <gtest/gtest.h>

#include <string>

#include "randomizer.hpp"

namespace qarm::daemon {
namespace {

TEST(CommandProtocol, EveryRequestLineIsReadBackAsTheSameRequest) {
  constexpr Request::Kind kKinds[] = {Request::Kind::Status, Request::Kind::Start,      Request::Kind::Stop,
                                      Request::Kind::Hold,   Request::Kind::ClearFault, Request::Kind::Reload,
                                      Request::Kind::Stats,  Request::Kind::Tail};
  test::Randomizer random(14, 2000);
  for (long k = 0; k < random.count(); ++k) {
    Request r;
    r.kind = kKinds[random.integer<int>(0, 7)];
    if (r.kind == Request::Kind::Start || r.kind == Request::Kind::Reload) {
      if (random.integer<int>(0, 1) == 1) r.path = "/etc/qarmd/file-" + std::to_string(k) + ".yaml";
    }
    if (r.kind == Request::Kind::Tail) r.rate_hz = random.uniform(kMinTailRateHz, kMaxTailRateHz);
    switch (random.integer<int>(0, 2)) {
      case 0: break;
      case 1: r.id = k; break;
      default: r.id = "id-" + std::to_string(k); break;
    }
    const std::string line = request_line(r);
    ASSERT_EQ(line.back(), '\n');
    const ParsedRequest p = parse_request(std::string_view(line).substr(0, line.size() - 1));
    ASSERT_TRUE(p.ok) << line << p.error;
    EXPECT_EQ(p.request.kind, r.kind) << line;
    EXPECT_EQ(p.request.path, r.path) << line;
    EXPECT_EQ(p.request.rate_hz, r.rate_hz) << line;
    EXPECT_EQ(p.request.id, r.id) << line;
  }
}

TEST(CommandProtocol, CommandNamesAreReadBack) {
  for (const char* name : {"status", "start", "stop", "hold", "clear-fault", "reload", "stats", "tail"}) {
    ASSERT_TRUE(parse_kind(name).has_value()) << name;
    EXPECT_EQ(to_string(*parse_kind(name)), name);
  }
  EXPECT_FALSE(parse_kind("fly").has_value());
}

}  // namespace
}  // namespace qarm::daemon
