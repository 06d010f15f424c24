// SPDX-License-Identifier: MIT
// The run verdict (docs/verdict.md): one function from what happened (the controller's end, the
// engine's assertions and files, what the bridge refused) to PASS / FAIL / INVALID / ERROR /
// INTERRUPTED with its cause. `hil run`, `hil serve --run-dir` and the guardian of a killed
// `hil run` all decide here.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "emulator/scenario.hpp"

namespace hil::app {

/// Exit codes of `hil run` (and of campaigns): stable, documented in docs/verdict.md.
enum ExitCode : int {
  kExitPass = 0,
  kExitFail = 1,     ///< the controller or an assertion failed
  kExitInvalid = 2,  ///< the run cannot be evaluated as asked (scenario, command, refused call)
  kExitError = 3,    ///< infrastructure: the engine or the run files failed
  kExitInterrupted = 130,
};

/// How the controller process ended, as `hil run` saw it.
struct ControllerEnd {
  bool started = true;       ///< false: there was no controller (hil serve)
  bool status_known = true;  ///< false: hil run was killed and its guardian could not wait for it
  bool exited = false;
  int exit_code = -1;  ///< if exited
  int signal = 0;      ///< if killed by a signal
  /// Signals sent to end the run, in order (SIGINT at the end, SIGTERM, SIGKILL), by `hil run`
  /// (wall time) or by the bridge (virtual time); empty if nobody stopped it.
  std::vector<int> stop_signals;
  bool watchdog = false;       ///< stopped by hil run's wall-clock watchdog (virtual time)
  bool runner_killed = false;  ///< hil run itself was killed; its guardian stopped the controller
};

struct Inputs {
  const emulator::Scenario* scenario = nullptr;
  bool replay_faults = false;  ///< the run replays a faults.jsonl (hil run --replay-faults)
  ControllerEnd controller;
  /// The engine's summary (assertions, passed, engine_time_s, write_error); null if the engine
  /// wrote none.
  nlohmann::json engine;
  bool engine_started = true;  ///< false: the controller never made a bridge call
  double end_s = -1;         ///< engine time reached (from the summary, else the files); -1 unknown
  nlohmann::json bridge;     ///< the bridge's report (refused, notes); null if none
  bool interrupted = false;  ///< Ctrl-C / SIGTERM to hil
  std::vector<std::string> file_problems;  ///< run files cut short or not written
  bool no_client = false;                  ///< hil serve --run-dir: nobody connected
  /// The engine wrote no results and the disk holding the run directory is (nearly) full: the
  /// bytes left; -1 if not known / not full.
  long long disk_free = -1;
};

struct Verdict {
  std::string result;  ///< PASS, FAIL, INVALID, ERROR, INTERRUPTED
  int exit_code = kExitPass;
  std::string how;  ///< the headline cause's tag (see docs/verdict.md), "" for PASS
  std::string why;  ///< one sentence for people
  nlohmann::json causes = nlohmann::json::array();  ///< every cause found: {class, how, why}
  [[nodiscard]] nlohmann::json to_json() const;
};

Verdict decide(const Inputs& in);

/// "SIGSEGV" for 11.
std::string signal_name(int sig);

}  // namespace hil::app
