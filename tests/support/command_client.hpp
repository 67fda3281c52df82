#pragma once
// Talking to qarmd's command socket in tests, through the product's own client
// (qarm/daemon/protocol/command_client.hpp): one-line requests, and waiting for a status.

#include <chrono>
#include <functional>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "qarm/daemon/protocol/command_client.hpp"
#include "wait_until.hpp"

namespace qarm::test {

/// How long a test's client waits for one reply [s].
inline constexpr double kReplyTimeoutS = 5.0;

/// One request on a connection of its own; the reply, or null when there was none.
inline nlohmann::json request(const std::string& socket, const nlohmann::json& body) {
  daemon::protocol::CommandClient client(socket, kReplyTimeoutS);
  if (!client.connected()) return nullptr;
  return client.request(body);
}

/// Polls `status` until `done` accepts it; the status accepted. A status never accepted within
/// `timeout_s` fails the test, with the last status seen (which is returned).
inline nlohmann::json wait_for_status(const std::string& socket, const std::function<bool(const nlohmann::json&)>& done,
                                      double timeout_s = kEventTimeoutS) {
  nlohmann::json last;
  const bool accepted = wait_until(
      [&] {
        const nlohmann::json reply = request(socket, {{"cmd", "status"}});
        if (!reply.is_object() || !reply.value("ok", false)) return false;
        last = reply["status"];
        return done(last);
      },
      timeout_s, std::chrono::milliseconds(5));
  if (!accepted) ADD_FAILURE() << "no status on " << socket << " met the wait's condition; the last: " << last.dump();
  return last;
}

}  // namespace qarm::test
