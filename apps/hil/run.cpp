// SPDX-License-Identifier: MIT
#include "apps/hil/run.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/statvfs.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iostream>
#include <optional>
#include <thread>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "apps/hil/provenance.hpp"
#include "apps/hil/report.hpp"
#include "apps/hil/run_dir.hpp"
#include "apps/hil/verdict.hpp"
#include "bridge/seccomp/supervisor.hpp"
#include "emulator/engine.hpp"
#include "emulator/scenario.hpp"
#include "emulator/server/live_server.hpp"
#include "emulator/server/server.hpp"
#include "emulator/world.hpp"

extern char** environ;

namespace hil::app {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

std::atomic<int> g_interrupt{0};
void on_interrupt(int sig) { g_interrupt = sig; }
int g_executor_fd = -1;  // set_campaign_worker

std::string describe_status(int status) {
  if (WIFEXITED(status)) return fmt::format("exited with status {}", WEXITSTATUS(status));
  if (WIFSIGNALED(status))
    return fmt::format("killed by {} ({})", signal_name(WTERMSIG(status)),
                       strsignal(WTERMSIG(status)));
  return "ended";
}

double cpu_seconds(const rusage& u) {
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

std::string now_utc() { return format_now("%Y-%m-%dT%H:%M:%SZ", true); }

int pidfd_signal(int pidfd, int sig) {
  return static_cast<int>(::syscall(SYS_pidfd_send_signal, pidfd, sig, nullptr, 0));
}

/// Stops the controller in stages (SIGINT so its shutdown path runs, then SIGTERM, then SIGKILL),
/// driven by the wall clock. In virtual time the bridge itself sends the signals at the run's
/// engine-time duration; this is then only the watchdog for a controller that stopped making
/// bridge calls.
struct Stopper {
  pid_t pid = -1;
  int stage = 0;
  Clock::time_point since{};
  std::string how = "ended on its own";
  std::vector<int> sent;
  void escalate(int next, int sig, std::string text) {
    ::kill(pid, sig);
    sent.push_back(sig);
    stage = next;
    since = Clock::now();
    how = std::move(text);
  }
  /// Moves on from a SIGINT that was ignored.
  void follow_up() {
    const auto waited = Clock::now() - since;
    if (stage == 1 && waited > std::chrono::seconds(2))
      escalate(2, SIGTERM, "stopped by hil (SIGTERM after SIGINT was ignored)");
    else if (stage == 2 && waited > std::chrono::seconds(1))
      escalate(3, SIGKILL, "killed by hil (SIGKILL)");
  }
};

nlohmann::json probe_json(const TimerProbe& p) {
  return {{"samples", p.samples},
          {"period_us", p.period_us},
          {"wake_latency_us",
           {{"min", p.min_us}, {"p50", p.p50_us}, {"p99", p.p99_us}, {"max", p.max_us}}}};
}

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  if (!in) return nullptr;
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  return j.is_discarded() ? nlohmann::json(nullptr) : j;
}

/// The bridge's report, with the processes of the run that were refused the in-process engine
/// because another hosts it (their ".refused" lines): each of their device calls failed, so the
/// run did not test what was asked.
nlohmann::json read_bridge_report(const fs::path& dir) {
  nlohmann::json bridge = read_json(dir / "bridge.json");
  std::ifstream in(dir / "bridge.json.refused");
  std::string line;
  nlohmann::json foreign = nlohmann::json::array();
  while (std::getline(in, line)) {
    const auto space = line.find(' ');
    if (space == std::string::npos) continue;
    foreign.push_back(
        {{"pid", std::atoll(line.substr(0, space).c_str())}, {"program", line.substr(space + 1)}});
  }
  if (foreign.empty()) return bridge;
  if (!bridge.is_object()) bridge = nlohmann::json::object();
  bridge["foreign_processes"] = foreign;
  if (!bridge.contains("refused") || !bridge["refused"].is_string())
    bridge["refused"] = fmt::format(
        "{} (pid {}) used a device while another process of the run hosted the in-process engine, "
        "so each of its "
        "device calls failed (ENODEV); with a wrapper script, make the controller the first "
        "program to use a device, or "
        "run with --engine served",
        foreign[0]["program"].get<std::string>(), foreign[0]["pid"].get<long long>());
  return bridge;
}

/// The seccomp bridge's report, as summary.json's `bridge` (docs/seccomp.md).
nlohmann::json seccomp_report_json(const bridge::seccomp::Report& r) {
  nlohmann::json j{{"kind", "seccomp"},
                   {"notifications", r.notifications},
                   {"continued", r.continued},
                   {"opens", r.opens},
                   {"ioctls", r.ioctls},
                   {"reads", r.reads},
                   {"writes", r.writes},
                   {"stats", r.stats},
                   {"dups", r.dups},
                   {"missing_bus", r.missing_bus},
                   {"interrupted_calls", r.gone},
                   {"killable_wait", r.killable_wait},
                   {"sync_wakeup", r.sync_wakeup},
                   {"virtual_time", r.virtual_time}};
  if (r.virtual_time) {
    j["clock_reads"] = r.clock_reads;
    j["sleeps"] = r.sleeps;
    // As the preload's report: the run's end in virtual time is the bridge's to signal.
    nlohmann::json stops = nlohmann::json::array();
    for (const auto& [sig, t] : r.stop_signals)
      stops.push_back(
          {{"signal", signal_name(sig)}, {"number", sig}, {"t_s", static_cast<double>(t) * 1e-9}});
    j["stop_signals"] = stops;
    j["notes"] = r.notes;
  }
  if (!r.error.empty()) j["bridge_error"] = r.error;
  if (!r.refused.empty()) j["refused"] = r.refused;  // INVALID: the verdict's `refused`
  return j;
}

}  // namespace

/// What the files of the run directory say, and which of them are not whole: {files json,
/// problems}. `finished`: the engine wrote its results (then every file is complete).
std::pair<nlohmann::json, std::vector<std::string>> files_report(const fs::path& dir,
                                                                 const nlohmann::json& engine,
                                                                 bool finished) {
  nlohmann::json files = check_run_files(dir);
  std::vector<std::string> problems;
  const nlohmann::json from_engine =
      engine.is_object() && engine.contains("files") ? engine["files"] : nlohmann::json();
  for (auto& [name, f] : files.items()) {
    if (!f.value("exists", false)) {
      f["complete"] = false;
      continue;
    }
    const bool cut = f.contains("cut_bytes");
    const bool failed = from_engine.is_object() && from_engine.contains(name) &&
                        from_engine[name].contains("error");
    // run.mcap proves its own end: its footer is the writer's last record (whoever finished the
    // run: the engine, or the guardian's stop of the controller after hil itself was killed).
    const bool unended = !f.value("footer", true);
    const bool ended = f.value("footer", false);
    f["complete"] = (finished || ended) && !cut && !failed && !unended;
    if (unended)
      f["note"] =
          "no summary and footer (the run ended before they were written): readers that "
          "stream it read its whole chunks";
    if (failed) {
      f["error"] = from_engine[name]["error"];
      problems.push_back(
          fmt::format("{}: {}", name, from_engine[name]["error"].get<std::string>()));
    }
    if (!f["complete"].get<bool>() && !unended)
      f["note"] = fmt::format("whole up to t = {:.6f} s{}", f.value("until_s", 0.0),
                              cut ? fmt::format("; a partial last record ({} bytes) was cut off",
                                                f["cut_bytes"].get<std::size_t>())
                                  : "");
  }
  return {files, problems};
}

/// The screen a person reads at the end.
void print_summary(const nlohmann::json& summary, const std::string& scenario_name,
                   const std::string& time_mode, double wall_s, bool virtual_time,
                   const std::string& program, const std::string& how, const std::string& status,
                   const std::string& command) {
  const double engine_s = summary.value("engine_time_s", 0.0);
  std::cout << fmt::format(
      "\nhil {}: {} ({:.2f} s of {} time in {:.2f} s wall{})\n", command, scenario_name, engine_s,
      time_mode, wall_s,
      virtual_time && wall_s > 0
          ? fmt::format(fmt::runtime(engine_s / wall_s >= 10 ? ", {:.0f}x real time"
                                                             : ", {:.2g}x real time"),
                        engine_s / wall_s)
          : "");
  if (!program.empty())
    std::cout << fmt::format("  controller: {} — {}, {}\n", program, how, status);
  const auto& m = summary.contains("metrics") ? summary["metrics"] : nlohmann::json::object();
  if (m.contains("max_abs_tilt_deg")) {
    std::cout << fmt::format("  tilt: max |tilt| {:.2f} deg", m["max_abs_tilt_deg"].get<double>());
    if (m.contains("max_abs_tilt_after_settle_deg"))
      std::cout << fmt::format(", after {:.1f} s: max {:.2f} deg, RMS {:.2f} deg",
                               m["settle_s"].get<double>(),
                               m["max_abs_tilt_after_settle_deg"].get<double>(),
                               m["rms_tilt_after_settle_deg"].get<double>());
    std::cout << (m["time_to_fall_s"].is_null()
                      ? ", no fall event\n"
                      : fmt::format(", FELL at t = {:.2f} s\n", m["time_to_fall_s"].get<double>()));
  }
  if (summary.contains("pacing") && summary["pacing"].is_object() &&
      summary["pacing"].contains("period_ms")) {
    const auto& p = summary["pacing"];
    std::cout << fmt::format(
        "  loop: {} periods of {}: median {:.3f} ms, p99 {:.3f} ms, max {:.3f} ms, {} late\n",
        p["loops"].get<std::size_t>(), p["loop_request"].get<std::string>(),
        p["period_ms"]["p50"].get<double>(), p["period_ms"]["p99"].get<double>(),
        p["period_ms"]["max"].get<double>(), p["late"].get<std::size_t>());
  }
  if (summary.contains("timer_baseline")) {
    const auto& t = summary["timer_baseline"];
    std::cout << fmt::format(
        "  timer baseline: {} sleeps of 1 ms woke {:.0f} µs late (median), {:.0f} µs (p99)\n",
        t["samples"].get<int>(), t["wake_latency_us"]["p50"].get<double>(),
        t["wake_latency_us"]["p99"].get<double>());
  }
  if (summary.contains("assertions"))
    for (const auto& a : summary["assertions"])
      std::cout << fmt::format("  {}  {}{}\n", a.value("passed", false) ? "PASS" : "FAIL",
                               a.value("name", std::string()),
                               a.contains("detail") ? " — " + a["detail"].get<std::string>() : "");
  std::size_t events = 0;
  if (summary.contains("events") && summary["events"].is_object())
    for (const auto& [k, v] : summary["events"].items()) events += v.get<std::size_t>();
  std::cout << fmt::format("  {} trace samples, {} event(s); run directory: {}\n",
                           summary.value("samples", std::size_t{0}), events,
                           summary.value("run_directory", std::string()));
  const auto& v = summary["verdict"];
  std::cout << fmt::format("result: {}{}\n", v["result"].get<std::string>(),
                           v.contains("how") ? fmt::format(" ({}: {})", v["how"].get<std::string>(),
                                                           v["why"].get<std::string>())
                                             : "");
}

TimerProbe probe_timer(int samples, int period_us) {
  std::vector<double> late;
  late.reserve(static_cast<std::size_t>(samples));
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  for (int i = 0; i < samples; ++i) {
    next.tv_nsec += period_us * 1000L;
    while (next.tv_nsec >= 1'000'000'000) {
      next.tv_nsec -= 1'000'000'000;
      ++next.tv_sec;
    }
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr) == EINTR) {
    }
    timespec now{};
    clock_gettime(CLOCK_MONOTONIC, &now);
    late.push_back(static_cast<double>((now.tv_sec - next.tv_sec) * 1'000'000'000L +
                                       (now.tv_nsec - next.tv_nsec)) *
                   1e-3);
  }
  std::sort(late.begin(), late.end());
  TimerProbe p;
  p.samples = samples;
  p.period_us = period_us;
  if (late.empty()) return p;
  auto pct = [&](double q) {
    return late[std::min(late.size() - 1, static_cast<std::size_t>(std::llround(
                                              q * static_cast<double>(late.size() - 1))))];
  };
  p.min_us = late.front();
  p.p50_us = pct(0.5);
  p.p99_us = pct(0.99);
  p.max_us = late.back();
  return p;
}

nlohmann::json provenance(const emulator::Scenario& scenario, const std::string& resolved,
                          const std::vector<std::string>& command,
                          const nlohmann::json& overrides) {
  nlohmann::json files = nlohmann::json::array();
  for (const fs::path& f : scenario.files) {
    std::error_code ec;
    files.push_back({{"path", fs::absolute(f, ec).string()}, {"sha256", sha256_file(f)}});
  }
  nlohmann::json seeds{{"run", scenario.seed}};
  const nlohmann::json r = nlohmann::json::parse(emulator::resolved_json(scenario), nullptr, false);
  if (r.is_object() && r.contains("device"))
    for (const auto& d : r["device"])
      if (d.contains("options") && d["options"].contains("seed"))
        seeds[d.value("name", std::string("?"))] = d["options"]["seed"];
  nlohmann::json controller{{"command", command}};
  if (!command.empty()) {
    if (const auto program = find_program(command[0])) {
      std::error_code ec;
      controller["path"] = fs::canonical(*program, ec).string();
      controller["sha256"] = sha256_file(*program);
    }
  }
  return {{"hil_version", kVersion},  {"hil_commit", kCommit},
          {"scenario_files", files},  {"scenario_sha256", sha256_text(resolved)},
          {"controller", controller}, {"seeds", seeds},
          {"overrides", overrides},   {"host", host_json()},
          {"started_utc", now_utc()}};
}

std::optional<PreparedScenario> prepare_scenario(const fs::path& path, const std::string& time,
                                                 const std::string& bus_timing,
                                                 std::optional<double> duration_s,
                                                 const std::vector<std::string>& command,
                                                 const std::vector<std::string>& sets,
                                                 const char* who) {
  PreparedScenario p;
  emulator::ScenarioOverrides o;
  if (time != "scenario") p.overrides["time.mode"] = *(o.time_mode = time);
  if (bus_timing != "scenario")
    p.overrides["time.bus_timing"] = *(o.bus_timing = bus_timing == "on");
  if (duration_s) p.overrides["run.duration_s"] = *(o.duration_s = duration_s);
  if (!command.empty()) p.overrides["run.command"] = *(o.command = command);
  if (!sets.empty()) p.overrides["set"] = o.sets = sets;
  try {
    p.scenario = emulator::load_scenario(path, o);  // resolved and checked; no World built
    p.resolved = emulator::resolved_toml(p.scenario);
  } catch (const emulator::ScenarioError& e) {
    std::cerr << "hil " << who << ": " << e.what() << "\n";
    return std::nullopt;
  }
  return p;
}

namespace {
/// Runs `f`; what it throws is printed after "hil WHO: " and becomes the exit code: a bad
/// argument (std::invalid_argument) INVALID, anything else ERROR. 0 if it throws nothing.
template <typename F>
int exit_code_of(const char* who, F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    std::cerr << "hil " << who << ": " << e.what() << "\n";
    return kExitInvalid;
  } catch (const std::exception& e) {
    std::cerr << "hil " << who << ": " << e.what() << "\n";
    return kExitError;
  }
  return 0;
}
}  // namespace

int open_run_dir(std::optional<RunDir>& dir, const fs::path& out, bool force,
                 const std::string& scenario_name, const std::string& resolved,
                 nlohmann::json& base, const char* who) {
  if (const int rc = exit_code_of(who, [&] { dir.emplace(out, scenario_name, force); }); rc != 0)
    return rc;
  base["run_directory"] = dir->path().string();
  try {
    write_atomically(dir->path() / "scenario.toml", resolved);
    nlohmann::json placeholder = base;
    placeholder["passed"] = false;
    placeholder["verdict"] = {
        {"result", "INCOMPLETE"},
        {"why", fmt::format("hil {} (pid {}) started this run at {} and has not written its "
                            "verdict: if this stays, it was killed",
                            who, ::getpid(), now_utc())}};
    write_atomically(dir->path() / "summary.json", placeholder.dump(2) + "\n");
    reserve_space(dir->path() / ".hil-reserve", 128 * 1024);
  } catch (const std::exception& e) {
    std::cerr << "hil " << who << ": " << e.what() << "\n";
    return kExitError;
  }
  return 0;
}

int start_live(std::optional<emulator::LiveServer>& live, const std::string& listen,
               const std::string& scenario_name, nlohmann::json& overrides, const char* who) {
  if (listen.empty()) return 0;
  overrides["live"] = listen;
  if (const int rc = exit_code_of(
          who,
          [&] {
            live.emplace(emulator::LiveOptions{listen, "hil-bridge: " + scenario_name});
          });
      rc != 0)
    return rc;
  std::cerr << fmt::format(
      "hil {}: live view on ws://{} (Foxglove or Lichtblick: Open connection > Foxglove "
      "WebSocket)\n",
      who, live->endpoint());
  return 0;
}

int pidfd_open(pid_t pid) { return static_cast<int>(::syscall(SYS_pidfd_open, pid, 0)); }

void set_campaign_worker(int fd) { g_executor_fd = fd; }

int interrupt_signal() { return g_interrupt; }

int run(const RunOptions& o) {
  // Ctrl-C and SIGTERM are taken from the start to the end: one that comes while the run is being
  // set up, or while its files are written after the controller ended, is an interruption the
  // run reports (INTERRUPTED), not a kill that leaves the verdict to the guardian. (A campaign
  // worker runs many: each starts uninterrupted, and between them it has the default handlers.)
  g_interrupt = 0;
  // What this run's controller and hil's own work cost: from here (a campaign worker's earlier
  // runs are not this one's).
  rusage self_before{}, children_before{};
  ::getrusage(RUSAGE_SELF, &self_before);
  ::getrusage(RUSAGE_CHILDREN, &children_before);
  {
    struct sigaction sa {};
    sa.sa_handler = on_interrupt;
    sigemptyset(&sa.sa_mask);
    ::sigaction(SIGINT, &sa, nullptr);
    ::sigaction(SIGTERM, &sa, nullptr);
  }
  // --- what to run -------------------------------------------------------------------------
  auto prepared =
      prepare_scenario(o.scenario, o.time, o.bus_timing, std::nullopt, o.command, o.sets, "run");
  if (!prepared) return kExitInvalid;
  emulator::Scenario& scenario = prepared->scenario;
  nlohmann::json& overrides = prepared->overrides;
  const std::string& resolved = prepared->resolved;
  if (o.engine != "in-process") overrides["engine"] = o.engine;
  if (!o.report_plots.empty()) {  // a --plot typo is found now, not after the run
    const emulator::World world(scenario);
    std::vector<std::string> columns{"t_s"};
    for (const auto& [name, ref] : world.all_signals()) columns.push_back(name);
    if (const std::string error = plot_column_error(columns, o.report_plots); !error.empty()) {
      std::cerr << "hil run: " << error << "\n";
      return kExitInvalid;
    }
  }
  const bool virtual_time = scenario.time_mode == "virtual";
  const bool served_asked = o.engine == "served";
  if (!o.live.empty() && !served_asked) {
    std::cerr << "hil run: --live needs the served engine (--engine served, the default with "
                 "--live): the in-process engine lives inside the controller\n";
    return kExitInvalid;
  }
  // (NaN passes a range check: it is refused here by name)
  if (!(o.pace == 0.0 || (o.pace >= 1e-3 && o.pace <= 1e6))) {
    std::cerr << "hil run: --pace must be a number from 0.001 to 1e6\n";
    return kExitInvalid;
  }
  if (!(o.live_wait_s >= 0.0 && o.live_wait_s <= 86400.0)) {
    std::cerr << "hil run: --live-wait must be a number of seconds from 0 to 86400\n";
    return kExitInvalid;
  }
  if (o.live_wait_s > 0 && o.live.empty()) {
    std::cerr << "hil run: --live-wait goes with --live\n";
    return kExitInvalid;
  }
  if (o.pace != 0.0 && !virtual_time) {
    std::cerr << fmt::format(
        "hil run: --pace {} applies to virtual time; this run is in wall-clock time, which runs "
        "at 1× real time already\n",
        o.pace);
    return kExitInvalid;
  }
  if (o.pace != 0.0) overrides["pace"] = o.pace;
  // The live view listens from now on (a taken port is found before anything runs).
  std::optional<emulator::LiveServer> live;  // before the engine, which feeds it
  if (const int rc = start_live(live, o.live, scenario.name, overrides, "run"); rc != 0) return rc;
  std::vector<std::string> command = scenario.command;
  if (command.empty()) {
    std::cerr << fmt::format(
        "hil run: {}: no controller to run: give one after -- or set [run] command\n",
        o.scenario.string());
    return kExitInvalid;
  }
  const auto program = find_controller(command[0], o.bin_dir);
  // One found next to hil runs by that path (its argv[0] too); one on PATH keeps its name.
  if (program && command[0].find('/') == std::string::npos && *program == o.bin_dir / command[0])
    command[0] = program->string();
  if (!program) {
    std::cerr << fmt::format(
        "hil run: cannot find the controller program \"{}\" (not a path, not next to hil, not on "
        "PATH)\n",
        command[0]);
    return kExitInvalid;
  }
  // The preload, or the seccomp bridge (docs/seccomp.md) for what the preload cannot reach.
  bool use_seccomp = o.bridge == "seccomp";
  {
    std::string warning;
    const auto why = unreachable_reason(*program, warning);
    const bool is_static = statically_linked(*program);
    if (why && is_static && o.bridge == "auto") {
      use_seccomp = true;
    } else if (why && !(use_seccomp && is_static)) {
      std::cerr << "hil run: the bridge cannot reach this controller: " << *why
                << (use_seccomp ? " (and no_new_privs, which the seccomp bridge needs, would "
                                  "take its privileges)"
                                : "")
                << ".\n";
      return kExitInvalid;
    }
    if (!warning.empty() && !use_seccomp) std::cerr << "hil run: warning: " << warning << "\n";
  }
  if (use_seccomp) {
    overrides["engine"] = "served";  // the engine is in hil run's process, the bridge too
    overrides["bridge"] = "seccomp";
    spdlog::info("{}: the seccomp bridge serves it ({} time, served engine)", program->string(),
                 virtual_time ? "virtual" : "wall-clock");
  }
  const bool served = served_asked || use_seccomp;

  // A log to replay: checked against the scenario now, and read before the run directory is
  // opened (it may be that directory's own faults.jsonl, which --force clears).
  std::string replay_log;
  if (!o.replay_faults.empty()) {
    try {
      // Read once (it may be a pipe): what is checked is what the engine replays.
      std::error_code ec;
      if (fs::is_directory(o.replay_faults, ec))
        throw std::runtime_error(o.replay_faults.string() + ": a directory, not a faults.jsonl");
      std::ifstream in(o.replay_faults, std::ios::binary);
      if (!in)
        throw std::runtime_error(
            fmt::format("{}: cannot read: {}", o.replay_faults.string(), std::strerror(errno)));
      replay_log.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
      if (in.bad()) throw std::runtime_error(o.replay_faults.string() + ": read error");
      (void)emulator::parse_fault_replay(replay_log, o.replay_faults.string(), scenario);
    } catch (const std::exception& e) {
      std::cerr << "hil run: --replay-faults " << e.what() << "\n";
      return kExitInvalid;
    }
    overrides["replay_faults"] = fs::absolute(o.replay_faults).lexically_normal().string();
  }

  // --- the run directory ---------------------------------------------------------------------
  nlohmann::json prov = provenance(scenario, resolved, command, overrides);
  {
    // How the controller reached the devices: the preload it ran with (an installed hil's or a
    // build tree's), or the seccomp bridge (no preload).
    std::error_code ec;
    prov["bridge"] = use_seccomp ? "seccomp" : "preload";
    prov["preload"] = use_seccomp ? nlohmann::json(nullptr)
                                  : nlohmann::json(fs::weakly_canonical(o.preload, ec).string());
  }
  nlohmann::json base{{"scenario", scenario.name},
                      {"engine", served ? "served" : "in-process"},
                      {"time_mode", scenario.time_mode},
                      {"duration_s", scenario.duration_s},
                      {"provenance", prov},
                      {"controller", {{"command", command}}}};
  std::optional<RunDir> run_dir;
  if (const int rc = open_run_dir(run_dir, o.out, o.force, scenario.name, resolved, base, "run");
      rc != 0)
    return rc;
  const fs::path dir = run_dir->path();
  if (!o.replay_faults.empty()) {
    // The engine (in this process or the controller's) replays the copy in the run directory.
    try {
      write_atomically(dir / "faults.replay.jsonl", replay_log);
    } catch (const std::exception& e) {
      std::cerr << "hil run: " << e.what() << "\n";
      return kExitError;
    }
  }
  auto write_summary = [&](const nlohmann::json& summary) -> bool {
    std::error_code ec;
    fs::remove(dir / ".hil-reserve", ec);  // the space held back for this write
    try {
      write_atomically(dir / "summary.json", summary.dump(2) + "\n");
      return true;
    } catch (const std::exception& e) {
      std::cerr << "hil run: " << e.what() << "\n";
      return false;
    }
  };

  // --- the guardian: if hil run is killed, it stops the controller and writes the verdict ----
  // (A campaign worker has none: its executor is told the controller's pid and stops it, and
  // the run, left INCOMPLETE, is run again: docs/campaigns.md.)
  int guard[2] = {-1, -1};
  if (g_executor_fd < 0 && ::pipe2(guard, O_CLOEXEC) != 0) {
    std::cerr << "hil run: cannot create the guardian's pipe\n";
    return kExitError;
  }
  const pid_t guardian = g_executor_fd < 0 ? ::fork() : -1;
  if (guardian == 0) {
    ::close(guard[1]);
    ::signal(SIGINT, SIG_IGN);  // a Ctrl-C is hil run's to handle
    ::signal(SIGTERM, SIG_IGN);
    ::signal(SIGHUP, SIG_IGN);
    pid_t controller = -1;
    std::string said;
    char buf[64];
    for (;;) {
      const ssize_t n = ::read(guard[0], buf, sizeof buf);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      said.append(buf, static_cast<std::size_t>(n));
      if (said.find("done") != std::string::npos) ::_exit(0);
      if (const auto at = said.find("pid ");
          at != std::string::npos && said.find('\n', at) != std::string::npos)
        controller = static_cast<pid_t>(std::atoi(said.c_str() + at + 4));
    }
    // hil run is gone without saying "done": stop the controller as hil run would have.
    ControllerEnd end;
    end.runner_killed = true;
    end.status_known = false;
    end.started = controller > 0;
    if (controller > 0) {
      const int pidfd = pidfd_open(controller);
      if (pidfd >= 0) {
        for (const auto& [sig, wait_ms] :
             {std::pair{SIGINT, 2000}, std::pair{SIGTERM, 1000}, std::pair{SIGKILL, 2000}}) {
          if (pidfd_signal(pidfd, sig) != 0) break;  // already gone
          end.stop_signals.push_back(sig);
          pollfd p{pidfd, POLLIN, 0};
          if (::poll(&p, 1, wait_ms) > 0) break;
        }
        ::close(pidfd);
      }
      ::kill(-controller, SIGKILL);  // and whatever it started
    }
    nlohmann::json summary = base;
    const nlohmann::json engine = served ? nlohmann::json(nullptr) : read_json(dir / "engine.json");
    if (engine.is_object()) summary.update(engine);
    summary.update(base);
    const nlohmann::json bridge = read_bridge_report(dir);
    if (!bridge.is_null()) summary["bridge"] = bridge;
    auto [files, problems] = files_report(dir, engine, false);
    summary["files"] = files;
    Inputs in;
    in.scenario = &scenario;
    in.replay_faults = !o.replay_faults.empty();
    in.controller = end;
    in.engine = engine;
    in.bridge = bridge;
    in.end_s = engine.is_object() ? engine.value("engine_time_s", -1.0)
                                  : files["trace.csv"].value("until_s", -1.0);
    const Verdict v = decide(in);
    summary["verdict"] = v.to_json();
    summary["passed"] = false;
    summary["controller"]["how"] = fmt::format("hil run was killed; its guardian sent {}", [&] {
      std::string s;
      for (int sig : end.stop_signals) s += (s.empty() ? "" : ", ") + signal_name(sig);
      return s.empty() ? std::string(
                             controller > 0
                                 ? "nothing (the controller had ended)"
                                 : "nothing (hil run was killed before it started the controller)")
                       : s;
    }());
    std::error_code ec;
    fs::remove(dir / "engine.json", ec);
    fs::remove(dir / "bridge.json", ec);
    fs::remove(dir / "bridge.json.owner", ec);
    fs::remove(dir / "bridge.json.refused", ec);
    fs::remove(dir / ".hil-reserve", ec);
    write_atomically(dir / "summary.json", summary.dump(2) + "\n");
    ::_exit(0);
  }
  if (guard[0] >= 0) ::close(guard[0]);
  auto tell_guardian = [&](const std::string& what) {
    const int fd = g_executor_fd >= 0 ? g_executor_fd : guard[1];
    if (fd >= 0 && (g_executor_fd < 0 || what.starts_with("pid ")) &&
        ::write(fd, what.data(), what.size()) < 0) {
    }
  };
  struct GuardianDone {  // however this function returns, the guardian is told and reaped
    int& fd;
    pid_t pid;
    ~GuardianDone() {
      if (fd >= 0) {
        if (::write(fd, "done\n", 5) < 0) {
        }
        ::close(fd);
        fd = -1;
      }
      if (pid > 0) ::waitpid(pid, nullptr, 0);
    }
  } guardian_done{guard[1], guardian};

  // Wall-clock runs record how well this machine keeps time before the controller starts.
  std::optional<TimerProbe> probe;
  if (!virtual_time) probe = probe_timer(200, 1000);

  // --- the served engine ------------------------------------------------------------------------
  // (after the timer probe: the rig's time starts with the controller)
  std::optional<emulator::Engine> engine;
  std::optional<emulator::Server> server;
  fs::path sock_dir;
  std::string listen;
  if (served) {
    char sock_dir_template[] = "/tmp/hil-run-XXXXXX";
    if (::mkdtemp(sock_dir_template) == nullptr) {
      std::cerr << "hil run: cannot create a socket directory in /tmp\n";
      return kExitError;
    }
    sock_dir = sock_dir_template;
    listen = "unix:" + (sock_dir / "hil.sock").string();
    emulator::EngineOptions eo;
    eo.bus_timing = scenario.bus_timing;
    eo.write_into(dir);
    eo.on_event = emulator::log_event;
    eo.pace = o.pace;
    if (live) eo.live = &*live;
    if (live && o.live_wait_s > 0) {
      // Before the engine, whose wall clock starts when it is made: the viewer sees the topics
      // now and subscribes; the run starts then.
      {
        const emulator::World preview(scenario);
        std::vector<std::string> columns;
        for (const auto& [name, ref] : preview.all_signals()) columns.push_back(name);
        emulator::McapLog::declare(preview, columns, *live);
      }
      std::cerr << fmt::format(
          "hil run: waiting up to {} s for a viewer to subscribe on ws://{} (--live-wait)\n",
          o.live_wait_s, live->endpoint());
      const bool came =
          live->wait_for_viewer(std::chrono::milliseconds(std::llround(o.live_wait_s * 1000.0)),
                                [] { return g_interrupt != 0; });
      if (!came && g_interrupt == 0)
        std::cerr << fmt::format(
            "hil run: no viewer subscribed in {} s; the run starts without one\n", o.live_wait_s);
      if (g_interrupt != 0) {
        // Ctrl-C while waiting: nothing was started, and the run says so.
        std::cerr << "hil run: interrupted while waiting for a viewer; the controller was not "
                     "started\n";
        Inputs in;
        in.scenario = &scenario;
        in.controller.started = false;
        in.engine_started = false;
        in.interrupted = true;
        const Verdict v = decide(in);
        nlohmann::json summary = base;
        summary["interrupted"] = true;
        summary["verdict"] = v.to_json();
        summary["passed"] = false;
        const bool written = write_summary(summary);
        tell_guardian("done\n");
        fs::remove_all(sock_dir);
        print_summary(summary, scenario.name, scenario.time_mode, 0.0, virtual_time, "", "", "",
                      "run");
        return written ? v.exit_code : kExitError;
      }
    }
    try {
      engine.emplace(scenario, eo);
      emulator::ServerOptions so;
      so.listen = listen;  // (a unix socket of its own: no token)
      so.poll_after_reply = std::chrono::microseconds(50);
      server.emplace(*engine, so);
    } catch (const std::exception& e) {
      std::cerr << "hil run: " << e.what() << "\n";
      fs::remove_all(sock_dir);
      return kExitError;
    }
  }

  // --- the controller ----------------------------------------------------------------------------
  std::vector<std::string> env_strings;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string kv = *e;
    bool drop = false;
    for (const char* k : {"LD_PRELOAD=", "HIL_CONNECT=", "LD_LIBRARY_PATH=", "HIL_SCENARIO=",
                          "HIL_RUN_DIR=", "HIL_TIME=", "HIL_SCENARIO_FINGERPRINT=", "HIL_REPORT=",
                          "HIL_PARENT_PID=", "HIL_PARENT_FD=", "HIL_START_NS=", "HIL_PACE="})
      drop = drop || kv.starts_with(k);
    if (!drop) env_strings.push_back(kv);
  }
  // Under the seccomp bridge, not our preload: it would take the devices' calls before the filter.
  std::string preload = use_seccomp ? std::string() : o.preload.string();
  if (const char* old = std::getenv("LD_PRELOAD"); old != nullptr && *old != '\0')
    preload += (preload.empty() ? "" : ":") + std::string(old);
  if (!preload.empty()) env_strings.push_back("LD_PRELOAD=" + preload);
  env_strings.push_back("HIL_TIME=" + scenario.time_mode);
  env_strings.push_back("HIL_REPORT=" + (dir / "bridge.json").string());
  env_strings.push_back(fmt::format("HIL_PARENT_PID={}", ::getpid()));
  // hil run's liveness for the bridge: a pipe whose write end only hil run holds (EOF: it is gone),
  // which also holds through a shell wrapper between hil run and the controller.
  int alive[2] = {-1, -1};
  if (::pipe2(alive, O_CLOEXEC) != 0) return kExitError;
  env_strings.push_back(fmt::format("HIL_PARENT_FD={}", alive[0]));
  // However run() returns, a pair of fds it made is closed (-1: already closed or handed on).
  struct PairClose {
    int* fds;
    ~PairClose() {
      for (int i = 0; i < 2; ++i)
        if (fds[i] >= 0) ::close(fds[i]);
    }
  } alive_close{alive};
  // Wall time: the rig's time starts now, with the controller (the in-process engine is made at
  // its first bridge call, which may come much later).
  {
    timespec ts{};
    ::clock_gettime(CLOCK_MONOTONIC, &ts);
    env_strings.push_back(fmt::format(
        "HIL_START_NS={}", static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec));
  }
  if (served) {
    env_strings.push_back("HIL_CONNECT=" + listen);
  } else {
    // The resolved scenario (every default filled, the overrides applied), not the original file:
    // the engine builds exactly the rig that was checked and recorded.
    env_strings.push_back("HIL_SCENARIO=" + fs::absolute(dir / "scenario.toml").string());
    env_strings.push_back("HIL_SCENARIO_FINGERPRINT=" + emulator::scenario_fingerprint(resolved));
    env_strings.push_back("HIL_RUN_DIR=" + dir.string());
    if (o.pace > 0) env_strings.push_back(fmt::format("HIL_PACE={}", o.pace));
  }
  // The drop-in libnidaqmx.so.1 sits next to the preload; DAQmx controllers find it first.
  std::string library_path = o.preload.parent_path().string();
  if (const char* old = std::getenv("LD_LIBRARY_PATH"); old != nullptr && *old != '\0')
    library_path += std::string(":") + old;
  env_strings.push_back("LD_LIBRARY_PATH=" + library_path);
  std::vector<char*> envp, argv;
  for (auto& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  for (auto& a : command) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string program_path = program->string();

  // The seccomp bridge: the controller installs its filter just before its exec and hands the
  // listener over this socket pair; the supervisor serves it from a thread of hil run.
  std::optional<bridge::seccomp::Supervisor> supervisor;
  int handover[2] = {-1, -1};
  PairClose handover_close{handover};
  if (use_seccomp) {
    supervisor.emplace(listen, virtual_time);
    supervisor->allow_first_exec(program_path.c_str(), argv.data(), envp.data());
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, handover) != 0) return kExitError;
  }

  Stopper stopper;
  const auto wall_start = Clock::now();
  {
    int exec_error[2];
    if (::pipe2(exec_error, O_CLOEXEC) != 0) return kExitError;
    const pid_t parent = ::getpid();
    // vfork: the child borrows this process's memory until its exec, instead of a copy of hil's
    // page tables (a fork costs about 1 ms here, a vfork a few µs: bench/campaign_bench.py). Until
    // the exec it makes system calls only, with every signal blocked: no handler of hil's may
    // run in it.
    sigset_t all_signals, old_mask;
    sigfillset(&all_signals);
    ::pthread_sigmask(SIG_SETMASK, &all_signals, &old_mask);
    stopper.pid = ::vfork();
    if (stopper.pid == 0) {
      // The controller must not outlive hil run: SIGTERM (its files are written) when hil run
      // dies; the guardian escalates if it ignores that. Its own process group: what it starts is
      // stopped with it at the end, and a kill(0, …) of its own does not reach hil run.
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (::getppid() != parent) ::_exit(127);
      ::setpgid(0, 0);
      ::fcntl(alive[0], F_SETFD, 0);  // the liveness pipe's read end reaches the controller
      // The controller gets the default dispositions of what hil handles or ignores (SIGPIPE),
      // and hil's signal mask, from before the vfork. One of these that reached it before its
      // setpgid was sent to hil's process group (a Ctrl-C): hil has it too and stops the run
      // itself, so it is dropped here (SIG_IGN discards a pending signal), not delivered to the
      // controller before it has even started (a false "killed by SIGINT" FAIL).
      for (const int sig : {SIGINT, SIGTERM, SIGPIPE}) {
        ::signal(sig, SIG_IGN);
        ::signal(sig, SIG_DFL);
      }
      ::sigprocmask(SIG_SETMASK, &old_mask, nullptr);
      // Last before the exec: from here on the listed calls wait for the supervisor.
      if (supervisor) {
        if (const int e = -supervisor->install_in_child(handover[1]); e != 0) {
          if (::write(exec_error[1], &e, sizeof e) < 0) {
          }
          ::_exit(127);
        }
      }
      ::execve(program_path.c_str(), argv.data(), envp.data());
      const int e = errno;
      if (::write(exec_error[1], &e, sizeof e) < 0) {
      }
      ::_exit(127);
    }
    ::pthread_sigmask(SIG_SETMASK, &old_mask, nullptr);
    ::close(exec_error[1]);
    int e = 0;
    const bool failed = stopper.pid < 0 || ::read(exec_error[0], &e, sizeof e) == sizeof e;
    ::close(exec_error[0]);
    if (failed) {
      if (stopper.pid > 0) ::waitpid(stopper.pid, nullptr, 0);
      const std::string why =
          e < 0 ? fmt::format(
                      "cannot start {} under the seccomp bridge: its filter: {} (seccomp "
                      "user notification needs Linux 5.9 and no seccomp policy "
                      "forbidding it)",
                      program_path, std::strerror(-e))
                : fmt::format("cannot start {}: {}", program_path,
                              std::strerror(stopper.pid < 0 ? errno : e));
      std::cerr << "hil run: " << why << "\n";
      nlohmann::json summary = base;
      summary["passed"] = false;
      summary["verdict"] = {
          {"result", "INVALID"},
          {"exit_code", kExitInvalid},
          {"how", "cannot_start"},
          {"why", why},
          {"causes",
           nlohmann::json::array({{{"class", "invalid"}, {"how", "cannot_start"}, {"why", why}}})}};
      write_summary(summary);
      if (!sock_dir.empty()) fs::remove_all(sock_dir);
      return kExitInvalid;
    }
  }
  ::setpgid(stopper.pid, stopper.pid);  // (as the child does: whichever runs first)
  // Told at once (before the seccomp bridge's set-up): whoever outlives hil run can stop it.
  tell_guardian(fmt::format("pid {}\n", stopper.pid));
  ::close(alive[0]);
  alive[0] = -1;
  if (supervisor) {
    ::close(handover[1]);
    handover[1] = -1;
    if (std::string error;
        !supervisor->after_exec(stopper.pid, error) || !supervisor->start(handover[0], error)) {
      // The controller waits in its first device call for an answer that cannot come.
      ::kill(stopper.pid, SIGKILL);
      ::waitpid(stopper.pid, nullptr, 0);
      std::cerr << "hil run: the seccomp bridge: " << error << "\n";
      if (!sock_dir.empty()) fs::remove_all(sock_dir);
      return kExitError;
    }
  }
  spdlog::info("controller {} started (pid {}) for {} s of {} time, {} engine", command[0],
               stopper.pid, scenario.duration_s, scenario.time_mode,
               served ? "served" : "in-process");

  const auto duration_wall = std::chrono::duration<double>(scenario.duration_s);
  // Virtual time runs as fast as the machine allows; a run in which engine time stands still for
  // this long of wall time has a controller that stopped calling the bridge (a busy loop, or
  // blocked on real I/O). A slow controller that still makes progress is left alone.
  const auto watchdog = std::chrono::duration<double>(std::max(120.0, 20.0 * scenario.duration_s));
  int status = 0;
  bool exited = false;
  bool interrupted = false;
  bool interrupt_sent = false;  // the served engine's interrupt: SIGINT sent, 2 s given
  bool watchdog_fired = false;
  auto last_progress = Clock::now(), last_look = Clock::now();
  std::int64_t progress_mark = -1;
  // How far the run got: the served engine's time, or how much trace the in-process one wrote.
  auto progress_now = [&]() -> std::int64_t {
    if (engine) return engine->world().now().count();
    std::error_code ec;
    const auto size = fs::file_size(dir / "trace.csv", ec);
    return ec ? -1 : static_cast<std::int64_t>(size);
  };
  auto poll_child = [&]() -> bool {  // true: stop waiting
    if (::waitpid(stopper.pid, &status, WNOHANG) == stopper.pid) {
      exited = true;
      return true;
    }
    if (g_interrupt != 0) {
      interrupted = true;
      return true;
    }
    const auto elapsed = Clock::now() - wall_start;
    if (stopper.stage == 0) {
      if (!virtual_time && elapsed >= duration_wall)
        stopper.escalate(1, SIGINT, "stopped by hil at the end of the run (SIGINT)");
      if (virtual_time && Clock::now() - last_look >= std::chrono::seconds(1)) {
        last_look = Clock::now();
        if (const std::int64_t mark = progress_now(); mark != progress_mark) {
          progress_mark = mark;
          last_progress = last_look;
        }
      }
      if (virtual_time && Clock::now() - last_progress >= watchdog) {
        watchdog_fired = true;
        stopper.escalate(
            1, SIGINT,
            fmt::format("stopped by hil's watchdog: no progress in {:.0f} s of wall time (SIGINT)",
                        watchdog.count()));
      }
    }
    stopper.follow_up();
    return false;
  };
  if (served) {
    server->set_tick_hook([&] { return poll_child(); });
    const int pidfd = pidfd_open(stopper.pid);
    if (pidfd >= 0) server->watch(pidfd);  // stop as soon as the controller exits
    server->run();
    interrupted = interrupted || server->interrupted();
    if (!exited) {
      // Interrupted: the controller gets SIGINT and 2 s to stop while the engine still answers
      // it (its shutdown path talks to the devices: motors off, the coil at 0 V).
      if (stopper.stage == 0) stopper.how = "stopped by hil (run interrupted)";
      ::kill(stopper.pid, SIGINT);
      stopper.sent.push_back(SIGINT);
      interrupt_sent = true;
      server->serve_for(std::chrono::seconds(2), [&] {
        if (::waitpid(stopper.pid, &status, WNOHANG) == stopper.pid) exited = true;
        return exited;
      });
    }
    if (pidfd >= 0) ::close(pidfd);
    if (live)
      live->close(fmt::format("the run has ended at engine time {:.3f} s; its verdict is in {}",
                              std::chrono::duration<double>(engine->world().now()).count(),
                              (dir / "summary.json").string()),
                  std::chrono::seconds(1));
  } else {
    // Wake as soon as the controller exits (a pidfd is readable then), else every 20 ms.
    const int pidfd = pidfd_open(stopper.pid);
    while (!poll_child()) {
      if (pidfd >= 0) {
        pollfd p{pidfd, POLLIN, 0};
        ::poll(&p, 1, 20);
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
    }
    if (pidfd >= 0) ::close(pidfd);
  }
  // A Ctrl-C or SIGTERM that came as the controller ended (the same signal may be what ended it:
  // the terminal's goes to the whole process group) interrupted the run: its verdict is not the
  // controller's end.
  interrupted = interrupted || g_interrupt != 0;
  if (!exited) {
    // Interrupted (Ctrl-C or SIGTERM to hil): the controller got the same terminal signal or
    // gets one now; it has 2 s to stop (and, in-process, to write the run's files).
    // (the served engine's controller had its 2 s above)
    if (!interrupt_sent) {
      if (stopper.stage == 0) stopper.how = "stopped by hil (run interrupted)";
      ::kill(stopper.pid, SIGINT);
      stopper.sent.push_back(SIGINT);
    }
    const auto deadline = Clock::now() + std::chrono::seconds(interrupt_sent ? 0 : 2);
    while (Clock::now() < deadline && !exited) {
      if (::waitpid(stopper.pid, &status, WNOHANG) == stopper.pid)
        exited = true;
      else
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (!exited) {
      ::kill(stopper.pid, SIGKILL);
      stopper.sent.push_back(SIGKILL);
      ::waitpid(stopper.pid, &status, 0);
      stopper.how = "killed by hil (SIGKILL)";
    }
  }
  // What the controller started and left behind (in its process group) does not outlive the run.
  int left_behind = 0;
  if (::kill(-stopper.pid, 0) == 0) {
    left_behind = 1;
    ::kill(-stopper.pid, SIGTERM);
    const auto until = Clock::now() + std::chrono::seconds(1);
    while (Clock::now() < until && ::kill(-stopper.pid, 0) == 0)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (::kill(-stopper.pid, 0) == 0) ::kill(-stopper.pid, SIGKILL);
  }
  const double wall_s = std::chrono::duration<double>(Clock::now() - wall_start).count();
  rusage self{}, children{};
  ::getrusage(RUSAGE_SELF, &self);
  ::getrusage(RUSAGE_CHILDREN, &children);
  for (auto [now, before] :
       {std::pair{&self, &self_before}, std::pair{&children, &children_before}}) {
    timersub(&now->ru_utime, &before->ru_utime, &now->ru_utime);
    timersub(&now->ru_stime, &before->ru_stime, &now->ru_stime);
  }

  // --- what happened --------------------------------------------------------------------------
  nlohmann::json bridge = read_bridge_report(dir);
  if (supervisor) {
    supervisor->stop();  // (what the controller left behind is gone by now)
    bridge = seccomp_report_json(supervisor->report());
  }
  ControllerEnd end;
  end.exited = WIFEXITED(status);
  end.exit_code = end.exited ? WEXITSTATUS(status) : -1;
  end.signal = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
  end.watchdog = watchdog_fired;
  end.stop_signals = stopper.sent;
  std::vector<int> bridge_stops;  // what the bridge sent at the end of virtual time
  if (bridge.is_object() && bridge.contains("stop_signals"))
    for (const auto& s : bridge["stop_signals"]) bridge_stops.push_back(s["number"].get<int>());
  end.stop_signals.insert(end.stop_signals.end(), bridge_stops.begin(), bridge_stops.end());
  // (an interrupted run's controller was stopped by hil, not by the bridge)
  if (virtual_time && stopper.stage == 0 && !interrupted && !bridge_stops.empty()) {
    const std::string first = signal_name(bridge_stops.front());
    stopper.how =
        bridge_stops.size() == 1
            ? fmt::format(
                  "stopped by the bridge at the end of the run ({} at {} s of virtual time)", first,
                  scenario.duration_s)
            : fmt::format("stopped by the bridge at the end of the run ({}; it ignored the first)",
                          [&] {
                            std::string s;
                            for (int sig : bridge_stops)
                              s += (s.empty() ? "" : ", ") + signal_name(sig);
                            return s;
                          }());
  }

  nlohmann::json extra = base;
  extra["wall_time_s"] = wall_s;
  extra["interrupted"] = interrupted;
  extra["controller"] = {{"command", command},
                         {"pid", stopper.pid},
                         {"how", stopper.how},
                         {"status", describe_status(status)},
                         {"exit_code", end.exit_code},
                         {"signal", end.signal != 0 ? nlohmann::json(signal_name(end.signal))
                                                    : nlohmann::json(nullptr)},
                         {"cpu_s", cpu_seconds(children)}};
  if (left_behind != 0)
    extra["controller"]["left_behind"] =
        "processes it started were still running at the end and were stopped (SIGTERM, "
        "then SIGKILL)";
  if (probe) extra["timer_baseline"] = probe_json(*probe);
  nlohmann::json engine_summary;
  bool engine_started = true;
  nlohmann::json summary;
  if (served) {
    extra["emulator_cpu_s"] = cpu_seconds(self);
    extra["emulator_cpu_percent"] = wall_s > 0 ? 100.0 * cpu_seconds(self) / wall_s : 0.0;
    if (live) extra["live"] = live->summary();
    engine->flush();
    engine_summary = engine->summary(nlohmann::json::object());
    // The server first: its sessions tell the engine they are gone as they close (a session still
    // open after the controller was killed must not reach an engine that is gone).
    server.reset();
    engine.reset();  // flushes and closes the files
    summary = engine_summary;
  } else {
    engine_summary = read_json(dir / "engine.json");
    engine_started = fs::exists(dir / "trace.csv") || fs::exists(dir / "bus.pcapng");
    if (engine_summary.is_object())
      summary = engine_summary;
    else
      summary = nlohmann::json::object();
  }
  summary.update(extra);
  if (!bridge.is_null()) summary["bridge"] = bridge;
  const bool finished = engine_summary.is_object() && engine_summary.contains("assertions");
  auto [files, problems] = files_report(dir, engine_summary, finished);
  summary["files"] = files;
  if (!finished) {
    // Recovered from the files: how far the run got.
    summary["samples"] = files["trace.csv"].value("records", 0);
    summary["engine_time_s"] = bridge.is_object() && bridge.contains("end_s")
                                   ? bridge["end_s"].get<double>()
                                   : files["trace.csv"].value("until_s", 0.0);
  }
  Inputs in;
  in.scenario = &scenario;
  in.replay_faults = !o.replay_faults.empty();
  in.controller = end;
  in.engine = engine_summary;
  in.engine_started = engine_started;
  in.end_s = summary.value("engine_time_s", -1.0);
  in.bridge = bridge;
  in.interrupted = interrupted;
  in.file_problems = problems;
  if (!finished) {
    struct statvfs fs_stat {};
    if (::statvfs(dir.c_str(), &fs_stat) == 0) {
      const long long free_bytes =
          static_cast<long long>(fs_stat.f_bavail) * static_cast<long long>(fs_stat.f_frsize);
      if (free_bytes < 64 * 1024) in.disk_free = free_bytes;
    }
  }
  Verdict verdict = decide(in);
  summary["verdict"] = verdict.to_json();
  summary["passed"] = verdict.result == "PASS";
  if (summary.contains("engine_time_s") && wall_s > 0)
    summary["real_time_factor"] = summary["engine_time_s"].get<double>() / wall_s;
  std::error_code ec;
  fs::remove(dir / "engine.json", ec);
  fs::remove(dir / "bridge.json", ec);
  fs::remove(dir / "bridge.json.owner", ec);
  fs::remove(dir / "bridge.json.refused", ec);
  bool summary_written = write_summary(summary);
  if (!sock_dir.empty()) fs::remove_all(sock_dir);
  // --report: written from the files as they now are; one that cannot be is a file asked for
  // and not written, which the verdict counts (and summary.json says so).
  fs::path report_path;
  if (summary_written && o.report) {
    if (const std::string problem = o.report(dir, report_path); !problem.empty()) {
      in.file_problems.push_back("report.html was not written: " + problem);
      verdict = decide(in);
      summary["verdict"] = verdict.to_json();
      summary["passed"] = verdict.result == "PASS";
      summary_written = write_summary(summary);
      report_path.clear();
    }
  }

  print_summary(summary, scenario.name, scenario.time_mode, wall_s, virtual_time,
                fs::path(command[0]).filename().string(), stopper.how, describe_status(status),
                "run");
  if (!summary_written) {
    std::cout
        << "result: ERROR (summary.json could not be written; the verdict above is not on disk)\n";
    return kExitError;
  }
  if (!report_path.empty()) std::cout << "report: " << report_path.string() << "\n";
  return verdict.exit_code;
}

}  // namespace hil::app
