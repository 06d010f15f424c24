// SPDX-License-Identifier: MIT
#include "apps/hil/run.hpp"

#include <signal.h>
#include <sys/resource.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <iostream>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "emulator/recorder.hpp"
#include "emulator/scenario.hpp"
#include "emulator/server/server.hpp"
#include "emulator/world.hpp"

extern char** environ;

namespace hil::app {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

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

/// Waits up to `timeout` for `pid`; true if it has ended (status stored).
bool wait_for(pid_t pid, std::chrono::milliseconds timeout, int& status) {
  const auto deadline = Clock::now() + timeout;
  while (Clock::now() < deadline) {
    if (::waitpid(pid, &status, WNOHANG) == pid) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) throw std::runtime_error(fmt::format("cannot write {}", path.string()));
}

}  // namespace

int run(const RunOptions& o) {
  emulator::Scenario scenario = emulator::load_scenario(o.scenario);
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

  emulator::World world(scenario);
  const fs::path dir = o.out.empty() ? fs::path("runs") / (scenario.name + "-" + timestamp()) : o.out;
  fs::create_directories(dir);
  char sock_dir_template[] = "/tmp/hil-run-XXXXXX";
  if (::mkdtemp(sock_dir_template) == nullptr) throw std::runtime_error("cannot create a socket directory in /tmp");
  const fs::path sock_dir = sock_dir_template;
  const fs::path socket = sock_dir / "hil.sock";

  emulator::ServerOptions so;
  so.listen = "unix:" + socket.string();
  so.bus_timing = o.bus_timing == "scenario" ? scenario.bus_timing : o.bus_timing == "on";
  so.pcap_path = dir / "bus.pcap";
  so.events_path = dir / "events.jsonl";
  emulator::Server server(world, so);
  emulator::Recorder recorder(world, dir / "trace.csv");
  write_file(dir / "scenario.toml", emulator::resolved_toml(world.scenario()));

  // Launch the controller with the bridge in its environment.
  std::vector<std::string> env_strings;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string kv = *e;
    if (kv.starts_with("LD_PRELOAD=") || kv.starts_with("HIL_CONNECT=") || kv.starts_with("LD_LIBRARY_PATH=")) continue;
    env_strings.push_back(kv);
  }
  std::string preload = o.preload.string();
  if (const char* old = std::getenv("LD_PRELOAD"); old != nullptr && *old != '\0') preload += std::string(":") + old;
  env_strings.push_back("LD_PRELOAD=" + preload);
  env_strings.push_back("HIL_CONNECT=" + so.listen);
  // The drop-in libnidaqmx.so.1 sits next to the preload; DAQmx controllers find it first.
  std::string library_path = o.preload.parent_path().string();
  if (const char* old = std::getenv("LD_LIBRARY_PATH"); old != nullptr && *old != '\0') library_path += std::string(":") + old;
  env_strings.push_back("LD_LIBRARY_PATH=" + library_path);
  std::vector<char*> envp, argv;
  for (auto& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  for (auto& a : command) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  const auto wall_start = Clock::now();
  if (const int rc = ::posix_spawnp(&pid, argv[0], nullptr, nullptr, argv.data(), envp.data()); rc != 0) {
    std::cerr << fmt::format("hil run: cannot start {}: {}\n", command[0], std::strerror(rc));
    fs::remove_all(sock_dir);
    return 2;
  }
  spdlog::info("controller {} started (pid {}) for {} s", command[0], pid, scenario.duration_s);

  int status = 0;
  bool exited = false;
  const auto duration = emulator::SimTime(static_cast<std::int64_t>(scenario.duration_s * 1e9));
  recorder.set_end(duration);
  auto last_flush = Clock::now();
  // At the end of the duration the controller gets SIGINT while the emulator keeps serving, so
  // its shutdown path (motors off) still reaches the devices; then SIGTERM, then SIGKILL.
  std::string how = "exited by itself";
  int stage = 0;
  Clock::time_point stage_since{};
  auto escalate = [&](int next, int sig, const char* text) {
    ::kill(pid, sig);
    stage = next;
    stage_since = Clock::now();
    how = text;
  };
  server.set_tick_hook([&] {
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      exited = true;
      return true;
    }
    if (Clock::now() - last_flush > std::chrono::milliseconds(500)) {
      recorder.flush();
      last_flush = Clock::now();
    }
    const auto waited = Clock::now() - stage_since;
    if (stage == 0 && world.now() >= duration) escalate(1, SIGINT, "stopped by hil (SIGINT)");
    else if (stage == 1 && waited > std::chrono::seconds(2))
      escalate(2, SIGTERM, "stopped by hil (SIGTERM after SIGINT was ignored)");
    else if (stage == 2 && waited > std::chrono::seconds(1)) escalate(3, SIGKILL, "killed by hil (SIGKILL)");
    return false;
  });
  server.run();
  const double wall_s = std::chrono::duration<double>(Clock::now() - wall_start).count();
  rusage self{};
  ::getrusage(RUSAGE_SELF, &self);  // the emulator's own CPU (server thread, World, recorder)
  const double cpu_s = static_cast<double>(self.ru_utime.tv_sec + self.ru_stime.tv_sec) +
                       static_cast<double>(self.ru_utime.tv_usec + self.ru_stime.tv_usec) * 1e-6;
  if (!exited) {
    // Interrupted (Ctrl-C or SIGTERM to hil): the controller got the same terminal signal or
    // gets one now; it has 2 s to stop before it is killed.
    if (stage == 0) how = "stopped by hil (run interrupted)";
    ::kill(pid, SIGINT);
    if (!wait_for(pid, std::chrono::seconds(2), status)) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      how = "killed by hil (SIGKILL)";
    }
  }
  recorder.flush();
  const bool interrupted = server.interrupted();
  nlohmann::json extra{{"run_directory", dir.string()},
                       {"wall_time_s", wall_s},
                       {"emulator_cpu_s", cpu_s},
                       {"emulator_cpu_percent", wall_s > 0 ? 100.0 * cpu_s / wall_s : 0.0},
                       {"duration_s", scenario.duration_s},
                       {"interrupted", interrupted},
                       {"controller",
                        {{"command", command}, {"how", how}, {"status", describe_status(status)},
                         {"exit_code", WIFEXITED(status) ? WEXITSTATUS(status) : -1}}}};
  const nlohmann::json summary = recorder.summary(extra);
  write_file(dir / "summary.json", summary.dump(2) + "\n");
  fs::remove_all(sock_dir);

  // One screen for the person who ran it.
  std::cout << fmt::format("\nhil run: {} ({:.2f} s of engine time in {:.2f} s wall)\n", scenario.name,
                           summary["engine_time_s"].get<double>(), wall_s);
  std::cout << fmt::format("  controller: {} — {}, {}\n", fs::path(command[0]).filename().string(), how,
                           describe_status(status));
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
  for (const auto& a : summary["assertions"]) {
    std::cout << fmt::format("  {}  {}{}\n", a["passed"].get<bool>() ? "PASS" : "FAIL", a["name"].get<std::string>(),
                             a.contains("detail") ? " — " + a["detail"].get<std::string>() : "");
  }
  std::cout << fmt::format("  {} trace samples, {} event(s); run directory: {}\n", summary["samples"].get<std::size_t>(),
                           world.events().size(), dir.string());
  if (interrupted) {
    std::cout << "result: INTERRUPTED (files are complete up to the interruption)\n";
    return 130;
  }
  const bool passed = summary["passed"].get<bool>();
  std::cout << "result: " << (passed ? "PASS" : "FAIL") << "\n";
  return passed ? 0 : 1;
}

}  // namespace hil::app
