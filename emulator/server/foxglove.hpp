// SPDX-License-Identifier: MIT
// The Foxglove WebSocket protocol (subprotocol foxglove.websocket.v1; the specification is
// spec.md in foxglove/ws-protocol), sans-I/O: the messages `hil run --live` sends and the client
// messages it reads. Written here from the specification; the server is live_server.hpp.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace hil::emulator::foxglove {

inline constexpr std::string_view kSubprotocol = "foxglove.websocket.v1";

/// Binary opcodes, server to client (spec "Binary messages"; integers little-endian).
inline constexpr std::uint8_t kMessageData = 0x01;
inline constexpr std::uint8_t kTime = 0x02;

/// Status levels (spec "Status").
enum class Level : int { kInfo = 0, kWarning = 1, kError = 2 };

struct Channel {
  std::uint32_t id = 0;
  std::string topic, encoding, schema_name, schema, schema_encoding;
};

/// {"op":"serverInfo",...}: `capabilities` such as "time"; `metadata` string pairs.
std::string server_info(std::string_view name, std::span<const std::string_view> capabilities,
                        std::span<const std::pair<std::string, std::string>> metadata,
                        std::string_view session_id);
/// {"op":"advertise","channels":[...]}.
std::string advertise(std::span<const Channel> channels);
/// {"op":"status","level":L,"message":M}.
std::string status(Level level, std::string_view message);

/// The binary Message Data header (opcode, subscription id, timestamp), `payload` appended.
void message_data(std::vector<std::uint8_t>& out, std::uint32_t subscription,
                  std::uint64_t timestamp_ns, std::string_view payload);
/// The binary Time message.
void time(std::vector<std::uint8_t>& out, std::uint64_t timestamp_ns);

/// A client's text message, decoded.
struct Subscription {
  std::uint32_t id = 0, channel = 0;
};
struct Subscribe {
  std::vector<Subscription> subscriptions;
};
struct Unsubscribe {
  std::vector<std::uint32_t> ids;
};
/// A well-formed message of an operation this server does not offer (it names it).
struct Unsupported {
  std::string op;
};
/// Not a message of the protocol: why, for a status reply.
struct Malformed {
  std::string why;
};
using ClientMessage = std::variant<Subscribe, Unsubscribe, Unsupported, Malformed>;

/// Decodes one text message from a client. Never throws; anything that is not a JSON object with
/// a string "op" and that op's fields of the right types is Malformed, naming what is wrong.
ClientMessage parse_client(std::string_view text);

}  // namespace hil::emulator::foxglove
