// SPDX-License-Identifier: MIT
#include "apps/hil/run.hpp"

#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <poll.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <iostream>
#include <optional>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "emulator/engine.hpp"
#include "emulator/scenario.hpp"
#include "emulator/server/server.hpp"
#include "emulator/world.hpp"

extern char** environ;

namespace hil::app {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

std::atomic<int> g_interrupt{0};
void on_interrupt(int sig) { g_interrupt = sig; }

std::string timestamp() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  localtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y%m%d-%H%M%S", &tm);
  return buf;
}

std::string describe_status(int status) {
  if (WIFEXITED(status)) return fmt::format("exited with status {}", WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return fmt::format("killed by signal {} ({})", WTERMSIG(status), strsignal(WTERMSIG(status)));
  return "ended";
}

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) throw std::runtime_error(fmt::format("cannot write {}", path.string()));
}

double cpu_seconds(const rusage& u) {
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

/// Stops the controller in stages (SIGINT so its shutdown path runs, then SIGTERM, then SIGKILL),
/// driven by the wall clock. In virtual time the bridge itself sends the signals at the run's
/// engine-time duration; this is then only the watchdog for a controller that stopped making
/// bridge calls.
struct Stopper {
  pid_t pid = -1;
  int stage = 0;
  Clock::time_point since{};
  std::string how = "exited by itself";
  void escalate(int next, int sig, std::string text) {
    ::kill(pid, sig);
    stage = next;
    since = Clock::now();
    how = std::move(text);
  }
  /// Moves on from a SIGINT that was ignored.
  void follow_up() {
    const auto waited = Clock::now() - since;
    if (stage == 1 && waited > std::chrono::seconds(2)) escalate(2, SIGTERM, "stopped by hil (SIGTERM after SIGINT was ignored)");
    else if (stage == 2 && waited > std::chrono::seconds(1)) escalate(3, SIGKILL, "killed by hil (SIGKILL)");
  }
};

nlohmann::json probe_json(const TimerProbe& p) {
  return {{"samples", p.samples},
          {"period_us", p.period_us},
          {"wake_latency_us", {{"min", p.min_us}, {"p50", p.p50_us}, {"p99", p.p99_us}, {"max", p.max_us}}}};
}

}  // namespace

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
    late.push_back(static_cast<double>((now.tv_sec - next.tv_sec) * 1'000'000'000L + (now.tv_nsec - next.tv_nsec)) * 1e-3);
  }
  std::sort(late.begin(), late.end());
  TimerProbe p;
  p.samples = samples;
  p.period_us = period_us;
  if (late.empty()) return p;
  auto pct = [&](double q) { return late[std::min(late.size() - 1, static_cast<std::size_t>(std::llround(q * static_cast<double>(late.size() - 1))))]; };
  p.min_us = late.front();
  p.p50_us = pct(0.5);
  p.p99_us = pct(0.99);
  p.max_us = late.back();
  return p;
}

int run(const RunOptions& o) {
  emulator::Scenario scenario = emulator::load_scenario(o.scenario);
  if (o.time != "scenario") scenario.time_mode = o.time;
  if (o.bus_timing != "scenario") scenario.bus_timing = o.bus_timing == "on";
  const bool virtual_time = scenario.time_mode == "virtual";
  const bool served = o.engine == "served";
  std::vector<std::string> command = o.command.empty() ? scenario.command : o.command;
  if (command.empty()) {
    std::cerr << fmt::format("hil run: {}: no controller to run: give one after -- or set [run] command\n",
                             o.scenario.string());
    return 2;
  }
  // A bare program name is looked up next to `hil` first (where the reference controllers are
  // built), then on PATH.
  if (command[0].find('/') == std::string::npos && fs::exists(o.bin_dir / command[0])) {
    command[0] = (o.bin_dir / command[0]).string();
  }

  const fs::path dir = fs::absolute(o.out.empty() ? fs::path("runs") / (scenario.name + "-" + timestamp()) : o.out);
  fs::create_directories(dir);
  for (const char* stale : {"engine.json", "summary.json", "trace.csv", "bus.pcap", "events.jsonl"}) fs::remove(dir / stale);

  // The served engine lives here; the in-process one in the controller. Either way the scenario
  // is checked (and resolved) before the controller starts.
  std::optional<emulator::Engine> engine;
  std::optional<emulator::Server> server;
  fs::path sock_dir;
  std::string listen;
  if (served) {
    char sock_dir_template[] = "/tmp/hil-run-XXXXXX";
    if (::mkdtemp(sock_dir_template) == nullptr) throw std::runtime_error("cannot create a socket directory in /tmp");
    sock_dir = sock_dir_template;
    listen = "unix:" + (sock_dir / "hil.sock").string();
    emulator::EngineOptions eo;
    eo.bus_timing = scenario.bus_timing;
    eo.pcap_path = dir / "bus.pcap";
    eo.events_path = dir / "events.jsonl";
    eo.trace_path = dir / "trace.csv";
    eo.on_event = emulator::log_event;
    engine.emplace(scenario, eo);
    server.emplace(*engine, emulator::ServerOptions{listen, std::chrono::microseconds(50)});
    write_file(dir / "scenario.toml", emulator::resolved_toml(engine->world().scenario()));
  } else {
    emulator::World check(scenario);
    write_file(dir / "scenario.toml", emulator::resolved_toml(check.scenario()));
  }

  // Wall-clock runs record how well this machine keeps time before the controller starts.
  std::optional<TimerProbe> probe;
  if (!virtual_time) probe = probe_timer(200, 1000);

  // Launch the controller with the bridge in its environment.
  std::vector<std::string> env_strings;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string kv = *e;
    bool drop = false;
    for (const char* k : {"LD_PRELOAD=", "HIL_CONNECT=", "LD_LIBRARY_PATH=", "HIL_SCENARIO=", "HIL_RUN_DIR=", "HIL_TIME=",
                          "HIL_BUS_TIMING="})
      drop = drop || kv.starts_with(k);
    if (!drop) env_strings.push_back(kv);
  }
  std::string preload = o.preload.string();
  if (const char* old = std::getenv("LD_PRELOAD"); old != nullptr && *old != '\0') preload += std::string(":") + old;
  env_strings.push_back("LD_PRELOAD=" + preload);
  env_strings.push_back("HIL_TIME=" + scenario.time_mode);
  if (served) {
    env_strings.push_back("HIL_CONNECT=" + listen);
  } else {
    env_strings.push_back("HIL_SCENARIO=" + fs::absolute(o.scenario).string());
    env_strings.push_back("HIL_RUN_DIR=" + dir.string());
    if (o.bus_timing != "scenario") env_strings.push_back("HIL_BUS_TIMING=" + o.bus_timing);
  }
  // The drop-in libnidaqmx.so.1 sits next to the preload; DAQmx controllers find it first.
  std::string library_path = o.preload.parent_path().string();
  if (const char* old = std::getenv("LD_LIBRARY_PATH"); old != nullptr && *old != '\0') library_path += std::string(":") + old;
  env_strings.push_back("LD_LIBRARY_PATH=" + library_path);
  std::vector<char*> envp, argv;
  for (auto& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  for (auto& a : command) argv.push_back(a.data());
  argv.push_back(nullptr);

  Stopper stopper;
  const auto wall_start = Clock::now();
  if (const int rc = ::posix_spawnp(&stopper.pid, argv[0], nullptr, nullptr, argv.data(), envp.data()); rc != 0) {
    std::cerr << fmt::format("hil run: cannot start {}: {}\n", command[0], std::strerror(rc));
    if (!sock_dir.empty()) fs::remove_all(sock_dir);
    return 2;
  }
  spdlog::info("controller {} started (pid {}) for {} s of {} time, {} engine", command[0], stopper.pid,
               scenario.duration_s, scenario.time_mode, served ? "served" : "in-process");

  const auto duration_wall = std::chrono::duration<double>(scenario.duration_s);
  // Virtual time runs as fast as the machine allows; a run that takes this long in wall time has
  // a controller that stopped calling the bridge (a busy loop, or blocked on real I/O).
  const auto watchdog = std::chrono::duration<double>(std::max(120.0, 20.0 * scenario.duration_s));
  int status = 0;
  bool exited = false;
  bool interrupted = false;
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
      if (!virtual_time && elapsed >= duration_wall) stopper.escalate(1, SIGINT, "stopped by hil (SIGINT)");
      if (virtual_time && elapsed >= watchdog)
        stopper.escalate(1, SIGINT, fmt::format("stopped by hil's watchdog after {:.0f} s of wall time (SIGINT)",
                                                watchdog.count()));
    }
    stopper.follow_up();
    return false;
  };
  struct sigaction sa {}, old_int{}, old_term{};
  sa.sa_handler = on_interrupt;
  sigemptyset(&sa.sa_mask);
  if (served) {
    server->set_tick_hook([&] { return poll_child(); });
    const int pidfd = static_cast<int>(::syscall(SYS_pidfd_open, stopper.pid, 0));
    if (pidfd >= 0) server->watch(pidfd);  // stop as soon as the controller exits
    server->run();
    if (pidfd >= 0) ::close(pidfd);
    interrupted = interrupted || server->interrupted();
  } else {
    g_interrupt = 0;
    ::sigaction(SIGINT, &sa, &old_int);
    ::sigaction(SIGTERM, &sa, &old_term);
    // Wake as soon as the controller exits (a pidfd is readable then), else every 20 ms.
    const int pidfd = static_cast<int>(::syscall(SYS_pidfd_open, stopper.pid, 0));
    while (!poll_child()) {
      if (pidfd >= 0) {
        pollfd p{pidfd, POLLIN, 0};
        ::poll(&p, 1, 20);
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
    }
    if (pidfd >= 0) ::close(pidfd);
    ::sigaction(SIGINT, &old_int, nullptr);
    ::sigaction(SIGTERM, &old_term, nullptr);
  }
  if (!exited) {
    // Interrupted (Ctrl-C or SIGTERM to hil): the controller got the same terminal signal or
    // gets one now; it has 2 s to stop (and, in-process, to write the run's files).
    if (stopper.stage == 0) stopper.how = "stopped by hil (run interrupted)";
    ::kill(stopper.pid, SIGINT);
    const auto deadline = Clock::now() + std::chrono::seconds(2);
    while (Clock::now() < deadline && !exited) {
      if (::waitpid(stopper.pid, &status, WNOHANG) == stopper.pid) exited = true;
      else std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (!exited) {
      ::kill(stopper.pid, SIGKILL);
      ::waitpid(stopper.pid, &status, 0);
      stopper.how = "killed by hil (SIGKILL)";
    }
  }
  const double wall_s = std::chrono::duration<double>(Clock::now() - wall_start).count();
  rusage self{}, children{};
  ::getrusage(RUSAGE_SELF, &self);
  ::getrusage(RUSAGE_CHILDREN, &children);
  if (virtual_time && WIFSIGNALED(status) && stopper.stage == 0) {
    const int sig = WTERMSIG(status);
    if (sig == SIGINT) stopper.how = "stopped by the bridge at the end of the run (SIGINT)";
    else if (sig == SIGTERM) stopper.how = "stopped by the bridge (SIGTERM after SIGINT was ignored)";
    else if (sig == SIGKILL) stopper.how = "killed by the bridge (SIGKILL)";
  }

  nlohmann::json extra{{"run_directory", dir.string()},
                       {"engine", served ? "served" : "in-process"},
                       {"wall_time_s", wall_s},
                       {"duration_s", scenario.duration_s},
                       {"interrupted", interrupted},
                       {"controller",
                        {{"command", command}, {"how", stopper.how}, {"status", describe_status(status)},
                         {"exit_code", WIFEXITED(status) ? WEXITSTATUS(status) : -1},
                         {"cpu_s", cpu_seconds(children)}}}};
  if (probe) extra["timer_baseline"] = probe_json(*probe);
  nlohmann::json summary;
  if (served) {
    extra["emulator_cpu_s"] = cpu_seconds(self);
    extra["emulator_cpu_percent"] = wall_s > 0 ? 100.0 * cpu_seconds(self) / wall_s : 0.0;
    summary = engine->summary(extra);
    engine.reset();  // flushes and closes the files
  } else {
    std::ifstream in(dir / "engine.json");
    nlohmann::json part = nlohmann::json::parse(in, nullptr, false);
    if (!in || part.is_discarded() || !part.is_object()) {
      summary = extra;
      summary["scenario"] = scenario.name;
      summary["passed"] = false;
      summary["engine_time_s"] = 0.0;
      summary["samples"] = 0;
      summary["assertions"] = nlohmann::json::array();
      summary["metrics"] = nlohmann::json::object();
      summary["error"] = fmt::format("the in-process engine wrote no results: the controller {} before the engine "
                                     "could finish (files in the run directory are complete up to then)",
                                     describe_status(status));
    } else {
      summary = part;
      summary.update(extra);
    }
    fs::remove(dir / "engine.json");
  }
  if (virtual_time && exited && stopper.stage == 0 && WIFEXITED(status) &&
      summary.value("engine_time_s", 0.0) >= scenario.duration_s - 1e-9)
    summary["controller"]["how"] = stopper.how = fmt::format(
        "stopped at the end of the run (the bridge's SIGINT at {} s of virtual time)", scenario.duration_s);
  if (summary.contains("engine_time_s") && wall_s > 0)
    summary["real_time_factor"] = summary["engine_time_s"].get<double>() / wall_s;
  write_file(dir / "summary.json", summary.dump(2) + "\n");
  if (!sock_dir.empty()) fs::remove_all(sock_dir);

  // One screen for the person who ran it.
  const double engine_s = summary.value("engine_time_s", 0.0);
  std::cout << fmt::format("\nhil run: {} ({:.2f} s of {} time in {:.2f} s wall{})\n", scenario.name, engine_s,
                           scenario.time_mode, wall_s,
                           virtual_time && wall_s > 0 ? fmt::format(", {:.0f}x real time", engine_s / wall_s) : "");
  std::cout << fmt::format("  controller: {} — {}, {}\n", fs::path(command[0]).filename().string(), stopper.how,
                           describe_status(status));
  if (summary.contains("error")) std::cout << "  error: " << summary["error"].get<std::string>() << "\n";
  const auto& m = summary["metrics"];
  if (m.contains("max_abs_tilt_deg")) {
    std::cout << fmt::format("  tilt: max |tilt| {:.2f} deg", m["max_abs_tilt_deg"].get<double>());
    if (m.contains("max_abs_tilt_after_settle_deg"))
      std::cout << fmt::format(", after {:.1f} s: max {:.2f} deg, RMS {:.2f} deg", m["settle_s"].get<double>(),
                               m["max_abs_tilt_after_settle_deg"].get<double>(),
                               m["rms_tilt_after_settle_deg"].get<double>());
    std::cout << (m["time_to_fall_s"].is_null() ? ", no fall event\n"
                                                 : fmt::format(", FELL at t = {:.2f} s\n", m["time_to_fall_s"].get<double>()));
  }
  if (const auto& p = summary["pacing"]; p.is_object() && p.contains("period_ms")) {
    std::cout << fmt::format("  loop: {} periods of {}: median {:.3f} ms, p99 {:.3f} ms, max {:.3f} ms, {} late\n",
                             p["loops"].get<std::size_t>(), p["loop_request"].get<std::string>(),
                             p["period_ms"]["p50"].get<double>(), p["period_ms"]["p99"].get<double>(),
                             p["period_ms"]["max"].get<double>(), p["late"].get<std::size_t>());
  }
  if (probe)
    std::cout << fmt::format("  timer baseline: {} sleeps of 1 ms woke {:.0f} µs late (median), {:.0f} µs (p99)\n",
                             probe->samples, probe->p50_us, probe->p99_us);
  for (const auto& a : summary["assertions"]) {
    std::cout << fmt::format("  {}  {}{}\n", a["passed"].get<bool>() ? "PASS" : "FAIL", a["name"].get<std::string>(),
                             a.contains("detail") ? " — " + a["detail"].get<std::string>() : "");
  }
  std::size_t events = 0;
  if (summary.contains("events"))
    for (const auto& [k, v] : summary["events"].items()) events += v.get<std::size_t>();
  std::cout << fmt::format("  {} trace samples, {} event(s); run directory: {}\n", summary.value("samples", std::size_t{0}),
                           events, dir.string());
  if (interrupted) {
    std::cout << "result: INTERRUPTED (files are complete up to the interruption)\n";
    return 130;
  }
  const bool passed = summary.value("passed", false);
  std::cout << "result: " << (passed ? "PASS" : "FAIL") << "\n";
  return passed ? 0 : 1;
}

}  // namespace hil::app
