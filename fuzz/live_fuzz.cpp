// SPDX-License-Identifier: MIT
// libFuzzer target: any bytes as a text message from a live viewer (emulator/server/foxglove.hpp
// parse_client, which `hil run --live` reads every client message with): never throws or
// crashes; a message it calls Malformed says why; a Subscribe or Unsubscribe re-encoded as JSON
// reads back the same.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "emulator/server/foxglove.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace fg = hil::emulator::foxglove;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const fg::ClientMessage m = fg::parse_client(text);
  if (const auto* bad = std::get_if<fg::Malformed>(&m); bad != nullptr && bad->why.empty())
    std::abort();
  if (const auto* s = std::get_if<fg::Subscribe>(&m)) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& x : s->subscriptions) list.push_back({{"id", x.id}, {"channelId", x.channel}});
    const auto again =
        fg::parse_client(nlohmann::json{{"op", "subscribe"}, {"subscriptions", list}}.dump());
    const auto* t = std::get_if<fg::Subscribe>(&again);
    if (t == nullptr || t->subscriptions.size() != s->subscriptions.size()) std::abort();
    for (std::size_t i = 0; i < s->subscriptions.size(); ++i)
      if (t->subscriptions[i].id != s->subscriptions[i].id ||
          t->subscriptions[i].channel != s->subscriptions[i].channel)
        std::abort();
  }
  if (const auto* u = std::get_if<fg::Unsubscribe>(&m)) {
    const auto again =
        fg::parse_client(nlohmann::json{{"op", "unsubscribe"}, {"subscriptionIds", u->ids}}.dump());
    const auto* v = std::get_if<fg::Unsubscribe>(&again);
    if (v == nullptr || v->ids != u->ids) std::abort();
  }
  return 0;
}
