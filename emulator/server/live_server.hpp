// SPDX-License-Identifier: MIT
// The live view: a Foxglove WebSocket server (foxglove.websocket.v1, foxglove.hpp) that shows
// a run while it goes, in Foxglove or Lichtblick. It serves run.mcap's topics with the same
// payloads and log times (McapLog's TopicFeed), and the `time` capability: the run's clock,
// virtual time in virtual runs. It runs on its own thread; the engine's calls only queue, so a
// slow or stuck viewer never slows the run: what does not fit its queue is dropped and the
// viewer is told how much (docs/see-a-run.md "Live view").
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "emulator/mcap_log.hpp"

namespace hil::emulator {

struct LiveOptions {
  /// "[HOST:]PORT" (HOST default 127.0.0.1: loopback unless asked; PORT 0 picks a free one).
  std::string listen;
  std::string name;                         ///< the server's name in Foxglove (the scenario)
  std::size_t max_viewers = 16;             ///< more get HTTP 503
  std::size_t max_queued_bytes = 16 << 20;  ///< per viewer; beyond it messages are dropped
  /// What the run made is sent every this much wall time (with a Time message: the run's clock
  /// then), and at the end. Fewer, larger sends cost the engine's machine less.
  std::chrono::milliseconds update_interval{100};
};

/// What the live view did (for summary.json).
struct LiveStats {
  std::uint64_t viewers = 0;        ///< WebSocket connections accepted
  std::uint64_t subscriptions = 0;  ///< subscribe requests granted
  /// Message data handed to viewers' connections (what was dropped at the end not counted).
  std::uint64_t messages_sent = 0;
  std::uint64_t messages_dropped = 0;
  std::uint64_t refused = 0;  ///< connections refused (not WebSocket, no subprotocol, too many)
};

class LiveServer final : public TopicFeed {
 public:
  /// Binds and starts serving on its own thread. Throws std::invalid_argument for a malformed
  /// listen string and std::runtime_error naming the address when it cannot listen.
  explicit LiveServer(LiveOptions options);
  ~LiveServer() override;  ///< closes every connection, stops the thread
  LiveServer(const LiveServer&) = delete;
  LiveServer& operator=(const LiveServer&) = delete;

  /// The address it listens on ("127.0.0.1:8765"; the port chosen if 0 was asked).
  [[nodiscard]] std::string endpoint() const;
  /// Waits until a viewer has subscribed to a channel, at most `timeout`, or until `stop()`
  /// returns true (checked every 50 ms). True if one has; then its further subscriptions are
  /// waited for too, until none has come for 200 ms (at most 2 s).
  bool wait_for_viewer(std::chrono::milliseconds timeout, const std::function<bool()>& stop);
  /// Ends the view: every viewer gets up to `wait` to take what is queued for it; what it has not
  /// taken then is dropped (counted, and a status says how much), then it gets `why` (a status)
  /// and a normal close, which it has kCloseWait to answer. Later feed calls are dropped.
  void close(std::string_view why, std::chrono::milliseconds wait);
  static constexpr std::chrono::milliseconds kCloseWait{500};
  [[nodiscard]] LiveStats stats() const;
  /// summary.json's "live": {endpoint, viewers, subscriptions, messages_sent, messages_dropped,
  /// refused}.
  [[nodiscard]] nlohmann::json summary() const;

  // TopicFeed (the engine's thread)
  void channel(std::uint16_t id, std::string_view topic, std::string_view schema_name,
               std::string_view schema) override;
  void message(std::uint16_t id, std::uint64_t log_ns, std::string_view payload) override;
  void time(std::uint64_t log_ns) override;
  void finished() override;

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

}  // namespace hil::emulator
