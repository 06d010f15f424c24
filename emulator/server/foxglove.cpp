// SPDX-License-Identifier: MIT
#include "emulator/server/foxglove.hpp"

#include <limits>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace hil::emulator::foxglove {

namespace {

void put_le(std::vector<std::uint8_t>& out, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}

/// `v` as a uint32 id: a JSON integer 0 ≤ v ≤ 2³²−1 (a number such as 1.0 counts; 1.5 does not).
bool as_id(const nlohmann::json& v, std::uint32_t& out) {
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    if (u > std::numeric_limits<std::uint32_t>::max()) return false;
    out = static_cast<std::uint32_t>(u);
    return true;
  }
  if (v.is_number_integer()) return false;  // negative
  if (v.is_number_float()) {
    const double d = v.get<double>();
    if (!(d >= 0 && d <= 4294967295.0) || d != static_cast<double>(static_cast<std::uint64_t>(d)))
      return false;
    out = static_cast<std::uint32_t>(d);
    return true;
  }
  return false;
}

}  // namespace

std::string server_info(std::string_view name, std::span<const std::string_view> capabilities,
                        std::span<const std::pair<std::string, std::string>> metadata,
                        std::string_view session_id) {
  nlohmann::json caps = nlohmann::json::array();
  for (const auto c : capabilities) caps.push_back(std::string(c));
  nlohmann::json meta = nlohmann::json::object();
  for (const auto& [k, v] : metadata) meta[k] = v;
  return nlohmann::json{{"op", "serverInfo"},
                        {"name", std::string(name)},
                        {"capabilities", caps},
                        {"metadata", meta},
                        {"sessionId", std::string(session_id)}}
      .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string advertise(std::span<const Channel> channels) {
  nlohmann::json list = nlohmann::json::array();
  for (const Channel& c : channels) {
    nlohmann::json j{{"id", c.id},
                     {"topic", c.topic},
                     {"encoding", c.encoding},
                     {"schemaName", c.schema_name},
                     {"schema", c.schema}};
    if (!c.schema_encoding.empty()) j["schemaEncoding"] = c.schema_encoding;
    list.push_back(std::move(j));
  }
  return nlohmann::json{{"op", "advertise"}, {"channels", list}}.dump(
      -1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string status(Level level, std::string_view message) {
  return nlohmann::json{
      {"op", "status"}, {"level", static_cast<int>(level)}, {"message", std::string(message)}}
      .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

void message_data(std::vector<std::uint8_t>& out, std::uint32_t subscription,
                  std::uint64_t timestamp_ns, std::string_view payload) {
  out.reserve(out.size() + 13 + payload.size());
  out.push_back(kMessageData);
  put_le(out, subscription, 4);
  put_le(out, timestamp_ns, 8);
  out.insert(out.end(), payload.begin(), payload.end());
}

void time(std::vector<std::uint8_t>& out, std::uint64_t timestamp_ns) {
  out.push_back(kTime);
  put_le(out, timestamp_ns, 8);
}

ClientMessage parse_client(std::string_view text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded()) return Malformed{"not JSON"};
  if (!j.is_object()) return Malformed{"not a JSON object"};
  const auto op_it = j.find("op");
  if (op_it == j.end() || !op_it->is_string()) return Malformed{"no string field \"op\""};
  const std::string op = op_it->get<std::string>();
  if (op == "subscribe") {
    const auto subs = j.find("subscriptions");
    if (subs == j.end() || !subs->is_array())
      return Malformed{"subscribe: \"subscriptions\" must be an array"};
    Subscribe s;
    for (std::size_t i = 0; i < subs->size(); ++i) {
      const nlohmann::json& e = (*subs)[i];
      Subscription one;
      if (!e.is_object() || !e.contains("id") || !e.contains("channelId") ||
          !as_id(e.at("id"), one.id) || !as_id(e.at("channelId"), one.channel))
        return Malformed{fmt::format(
            "subscribe: subscriptions[{}] must be {{\"id\": uint32, \"channelId\": uint32}}", i)};
      s.subscriptions.push_back(one);
    }
    return s;
  }
  if (op == "unsubscribe") {
    const auto ids = j.find("subscriptionIds");
    if (ids == j.end() || !ids->is_array())
      return Malformed{"unsubscribe: \"subscriptionIds\" must be an array"};
    Unsubscribe u;
    for (std::size_t i = 0; i < ids->size(); ++i) {
      std::uint32_t id = 0;
      if (!as_id((*ids)[i], id))
        return Malformed{fmt::format("unsubscribe: subscriptionIds[{}] must be a uint32", i)};
      u.ids.push_back(id);
    }
    return u;
  }
  return Unsupported{op};
}

}  // namespace hil::emulator::foxglove
