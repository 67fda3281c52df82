// The command socket's request lines: what a client writes is what qarmd reads, and what it
// must not read.

#include "qarm/daemon/protocol/command_protocol.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <string>

#include "randomizer.hpp"

namespace qarm::daemon::protocol {
namespace {

using nlohmann::json;

TEST(CommandProtocol, ParsesEveryCommandAndItsArgument) {
  struct Case {
    const char* line;
    Request::Kind kind;
    const char* path;
    double rate;
  };
  for (const Case& c : {Case{R"({"cmd":"status"})", Request::Kind::Status, "", 10.0},
                        Case{R"({"cmd":"start","trajectory":"/t.yaml"})", Request::Kind::Start, "/t.yaml", 10.0},
                        Case{R"({"cmd":"start"})", Request::Kind::Start, "", 10.0},
                        Case{R"({"cmd":"stop"})", Request::Kind::Stop, "", 10.0},
                        Case{R"({"cmd":"hold","id":3})", Request::Kind::Hold, "", 10.0},
                        Case{R"({"cmd":"clear-fault"})", Request::Kind::ClearFault, "", 10.0},
                        Case{R"({"cmd":"reload","gains":"g.yaml"})", Request::Kind::Reload, "g.yaml", 10.0},
                        Case{R"({"cmd":"stats"})", Request::Kind::Stats, "", 10.0},
                        Case{R"({"cmd":"tail","rate_hz":25})", Request::Kind::Tail, "", 25.0}}) {
    const ParsedRequest p = parse_request(c.line);
    ASSERT_TRUE(p.ok) << c.line << ": " << p.error;
    EXPECT_EQ(p.request.kind, c.kind) << c.line;
    EXPECT_EQ(p.request.path, c.path) << c.line;
    EXPECT_DOUBLE_EQ(p.request.rate_hz, c.rate) << c.line;
  }
  EXPECT_EQ(parse_request(R"({"cmd":"hold","id":3})").request.id, 3);
}

TEST(CommandProtocol, RefusesWhatIsNotARequest) {
  for (const char* line :
       {"", "{", "null", "[]", "\"status\"", R"({"cmd":1})", R"({"cmd":"status","id":[1]})",
        R"({"cmd":"start","trajectory":""})", R"({"cmd":"start","trajectory":3})", R"({"cmd":"tail","rate_hz":"fast"})",
        R"({"cmd":"tail","rate_hz":0})", R"({"cmd":"tail","rate_hz":1e400})", R"({"cmd":"reload","trajectory":"x"})",
        R"({"cmd":"status","extra":1})",
        "{\"cmd\":\"st"
        "\xff"
        "atus\"}"}) {
    const ParsedRequest p = parse_request(line);
    EXPECT_FALSE(p.ok) << line;
    EXPECT_FALSE(p.error.empty()) << line;
  }
  EXPECT_FALSE(parse_request(std::string(5000, ' ')).ok);
  const std::string reply = error_line("bad \xff byte", "x");
  EXPECT_TRUE(json::parse(reply, nullptr, false).is_object()) << "invalid UTF-8 in an error is replaced, not thrown";
}

// A FIFO named in a reload or a start is refused at once: the command thread never waits in
// open() for a writer, and the next command is answered.
TEST(CommandProtocol, ReadsMoveToAndHomeAndRefusesHostileValues) {
  ParsedRequest p = parse_request(R"({"cmd":"move-to","q_rad":[0.1,-0.2,0.3,0],"duration_s":2.5})");
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_EQ(p.request.kind, Request::Kind::MoveTo);
  EXPECT_EQ(p.request.goal_rad, (std::vector<double>{0.1, -0.2, 0.3, 0.0}));
  EXPECT_DOUBLE_EQ(p.request.duration_s, 2.5);
  EXPECT_EQ(parse_request(request_line(p.request)).request.goal_rad, p.request.goal_rad);
  EXPECT_DOUBLE_EQ(parse_request(request_line(p.request)).request.duration_s, 2.5);
  p = parse_request(R"({"cmd":"start","stream":true})");
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_TRUE(p.request.stream);
  EXPECT_TRUE(parse_request(request_line(p.request)).request.stream);
  EXPECT_FALSE(parse_request(R"({"cmd":"start","stream":1})").ok);
  EXPECT_FALSE(parse_request(R"({"cmd":"start","stream":true,"trajectory":"t.yaml"})").ok);
  EXPECT_FALSE(parse_request(R"({"cmd":"hold","stream":true})").ok);
  p = parse_request(R"({"cmd":"home"})");
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_EQ(p.request.kind, Request::Kind::Home);
  EXPECT_EQ(p.request.duration_s, 0.0);
  for (const char* line :
       {R"({"cmd":"move-to"})", R"({"cmd":"move-to","q_rad":[]})", R"({"cmd":"move-to","q_rad":0.1})",
        R"({"cmd":"move-to","q_rad":["0",0,0,0]})", R"({"cmd":"move-to","q_rad":[1e400,0,0,0]})",
        R"({"cmd":"move-to","q_rad":[0,0,0,0,0,0,0,0,0]})", R"({"cmd":"move-to","q_rad":[0,0,0,0],"duration_s":1e308})",
        R"({"cmd":"move-to","q_rad":[0,0,0,0],"duration_s":0})",
        R"({"cmd":"move-to","q_rad":[0,0,0,0],"duration_s":-1})",
        R"({"cmd":"move-to","q_rad":[0,0,0,0],"duration_s":"2"})", R"({"cmd":"home","q_rad":[0,0,0,0]})",
        R"({"cmd":"move-to","q_rad":[0,0,0,0],"trajectory":"x"})"}) {
    const ParsedRequest bad = parse_request(line);
    EXPECT_FALSE(bad.ok) << line;
    EXPECT_FALSE(bad.error.empty()) << line;
  }
}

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
    if (r.kind == Request::Kind::Start && random.integer<int>(0, 1) == 1) r.payload_kg = random.uniform(0.0, 0.35);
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
    EXPECT_EQ(p.request.payload_kg, r.payload_kg) << line;
  }
}

TEST(CommandProtocol, AStartDeclaresItsPayloadInKilogramsAndNothingHostile) {
  const ParsedRequest ok = parse_request(R"({"cmd": "start", "payload_kg": 0.2})");
  ASSERT_TRUE(ok.ok) << ok.error;
  ASSERT_TRUE(ok.request.payload_kg.has_value());
  EXPECT_DOUBLE_EQ(*ok.request.payload_kg, 0.2);
  EXPECT_FALSE(parse_request(R"({"cmd": "start"})").request.payload_kg.has_value());
  for (const char* bad :
       {R"({"cmd": "start", "payload_kg": -0.1})", R"({"cmd": "start", "payload_kg": 1e308})",
        R"({"cmd": "start", "payload_kg": "0.2"})", R"({"cmd": "start", "payload_kg": null})",
        R"({"cmd": "start", "payload_kg": [0.2]})", R"({"cmd": "move-to", "q_rad": [0], "payload_kg": 0.1})"}) {
    const ParsedRequest p = parse_request(bad);
    EXPECT_FALSE(p.ok) << bad;
    EXPECT_NE(p.error.find("payload_kg"), std::string::npos) << bad << ": " << p.error;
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
}  // namespace qarm::daemon::protocol
