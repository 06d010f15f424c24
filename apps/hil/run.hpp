// SPDX-License-Identifier: MIT
// `hil run`: engine (in-process by default, or `hil serve`'s) + controller + run directory +
// verdict (docs/verdict.md).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace hil::emulator {
struct Scenario;
}

namespace hil::app {

struct RunOptions {
  std::filesystem::path scenario;
  std::vector<std::string> command;  ///< overrides the scenario's [run] command
  std::filesystem::path out;         ///< run directory; default runs/<scenario>-<time>[-N]
  bool force = false;                ///< --out into a non-empty directory replaces its run files
  std::filesystem::path preload;     ///< libhil_preload.so
  std::filesystem::path bin_dir;     ///< where `hil` and the reference controllers live
  std::string bus_timing = "scenario";
  std::string time = "scenario";         ///< "wall", "virtual" or the scenario's [time] mode
  std::string engine = "in-process";     ///< "in-process" (World inside the controller) or "served"
};

/// Returns the process exit status (verdict.hpp ExitCode): 0 PASS, 1 FAIL, 2 INVALID (scenario,
/// command, unreachable binary, refused call), 3 ERROR (engine, files), 130 INTERRUPTED.
int run(const RunOptions& options);

/// Provenance of a run: version, commit, scenario files and hashes, controller path and hash,
/// seeds, command-line overrides, host.
nlohmann::json provenance(const emulator::Scenario& scenario, const std::string& resolved_toml,
                          const std::vector<std::string>& command, const nlohmann::json& overrides);

/// Wall-clock timer quality of this machine right now: `samples` absolute sleeps of `period_us`
/// on CLOCK_MONOTONIC and how late each woke (a short cyclictest-like probe).
struct TimerProbe {
  int samples = 0;
  double period_us = 0;
  double min_us = 0, p50_us = 0, p99_us = 0, max_us = 0;
};
TimerProbe probe_timer(int samples, int period_us);

}  // namespace hil::app
