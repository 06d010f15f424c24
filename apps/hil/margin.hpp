// SPDX-License-Identifier: MIT
// `hil margin delay`: the measured delay margin of the unchanged controller (docs/faults.md
// "Delay margin"): bisection on a constant transport delay injected on a plant input or output,
// each probe a `hil run` in virtual time, each judged stable or unstable from its run files.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace hil::app {

struct MarginOptions {
  std::filesystem::path scenario;
  std::string at = "actuator";  ///< "actuator" (a plant input) or "sensor" (a plant output)
  std::string signal;           ///< the plant signal; "" = the only one wired on that side
  std::string judge;            ///< the trace column judged for growth; "" = the delayed signal
  double max_ms = 1000.0;       ///< the largest delay tried
  double resolution_ms = 0.1;   ///< bisection stops when the bracket is this narrow
  std::filesystem::path out;    ///< where the probes' run directories go
  bool json = false;            ///< print the result as JSON
  std::vector<std::string> command;
  std::vector<std::string> sets;  ///< --set KEY=VALUE, applied to the scenario and every probe
  std::filesystem::path self;     ///< this hil binary (each probe is `hil run`)
};

/// How a probe's run directory reads: unstable if the plant emitted a constraint event (fell,
/// lost, end_stop), the judged signal is not finite, its peak-to-peak grew by more than 5 % from
/// the third to the fourth quarter of the run, or it keeps an oscillation of at least half its
/// range over the run (held only by saturation). Oscillations below 1 % of the signal's largest
/// value (quantisation) and small bounded limit cycles are not instability.
struct Stability {
  bool stable = true;
  std::string why;
  double oscillation_hz = 0.0;  ///< of the judged signal over the run's second half (0: none)
};
/// Reads `dir`'s events.jsonl and trace.csv. Throws std::runtime_error if they are missing or the
/// column is not in the trace.
Stability judge_run(const std::filesystem::path& dir, const std::string& column);

/// Returns the exit status: 0 a margin was found (or none up to max_ms), 1 unstable without any
/// added delay, 2 invalid input, 3 a probe could not be run or judged, 130 interrupted.
int margin_delay(const MarginOptions& options);

}  // namespace hil::app
