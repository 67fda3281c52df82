// libFuzzer target for the command socket's request parser: any bytes as one request line.
// Nothing may crash or trip the sanitizers; a refusal always says why; whatever parses names a
// known command and keeps its argument's rules; every reply line built from it is one line of
// valid JSON; and the line a client writes for it (request_line) reads back as the same request.
//   scripts/test/fuzz.sh 60 command_request

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include <nlohmann/json.hpp>

#include "qarm/daemon/protocol/command_protocol.hpp"

namespace d = qarm::daemon::protocol;

namespace {

void expect_one_json_line(const std::string& line) {
  if (line.empty() || line.back() != '\n' || line.find('\n') != line.size() - 1) std::abort();
  const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("ok")) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view line(reinterpret_cast<const char*>(data), size);
  const d::ParsedRequest p = d::parse_request(line);
  if (!p.ok) {
    if (p.error.empty()) std::abort();
    expect_one_json_line(d::error_line(p.error, p.request.id));
    return 0;
  }
  if (size + 1 > d::kMaxRequestBytes) std::abort();
  const d::Request& r = p.request;
  if (d::to_string(r.kind) == "unknown") std::abort();
  if (!r.path.empty() && r.kind != d::Request::Kind::Start && r.kind != d::Request::Kind::Reload) std::abort();
  if (!(r.rate_hz >= d::kMinTailRateHz && r.rate_hz <= d::kMaxTailRateHz)) std::abort();
  if (!r.id.is_primitive()) std::abort();
  expect_one_json_line(d::reply_line({{"echo", r.path}}, r.id));
  // What a client would write for this request reads back as the same request.
  const std::string written = d::request_line(r);
  const d::ParsedRequest again = d::parse_request(std::string_view(written).substr(0, written.size() - 1));
  if (!again.ok || again.request.kind != r.kind || again.request.path != r.path || again.request.id != r.id)
    std::abort();
  if (r.kind == d::Request::Kind::Tail && again.request.rate_hz != r.rate_hz) std::abort();
  return 0;
}
