// SPDX-License-Identifier: MIT
// `hil run`: engine (in-process by default, or `hil serve`'s) + controller + run directory +
// verdict (docs/verdict.md).
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "emulator/scenario.hpp"
#include "emulator/server/live_server.hpp"

namespace hil::app {

class RunDir;

struct RunOptions {
  std::filesystem::path scenario;
  std::vector<std::string> command;  ///< overrides the scenario's [run] command
  std::filesystem::path out;         ///< run directory; default runs/<scenario>-<time>[-N]
  bool force = false;                ///< --out into a non-empty directory replaces its run files
  std::filesystem::path preload;     ///< libhil_preload.so
  std::filesystem::path bin_dir;     ///< where `hil` and the reference controllers live
  std::string bus_timing = "scenario";
  std::string time = "scenario";      ///< "wall", "virtual" or the scenario's [time] mode
  std::string engine = "in-process";  ///< "in-process" (World inside the controller) or "served"
  /// How the controller reaches the devices: "preload" (LD_PRELOAD), "seccomp" (the seccomp
  /// bridge, docs/seccomp.md: static and raw-syscall programs, wall-clock time, served engine)
  /// or "auto" (the preload, the seccomp bridge for a statically linked program).
  std::string bridge = "auto";
  /// A run's faults.jsonl to replay instead of the faults' random streams ("": none).
  std::filesystem::path replay_faults;
  std::vector<std::string> sets;  ///< --set KEY=VALUE, in order (emulator/scenario_set.hpp)
  /// --report: called with the run directory once its summary.json is written; it writes the
  /// report and returns "" (and where it wrote, in `written`), or why it could not, which makes
  /// the run an ERROR (a file asked for was not written, docs/verdict.md).
  std::function<std::string(const std::filesystem::path& run_dir, std::filesystem::path& written)>
      report;
  /// --plot with --report: checked against the scenario's trace columns before the run starts
  /// (a column it lacks is INVALID).
  std::vector<std::vector<std::string>> report_plots;
  /// --live [HOST:]PORT: the live view (Foxglove WebSocket) while the run goes; needs the served
  /// engine. "" = none.
  std::string live;
  /// --live-wait S: with --live, wait up to S s of wall time for a viewer to subscribe before the
  /// controller starts (0: do not wait).
  double live_wait_s = 0.0;
  /// --pace X: virtual time at most X × real time (0: as fast as it goes).
  double pace = 0.0;
};

/// Returns the process exit status (verdict.hpp ExitCode): 0 PASS, 1 FAIL, 2 INVALID (scenario,
/// command, unreachable binary, refused call), 3 ERROR (engine, files), 130 INTERRUPTED.
int run(const RunOptions& options);

/// Makes this process a campaign worker (docs/campaigns.md "Performance"): its runs fork no
/// guardian; each tells `fd` "pid N\n" when its controller has started, and the executor, which
/// reads that, stops the controller if this process dies mid-run. -1: each run has its own
/// guardian (`hil run`).
void set_campaign_worker(int fd);

/// pidfd_open(2) (glibc 2.36 has no wrapper): -1 with errno if it fails.
int pidfd_open(pid_t pid);

/// The SIGINT or SIGTERM the last run() received (0: none), even one that came after it had
/// settled its verdict: a campaign worker then takes no further run.
int interrupt_signal();

/// A scenario loaded for a run, with the command-line overrides applied (and recorded), and its
/// whole rig checked as `hil check` builds it. nullopt (the error printed, prefixed by `who`) if
/// it is invalid.
struct PreparedScenario {
  emulator::Scenario scenario;
  std::string resolved;                                 ///< the resolved scenario as TOML
  nlohmann::json overrides = nlohmann::json::object();  ///< what the command line changed
};
std::optional<PreparedScenario> prepare_scenario(
    const std::filesystem::path& path, const std::string& time, const std::string& bus_timing,
    std::optional<double> duration_s, const std::vector<std::string>& command,
    const std::vector<std::string>& sets, const char* who);

/// Starts the live view on `listen` ("" = none) into `live`, recorded in `overrides`, and says
/// where it listens. Returns 0, or the exit code (a malformed address INVALID, one that cannot be
/// listened on ERROR), the error printed.
int start_live(std::optional<emulator::LiveServer>& live, const std::string& listen,
               const std::string& scenario_name, nlohmann::json& overrides, const char* who);

/// Opens the run directory (`out`, or a new one under runs/), and writes scenario.toml, a
/// placeholder summary.json (verdict INCOMPLETE) and the space reserved for the verdict.
/// `base` gets "run_directory". Returns 0, or the exit code (the error printed).
int open_run_dir(std::optional<RunDir>& dir, const std::filesystem::path& out, bool force,
                 const std::string& scenario_name, const std::string& resolved,
                 nlohmann::json& base, const char* who);

/// Provenance of a run: version, commit, scenario files and hashes, controller path and hash,
/// seeds, command-line overrides, host.
nlohmann::json provenance(const emulator::Scenario& scenario, const std::string& resolved_toml,
                          const std::vector<std::string>& command, const nlohmann::json& overrides);

/// What the files of the run directory `dir` say (checked, cut back to whole records) and which
/// of them are not whole. `finished`: the engine wrote its results (then every file is complete).
std::pair<nlohmann::json, std::vector<std::string>> files_report(const std::filesystem::path& dir,
                                                                 const nlohmann::json& engine,
                                                                 bool finished);

/// The screen a person reads at the end of a run.
void print_summary(const nlohmann::json& summary, const std::string& scenario_name,
                   const std::string& time_mode, double wall_s, bool virtual_time,
                   const std::string& program, const std::string& how, const std::string& status,
                   const std::string& command);

/// Wall-clock timer quality of this machine right now: `samples` absolute sleeps of `period_us`
/// on CLOCK_MONOTONIC and how late each woke (a short cyclictest-like probe).
struct TimerProbe {
  int samples = 0;
  double period_us = 0;
  double min_us = 0, p50_us = 0, p99_us = 0, max_us = 0;
};
TimerProbe probe_timer(int samples, int period_us);

}  // namespace hil::app
