// SPDX-License-Identifier: MIT
// The Engine: a World plus what a run records (bus.pcapng, events.jsonl, trace.csv, faults.jsonl,
// loop pacing),
// answering bridge frames. One class behind both front doors: `hil serve` (frames from sockets)
// and the in-process engine (frames from a function call inside the controller's process), so
// the two give identical run directories for the same virtual-time scenario.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "emulator/mcap_log.hpp"
#include "emulator/record_file.hpp"
#include "emulator/world.hpp"
#include "protocol/emulator_wire.hpp"

namespace hil::emulator {

class Recorder;

/// Virtual CLOCK_MONOTONIC at engine time 0 (as if the machine had booted 100 s earlier).
inline constexpr std::uint64_t kVirtualMonotonicBaseNs = 100'000'000'000ull;

/// Client-provided text made safe for a log line: control characters escaped, at most `most`
/// bytes (then "… (N bytes)").
std::string printable(std::string_view text, std::size_t most = 200);

struct EngineOptions {
  bool bus_timing = true;
  std::optional<std::filesystem::path> pcap_path, events_path, trace_path, faults_path;
  /// run.mcap (written when the scenario's [trace] mcap is true, the default).
  std::optional<std::filesystem::path> mcap_path;
  /// A faults.jsonl to replay instead of the faults' random streams (docs/faults.md "Replay").
  std::optional<std::filesystem::path> replay_faults;
  /// Every run file in `dir`: bus.pcapng, events.jsonl, trace.csv, faults.jsonl, run.mcap; and the
  /// log to replay if `hil run --replay-faults` put one there (faults.replay.jsonl).
  void write_into(const std::filesystem::path& dir) {
    pcap_path = dir / "bus.pcapng";
    events_path = dir / "events.jsonl";
    trace_path = dir / "trace.csv";
    faults_path = dir / "faults.jsonl";
    mcap_path = dir / "run.mcap";
    std::error_code ec;
    if (std::filesystem::exists(dir / "faults.replay.jsonl", ec))
      replay_faults = dir / "faults.replay.jsonl";
  }
  /// The live view (`hil run --live`): run.mcap's topics and messages as they are written, and
  /// the run's clock. Needs a trace (trace_path); owned by the caller, outlives the engine.
  TopicFeed* live = nullptr;
  /// Called for every device/plant event as it happens (the server logs them).
  std::function<void(const Event&)> on_event;
  /// Virtual time: tell clients the run's duration, so their bridge stops them there (`hil run`).
  /// A plain `hil serve` has no end: its clients are never stopped by the clock.
  bool stop_at_duration = true;
  /// Virtual time: the clients' bridges run it at most `pace` × real time (TimeConfig::pace; 0:
  /// as fast as it goes).
  double pace = 0.0;
  /// Wall time: when engine time 0 was (default: when the engine is made).
  std::optional<std::chrono::steady_clock::time_point> start;
};

/// A virtual-time request that moves the World further ahead than this is served in slices
/// (Engine::long_advance): the server keeps answering signals and other clients meanwhile.
inline constexpr SimTime kSliceAhead{std::chrono::milliseconds(50)};

/// The controller's loop as the engine sees it: the request it repeats most often (its first
/// read of each control step, typically) and the intervals between repeats.
class PacingStats {
 public:
  /// At most this many kinds of request are told apart; the rest share one "other requests" series.
  static constexpr std::size_t kMaxSeries = 256;
  /// A request of kind `key` at engine time `t`; `describe` names the kind (called once per key).
  void note(std::uint64_t key, SimTime t, const std::function<std::string()>& describe);
  /// {loop_request, loops, period_ms{min,p50,p90,p99,max,mean}, late, late_rule}; {} if fewer than
  /// 3 repeats.
  [[nodiscard]] nlohmann::json summary() const;
  struct Series {
    std::string what;
    std::vector<std::int64_t> times;
  };
  /// The loop's request and its times (the series repeated most); nullptr if none yet.
  [[nodiscard]] const Series* loop() const;
  /// A period longer than this many times the median is late (summary()'s late_rule).
  static constexpr double kLateFactor = 1.5;

 private:
  std::map<std::uint64_t, Series> series_;
};

class Engine final {
 public:
  /// Builds the World. Throws ScenarioError (bad scenario) or std::runtime_error (files).
  Engine(const Scenario& scenario, EngineOptions options);
  ~Engine();
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  [[nodiscard]] World& world() { return *world_; }
  [[nodiscard]] bool virtual_time() const { return virtual_; }
  [[nodiscard]] SimTime duration() const { return duration_; }
  /// Engine time by the wall clock: CLOCK_MONOTONIC since the engine was made.
  [[nodiscard]] SimTime wall_now() const;
  [[nodiscard]] protocol::wire::HelloReply hello() const;

  /// Serves one request from connection `client`. In wall mode at `wall_now()`; in virtual time
  /// at the request's own time_ns (never backwards). std::nullopt: close that connection.
  std::optional<protocol::wire::Frame> handle(protocol::wire::Frame&& request,
                                              std::uint64_t client);
  /// The connection `client` closed: it no longer owns the virtual clock, its acquisitions stop.
  void disconnected(std::uint64_t client);
  /// Virtual time: the engine time `request` from `client` needs the World at, if that is more
  /// than kSliceAhead ahead (and the request would be accepted): advance there with
  /// advance_for() first, then handle() it. std::nullopt: handle() it at once.
  [[nodiscard]] std::optional<SimTime> long_advance(const protocol::wire::Frame& request,
                                                    std::uint64_t client) const;
  /// Advances the World toward `target` for at most about `budget` of wall time; true once there.
  bool advance_for(SimTime target, std::chrono::nanoseconds budget);
  /// The clock owner made no request for `idle` of wall time: it loses the clock (an event of
  /// source "engine"). True if it did. 0: never.
  bool expire_owner(std::chrono::milliseconds idle);
  /// Wall mode: advance the World to the wall clock (the server's periodic tick).
  void tick();

  /// Recorder summary (assertions, metrics, events) plus loop pacing, merged into `extra`.
  [[nodiscard]] nlohmann::json summary(const nlohmann::json& extra) const;
  [[nodiscard]] Recorder* recorder() { return recorder_.get(); }
  /// Ends the files that need an ending (run.mcap: the loop's periods, its summary and footer):
  /// the run is over.
  void finish_files();
  /// Flushes every file (trace, pcap, events are written as they happen; the trace is buffered).
  void flush();
  /// Every run file's state: {"trace.csv": {"records", "complete_until_s", "error"?}, …}.
  [[nodiscard]] nlohmann::json files() const;
  /// The first write error of any run file ("" if none).
  [[nodiscard]] std::string write_error() const;

 private:
  SimTime request_time(std::uint64_t time_ns) const;
  /// The loop faults at this bridge call (World::bridge_call), a wake latency already waited out.
  CallDelay loop_faults(bool after_wait);
  /// A client_start / client_exit (`end`) note's detail ({"pid", "program", and for the end
  /// "exit_code" | "signal"}) for people, an end recorded; nullopt if it is not one.
  std::optional<std::string> describe_client(const std::string& detail, bool end);
  /// Why a timed request from `client` is refused (another owner, too far ahead), if it is.
  [[nodiscard]] std::optional<protocol::wire::ErrorReply> check_timed(std::uint64_t time_ns,
                                                                      std::uint64_t client) const;
  void record_transfer(std::uint8_t bus, std::span<const protocol::I2cMessage> messages,
                       const TransferResult& result);
  /// A failed transfer or DAQ request as an event, at most 10 per (source, address or code) and
  /// then one per second of engine time (each one says how many there were).
  void note_failure(const std::string& source, std::string_view kind, std::uint64_t key,
                    std::string detail);
  void write_event(const Event& e);
  void write_fault(const FaultRecord& r);

  Scenario scenario_;
  EngineOptions options_;
  std::unique_ptr<World> world_;
  std::unique_ptr<Recorder> recorder_;
  std::unique_ptr<McapLog> mcap_;  // after the recorder, which feeds it rows
  bool virtual_ = false;
  SimTime duration_{0};
  std::chrono::steady_clock::time_point start_;
  std::uint64_t epoch_ns_ = 0;  ///< CLOCK_REALTIME at engine time 0 (pcap timestamps)
  std::optional<RecordFile> pcap_, events_, faults_;
  std::vector<std::uint8_t> record_;
  struct FailureCount {
    std::uint64_t count = 0;
    SimTime last_event{-1};
  };
  std::map<std::pair<std::string, std::uint64_t>, FailureCount> failures_;
  std::map<std::string, std::uint64_t> failure_totals_;  ///< "i2c-1 0x50 address NACK" → count
  /// What the clients' bridges told: notes by kind, the first refusal, how each program `hil exec`
  /// ran ended (the first kMaxClientExits).
  std::map<std::string, std::uint64_t> note_totals_;
  std::string first_refusal_;
  nlohmann::json client_exits_ = nlohmann::json::array();
  static constexpr std::size_t kMaxClientExits = 256;
  std::optional<std::uint64_t> clock_owner_;
  std::chrono::steady_clock::time_point owner_seen_{};
  SimTime max_jump_{0};  // 0: none
  std::uint64_t i2c_requests_ = 0, daq_requests_ = 0;
  PacingStats pacing_;
};

}  // namespace hil::emulator
