#include "qarm/daemon/protocol/command_protocol.hpp"

#include <array>
#include <cmath>
#include <utility>

namespace qarm::daemon::protocol {
namespace {

struct Command {
  std::string_view name;
  Request::Kind kind;
  std::array<std::string_view, 3> arguments;  ///< the optional argument keys (empty: none)
  bool goal_required = false;
};

constexpr std::array<Command, 11> kCommands{{
    {"status", Request::Kind::Status, {}},
    {"start", Request::Kind::Start, {"trajectory", "stream", "payload_kg"}},
    {"stop", Request::Kind::Stop, {}},
    {"hold", Request::Kind::Hold, {}},
    {"clear-fault", Request::Kind::ClearFault, {}},
    {"reload", Request::Kind::Reload, {"gains"}},
    {"stats", Request::Kind::Stats, {}},
    {"tail", Request::Kind::Tail, {"rate_hz"}},
    {"move-to", Request::Kind::MoveTo, {"q_rad", "duration_s"}, true},
    {"home", Request::Kind::Home, {"duration_s"}},
    {"recover", Request::Kind::Recover, {}},
}};

bool takes(const Command& c, std::string_view key) noexcept {
  return !key.empty() && (c.arguments[0] == key || c.arguments[1] == key || c.arguments[2] == key);
}

std::string arguments_text(const Command& c) {
  if (c.arguments[0].empty()) return "no arguments";
  std::string out = "only \"" + std::string(c.arguments[0]) + '"';
  if (!c.arguments[2].empty()) out += ", \"" + std::string(c.arguments[1]) + '"';
  const std::string_view last = !c.arguments[2].empty() ? c.arguments[2] : c.arguments[1];
  if (!last.empty()) out += " and \"" + std::string(last) + '"';
  return out;
}

ParsedRequest refuse(std::string error, nlohmann::json id = nullptr) {
  ParsedRequest out;
  out.error = std::move(error);
  out.request.id = std::move(id);
  return out;
}

const Command& command_of(Request::Kind kind) noexcept {
  for (const Command& c : kCommands) {
    if (c.kind == kind) return c;
  }
  return kCommands[0];
}

std::string names() {
  std::string out;
  for (const Command& c : kCommands) out += (out.empty() ? "" : ", ") + std::string(c.name);
  return out;
}

}  // namespace

std::string_view to_string(Request::Kind kind) noexcept { return command_of(kind).name; }

std::optional<Request::Kind> parse_kind(std::string_view name) noexcept {
  for (const Command& c : kCommands) {
    if (c.name == name) return c.kind;
  }
  return std::nullopt;
}

ParsedRequest parse_request(std::string_view line) {
  if (line.size() + 1 > kMaxRequestBytes) {
    return refuse("request longer than " + std::to_string(kMaxRequestBytes) + " bytes");
  }
  const nlohmann::json j = nlohmann::json::parse(line.begin(), line.end(), nullptr, false);
  if (j.is_discarded()) return refuse("not JSON: a request is one JSON object per line");
  if (!j.is_object()) return refuse("a request must be a JSON object, e.g. {\"cmd\": \"status\"}");
  nlohmann::json id;
  if (const auto it = j.find("id"); it != j.end()) {
    if (!it->is_primitive()) return refuse("\"id\" must be a string, number, boolean or null");
    id = *it;
  }
  const auto cmd = j.find("cmd");
  if (cmd == j.end() || !cmd->is_string()) return refuse("\"cmd\" must be a string: one of " + names(), id);
  const auto& name = cmd->get_ref<const std::string&>();
  const std::optional<Request::Kind> kind = parse_kind(name);
  if (!kind) return refuse("unknown command '" + name + "': one of " + names(), id);
  const Command* command = &command_of(*kind);

  ParsedRequest out;
  out.request.kind = command->kind;
  out.request.id = id;
  for (const auto& [key, value] : j.items()) {
    if (key == "cmd" || key == "id") continue;
    if (!takes(*command, key)) {
      std::string why = "'" + name + "' takes " + arguments_text(*command);
      why += ", not \"";
      why += key;
      why += '"';
      return refuse(std::move(why), id);
    }
    if (key == "rate_hz") {
      if (!value.is_number()) return refuse("\"rate_hz\" must be a number", id);
      const double rate = value.get<double>();
      if (!(rate >= kMinTailRateHz && rate <= kMaxTailRateHz)) {
        return refuse("\"rate_hz\" must be between 0.1 and 50 (the loop publishes its status at 50 Hz)", id);
      }
      out.request.rate_hz = rate;
    } else if (key == "stream") {
      if (!value.is_boolean()) return refuse("\"stream\" must be true or false", id);
      out.request.stream = value.get<bool>();
    } else if (key == "payload_kg") {
      if (!value.is_number()) return refuse("\"payload_kg\" must be a number of kilograms", id);
      const double kg = value.get<double>();
      if (!(kg >= 0.0 && kg <= kMaxPayloadKg)) {
        return refuse(
            "\"payload_kg\" must be between 0 and 10 kg (the robot file's payload_max_kg is the arm's "
            "rating)",
            id);
      }
      out.request.payload_kg = kg;
    } else if (key == "duration_s") {
      if (!value.is_number()) return refuse("\"duration_s\" must be a number of seconds", id);
      const double d = value.get<double>();
      if (!(d > 0.0 && d <= kMaxMoveDurationS)) {
        return refuse("\"duration_s\" must be > 0 and at most 3600 s (leave it out for the shortest move)", id);
      }
      out.request.duration_s = d;
    } else if (key == "q_rad") {
      if (!value.is_array() || value.empty() || value.size() > kMaxGoalJoints) {
        return refuse("\"q_rad\" must be a list of 1 to 8 joint angles [rad]", id);
      }
      for (const auto& q : value) {
        if (!q.is_number() || !std::isfinite(q.get<double>())) {
          return refuse("\"q_rad\" must hold finite numbers [rad]", id);
        }
        out.request.goal_rad.push_back(q.get<double>());
      }
    } else {
      if (!value.is_string() || value.get_ref<const std::string&>().empty()) {
        return refuse("\"" + key + "\" must be a file name", id);
      }
      const auto& path = value.get_ref<const std::string&>();
      if (path.find('\0') != std::string::npos) return refuse("\"" + key + "\" holds a NUL byte", id);
      out.request.path = path;
    }
  }
  if (out.request.stream && !out.request.path.empty()) {
    return refuse("'start' takes a trajectory or \"stream\": true, not both", id);
  }
  if (command->goal_required && out.request.goal_rad.empty()) {
    return refuse("'" + name + "' needs \"q_rad\": one angle per joint [rad]", id);
  }
  out.ok = true;
  return out;
}

std::string request_line(const Request& request) {
  const Command& command = command_of(request.kind);
  nlohmann::json body{{"cmd", command.name}};
  if (request.kind == Request::Kind::Tail) {
    body["rate_hz"] = request.rate_hz;
  } else if (takes(command, "q_rad") || takes(command, "duration_s")) {
    if (takes(command, "q_rad")) body["q_rad"] = request.goal_rad;
    if (request.duration_s > 0.0) body["duration_s"] = request.duration_s;
  } else if (!command.arguments[0].empty() && !request.path.empty()) {
    body[std::string(command.arguments[0])] = request.path;
  }
  if (request.kind == Request::Kind::Start && request.stream) body["stream"] = true;
  if (request.kind == Request::Kind::Start && request.payload_kg) body["payload_kg"] = *request.payload_kg;
  if (!request.id.is_null()) body["id"] = request.id;
  return body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

std::string error_line(std::string_view message, const nlohmann::json& id, std::string_view reason) {
  nlohmann::json body{{"ok", false}, {"error", message}};
  if (!reason.empty()) body["reason"] = reason;
  if (!id.is_null()) body["id"] = id;
  return body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

std::string reply_line(nlohmann::json body, const nlohmann::json& id) {
  body["ok"] = true;
  if (!id.is_null()) body["id"] = id;
  return body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

}  // namespace qarm::daemon::protocol
