// SPDX-License-Identifier: MIT
// The one place that joins a bridge front end to an emulator engine in the same process
// (docs/architecture.md "dependency rule"): a Transport whose call() is a function call into
// emulator::Engine. Used when HIL_SCENARIO is set and HIL_CONNECT is not (`hil run`).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "bridge/transport.hpp"
#include "protocol/emulator_wire.hpp"

namespace hil::emulator {
class Engine;
}

namespace hil::bridge {

struct InProcessConfig {
  /// HIL_SCENARIO: the scenario file (under `hil run`: the run directory's resolved scenario.toml,
  /// overrides applied)
  std::string scenario;
  std::string run_dir;  ///< HIL_RUN_DIR: where trace.csv, bus.pcapng, events.jsonl go ("" = none)
  /// HIL_TIME: the time mode the bridge serves ("" = none said). The scenario is the one source of
  /// the time mode; a bridge that assumes another is refused, never silently reconciled.
  std::string time;
  /// HIL_SCENARIO_FINGERPRINT: the scenario file's text as hil run recorded it
  /// (emulator::scenario_fingerprint); a file that changed since is refused. "" = not checked.
  std::string fingerprint;
  /// HIL_START_NS: CLOCK_MONOTONIC (ns) when the run started; wall time counts from there, not
  /// from this engine's creation at the controller's first bridge call. < 0: now.
  std::int64_t start_ns = -1;
  /// HIL_PACE: virtual time at most this × real time (hil run --pace); 0: unpaced.
  double pace = 0.0;
};

class InProcessEngine final : public Transport {
 public:
  /// Loads the scenario and builds the engine; throws with a message naming the file on error.
  explicit InProcessEngine(const InProcessConfig& config);
  ~InProcessEngine() override;

  [[nodiscard]] const protocol::wire::HelloReply& hello() const { return hello_; }
  int call(protocol::wire::Frame& request, protocol::wire::Frame& reply,
           std::chrono::milliseconds timeout, std::string& error) override;
  /// Ends the run at engine time `end_ns` (virtual time; wall mode: now): advances the World,
  /// writes engine.json (summary of assertions, metrics, events, pacing) and flushes every file.
  /// Idempotent.
  void finish(std::optional<std::int64_t> end_ns);
  /// Flushes the files without ending the run (a fatal signal is on its way).
  void flush();
  [[nodiscard]] std::string describe() const;

 private:
  InProcessConfig config_;
  std::unique_ptr<emulator::Engine> engine_;
  protocol::wire::HelloReply hello_;
  bool finished_ = false;
  std::uint64_t calls_ = 0;
  std::int64_t last_flush_ns_ = 0;
};

}  // namespace hil::bridge
