// SPDX-License-Identifier: MIT
// run.mcap: a run for Foxglove, Lichtblick and PlotJuggler (protocol/mcap.hpp; JSON messages
// with JSON Schema). Topics, one message per trace row on each signal topic: /plant/state (x),
// /plant/input (u: the actuator commands the plant gets), /plant/output (y: what the sensors
// measure), /device/<name> (a device's output ports); /bus (each I2C message as it went on the
// wire, decoded by register), /events, /faults. Log time = the run's clock: epoch_ns + engine
// time, the pcapng's timestamps (virtual time: the scenario's fixed epoch, so two runs write the
// same bytes). docs/see-a-run.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "emulator/bus_decode.hpp"
#include "emulator/record_file.hpp"
#include "protocol/i2c_message.hpp"
#include "protocol/mcap.hpp"

namespace hil::emulator {

class World;
struct Event;

/// Where the run's topics also go as they are written: the live view (server/live_server.hpp).
/// Called on the engine's thread, in order: every channel, then messages and times.
class TopicFeed {
 public:
  virtual ~TopicFeed() = default;
  /// A topic: its id (as run.mcap's), name, schema name and JSON Schema; JSON messages.
  virtual void channel(std::uint16_t id, std::string_view topic, std::string_view schema_name,
                       std::string_view schema) = 0;
  /// One message on topic `id` at log time `log_ns` (the run's clock, as run.mcap's).
  virtual void message(std::uint16_t id, std::uint64_t log_ns, std::string_view payload) = 0;
  /// The run's clock reached log time `log_ns` (a trace row was recorded there).
  virtual void time(std::uint64_t log_ns) = 0;
  /// The run is over: no more messages.
  virtual void finished() = 0;
};

class McapLog {
 public:
  /// Creates `path` (none: no file, the topics go only to `feed`) and declares every topic of
  /// `world`'s signals (`columns`, the trace's), to the file and to `feed` (if any) alike.
  McapLog(const std::optional<std::filesystem::path>& path, const World& world,
          const std::vector<std::string>& columns, std::uint64_t epoch_ns,
          TopicFeed* feed = nullptr);
  ~McapLog();  ///< finishes the file (summary, footer)
  /// Declares to `feed` the topics (and their ids) a McapLog of `world` with these columns will
  /// have, before there is one: a live view shows them while the run is being set up.
  static void declare(const World& world, const std::vector<std::string>& columns, TopicFeed& feed);
  McapLog(const McapLog&) = delete;
  McapLog& operator=(const McapLog&) = delete;

  /// One trace row (the values in `columns` order, and as trace.csv writes them) at engine
  /// time `t_ns`.
  void row(std::int64_t t_ns, std::span<const double> values,
           std::span<const std::string_view> text);
  /// One I2C message as it went on the wire (`data_bytes` of its data), with the failure comment.
  void bus_message(std::int64_t t_ns, std::uint8_t bus, const protocol::I2cMessage& m,
                   std::size_t data_bytes, std::string_view comment);
  /// An event or an applied fault: its JSON line as events.jsonl / faults.jsonl has it.
  void event(std::int64_t t_ns, std::string_view json);
  void fault(std::int64_t t_ns, std::string_view json);
  void flush() {
    if (file_) file_->flush();
  }
  /// The controller's loop at the end of the run (PacingStats): one /loop message per period,
  /// at the engine time the period starts; late when longer than `late_factor` × the median.
  void loop(std::string_view request, const std::vector<std::int64_t>& times_ns,
            double late_factor);
  /// Writes the summary and the footer and flushes; later rows and messages are not recorded.
  void finish();
  /// run.mcap (nullptr: the topics go only to the feed).
  [[nodiscard]] const RecordFile* file() const { return file_ ? &*file_ : nullptr; }
  [[nodiscard]] std::uint64_t messages() const { return messages_; }

 private:
  struct Group {
    std::uint16_t channel = 0;
    std::vector<std::pair<std::size_t, std::string>> columns;  // index in the row, "\"key\":"
  };
  /// Declares a topic with a JSON Schema (to the file and the feed); its channel id.
  std::uint16_t add_topic(const std::string& topic, const std::string& schema_name,
                          const std::string& schema);
  /// One message at engine time `t_ns`, to the file and the feed.
  void send(std::uint16_t channel, std::int64_t t_ns, std::string_view payload);

  std::optional<RecordFile> file_;
  TopicFeed* feed_ = nullptr;
  std::uint16_t next_channel_ = 0;  ///< without a file: the ids the topics get
  std::uint64_t messages_ = 0;
  double last_s_ = -1.0;
  std::unique_ptr<protocol::mcap::Writer> writer_;
  std::uint64_t epoch_ns_;
  std::vector<Group> groups_;
  std::uint16_t bus_channel_ = 0, events_channel_ = 0, faults_channel_ = 0, loop_channel_ = 0;
  std::optional<BusDecoder> decoder_;
  std::string message_, time_;
  bool finished_ = false;
};

}  // namespace hil::emulator
