// SPDX-License-Identifier: MIT
// `hil`: the command line. serve (emulator server), exec (run a program through the bridge),
// check (validate a scenario file), plant linearize.
#include <limits.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include <fmt/format.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "apps/hil/campaign.hpp"
#include "apps/hil/entry.hpp"
#include "apps/hil/inspect.hpp"
#include "apps/hil/margin.hpp"
#include "apps/hil/pcap_decode.hpp"
#include "apps/hil/provenance.hpp"
#include "apps/hil/report.hpp"
#include "apps/hil/run.hpp"
#include "apps/hil/serve.hpp"
#include "bridge/seccomp/supervisor.hpp"
#include "bridge/socket_transport.hpp"
#include "emulator/scenario.hpp"
#include "emulator/server/server.hpp"
#include "emulator/world.hpp"

namespace fs = std::filesystem;

namespace {

fs::path self_dir() {
  char buf[PATH_MAX];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n <= 0) return fs::current_path();
  buf[n] = '\0';
  return fs::path(buf).parent_path();
}

/// Where libhil_preload.so is: $HIL_PRELOAD, then an installed hil's private library folder
/// (docs/install.md), then ../lib and . next to this executable (a build tree).
fs::path find_preload() {
  if (const char* p = std::getenv("HIL_PRELOAD"); p != nullptr && *p != '\0') return p;
  const fs::path dir = self_dir();
  std::string looked;
  for (const fs::path& candidate :
       {dir / HIL_REL_PRIVATE_LIBDIR / "libhil_preload.so", dir / "../lib/libhil_preload.so",
        dir / "libhil_preload.so", dir / "../../lib/libhil_preload.so"}) {
    std::error_code ec;
    if (fs::exists(candidate, ec)) return fs::canonical(candidate);
    looked += (looked.empty() ? "" : ", ") + fs::weakly_canonical(candidate, ec).string();
  }
  throw std::runtime_error("cannot find the bridge library libhil_preload.so (looked for " +
                           looked + "); reinstall hil-bridge or set HIL_PRELOAD");
}

volatile sig_atomic_t g_exec_child = 0;

/// hil exec passes on a signal sent to it alone (kill, a supervisor); one from the terminal
/// (Ctrl-C: si_code SI_KERNEL) already reached the program in the same process group.
void forward_signal(int sig, siginfo_t* info, void*) {
  if (g_exec_child > 0 && info->si_code != SI_KERNEL) ::kill(g_exec_child, sig);
}

int exec_with_bridge(const std::string& connect, const std::vector<std::string>& command,
                     const std::string& bridge, double wait_s) {
  if (command.empty()) {
    std::cerr
        << "hil exec: no command given (usage: hil exec --connect unix:PATH -- CMD ARGS...)\n";
    return 2;
  }
  // The seccomp bridge (docs/seccomp.md) for what the preload cannot reach.
  const auto program = hil::app::find_program(command[0]);
  const bool use_seccomp =
      bridge == "seccomp" || (bridge == "auto" && program && hil::app::statically_linked(*program));
  std::optional<hil::bridge::seccomp::Supervisor> supervisor;
  int handover[2] = {-1, -1};
  if (use_seccomp) {
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, handover) != 0) {
      std::cerr << fmt::format("hil exec: socketpair: {}\n", std::strerror(errno));
      return 2;
    }
  }
  const fs::path preload = find_preload();
  std::string ld = preload.string();
  if (const char* old = std::getenv("LD_PRELOAD"); old != nullptr && *old != '\0')
    ld += std::string(":") + old;
  ::setenv("HIL_CONNECT", connect.c_str(), 1);
  // hil exec watches the program: its connection tells the engine the program started and how it
  // ended (a served run's verdict judges a controller that crashed or exited 3, not just that it
  // left). It also asks how the engine keeps time: a virtual-time engine serves the clocks too.
  hil::bridge::SocketTransport watch(connect);
  std::string error;
  // Unreachable: the program runs anyway and its bridge reports it on first use. With --wait,
  // connecting is retried until the engine listens or the time is up.
  // A refusal (EACCES: the server's token) is final: retrying would only count as attempts.
  int connected = watch.connect(error);
  for (const auto give_up = std::chrono::steady_clock::now() +
                            std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                std::chrono::duration<double>(wait_s));
       connected != 0 && connected != EACCES && std::chrono::steady_clock::now() < give_up;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    connected = watch.connect(error);
  }
  const bool watching = connected == 0;
  if (connected == EACCES) {
    std::cerr << "hil exec: " << error << "\n";
    return 2;
  }
  if (!watching && wait_s > 0) {
    std::cerr << fmt::format("hil exec: the engine at {} did not answer in {} s (--wait): {}\n",
                             connect, wait_s, error);
    return 2;
  }
  if (watching)
    ::setenv(
        "HIL_TIME",
        watch.hello()->time.mode == hil::protocol::wire::TimeConfig::kVirtual ? "virtual" : "wall",
        1);
  // The seccomp bridge keeps the engine's time: a virtual-time engine's clock is served too.
  if (use_seccomp)
    supervisor.emplace(
        connect, watching && watch.hello()->time.mode == hil::protocol::wire::TimeConfig::kVirtual);
  // The drop-in libnidaqmx.so.1 is in the preload's folder: DAQmx programs find it first.
  std::string library_path = preload.parent_path().string();
  if (const char* old = std::getenv("LD_LIBRARY_PATH"); old != nullptr && *old != '\0')
    library_path += std::string(":") + old;
  ::setenv("LD_LIBRARY_PATH", library_path.c_str(), 1);
  std::vector<char*> argv;
  for (const auto& a : command) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  // Under the seccomp bridge the program is exec'd by its path (execvp tries names of its own
  // making), with these very arguments: the one exec the filter lets through in virtual time.
  const std::string program_path = program ? program->string() : command[0];
  if (supervisor) supervisor->allow_first_exec(program_path.c_str(), argv.data(), environ);
  // false: the engine was there at the start and is not now.
  auto note = [&](const char* kind, nlohmann::json detail) {
    if (!watching) return true;
    hil::protocol::wire::Frame request{
        1, hil::protocol::wire::Note{hil::protocol::wire::kServerClock, kind, detail.dump()}};
    hil::protocol::wire::Frame reply;
    std::string e;
    if (watch.call(request, reply, std::chrono::milliseconds(5000), e) == 0) return true;
    std::cerr << fmt::format("hil exec: could not tell the engine how {} ended: {}\n", command[0],
                             e);
    return false;
  };
  const pid_t child = ::fork();
  if (child < 0) {
    std::cerr << fmt::format("hil exec: fork: {}\n", std::strerror(errno));
    return 2;
  }
  if (child == 0) {
    if (!use_seccomp) ::setenv("LD_PRELOAD", ld.c_str(), 1);
    ::signal(SIGPIPE, SIG_DFL);  // (hil ignores it; the program gets the default)
    if (supervisor) {
      if (const int e = supervisor->install_in_child(handover[1]); e != 0) {
        std::cerr << fmt::format("hil exec: cannot install the seccomp bridge's filter: {}\n",
                                 std::strerror(e));
        ::_exit(127);
      }
    }
    if (supervisor)
      ::execve(program_path.c_str(), argv.data(), environ);
    else
      ::execvp(argv[0], argv.data());
    std::cerr << fmt::format("hil exec: cannot run {}: {}\n", command[0], std::strerror(errno));
    ::_exit(127);
  }
  g_exec_child = child;
  if (supervisor) {
    ::close(handover[1]);
    std::string error;
    const bool started =
        supervisor->after_exec(child, error) && supervisor->start(handover[0], error);
    ::close(handover[0]);
    if (!started) {
      ::kill(child, SIGKILL);
      ::waitpid(child, nullptr, 0);
      std::cerr << "hil exec: the seccomp bridge: " << error << "\n";
      return 2;
    }
  }
  struct sigaction sa {};
  sa.sa_sigaction = forward_signal;
  sa.sa_flags = SA_SIGINFO | SA_RESTART;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGUSR1, SIGUSR2})
    ::sigaction(sig, &sa, nullptr);
  note("client_start", {{"pid", child}, {"program", command[0]}});
  // A wall-time run with a duration (hil serve --run-dir): hil exec stops its program at the
  // run's end as hil run does — SIGINT, SIGTERM 2 s and SIGKILL 3 s later — so the verdict
  // judges its shutdown (virtual time: the program's bridge does it at the run's virtual end).
  using Clock = std::chrono::steady_clock;
  std::optional<Clock::time_point> end_at;
  if (watching && watch.hello()->time.mode == hil::protocol::wire::TimeConfig::kWallClock &&
      watch.hello()->time.duration_ns > watch.hello()->time.now_ns)
    end_at = Clock::now() +
             std::chrono::nanoseconds(watch.hello()->time.duration_ns - watch.hello()->time.now_ns);
  const int pidfd = end_at ? hil::app::pidfd_open(child) : -1;
  constexpr int kStops[] = {SIGINT, SIGTERM, SIGKILL};
  constexpr std::chrono::seconds kAfter[] = {std::chrono::seconds(0), std::chrono::seconds(2),
                                             std::chrono::seconds(3)};
  int sent = 0;
  int status = 0;
  for (;;) {
    if (pidfd >= 0) {
      while (sent < 3 && Clock::now() >= *end_at + kAfter[sent]) ::kill(child, kStops[sent++]);
      const auto wait =
          sent < 3
              ? std::chrono::ceil<std::chrono::milliseconds>(*end_at + kAfter[sent] - Clock::now())
              : std::chrono::milliseconds(-1);
      pollfd p{pidfd, POLLIN, 0};
      if (::poll(&p, 1,
                 static_cast<int>(std::max<std::int64_t>(wait.count(), sent < 3 ? 0 : -1))) == 0)
        continue;
    }
    const pid_t r = ::waitpid(child, &status, pidfd >= 0 ? WNOHANG : 0);
    if (r == child) break;
    if (r < 0 && errno != EINTR) break;
  }
  if (pidfd >= 0) ::close(pidfd);
  if (supervisor) {
    supervisor->stop();
    if (const auto r = supervisor->report(); !r.error.empty() || !r.refused.empty()) {
      // The program's device calls were not served as asked: not the program's result.
      std::cerr << "hil exec: the seccomp bridge "
                << (r.error.empty() ? "refused: " + r.refused : "failed: " + r.error) << "\n";
      note("client_exit", {{"pid", child}, {"program", command[0]}, {"exit_code", 3}});
      return 3;
    }
  }
  nlohmann::json end{{"pid", child}, {"program", command[0]}};
  if (WIFSIGNALED(status)) {
    const char* abbrev = ::sigabbrev_np(WTERMSIG(status));
    end["signal"] = std::string("SIG") + (abbrev != nullptr ? abbrev : "?");
  } else {
    end["exit_code"] = WEXITSTATUS(status);
  }
  const bool told = note("client_exit", end);
  if (!told && WIFEXITED(status) && WEXITSTATUS(status) == 0) {
    // The engine went away while the program ran: its calls after that failed, so its success
    // says nothing about the rig (docs/serve.md).
    std::cerr << fmt::format(
        "hil exec: the engine at {} was lost while {} ran: its exit status 0 does not say the "
        "rig was served; exiting 3\n",
        connect, command[0]);
    return 3;
  }
  if (WIFSIGNALED(status)) {
    // End as the program did, so a caller (a shell, a campaign) sees the same.
    const int sig = WTERMSIG(status);
    ::signal(sig, SIG_DFL);
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, sig);
    ::sigprocmask(SIG_UNBLOCK, &set, nullptr);
    ::raise(sig);
    return 128 + sig;
  }
  return WEXITSTATUS(status);
}

/// `--set KEY=VALUE` on a command that reads a scenario (one help text, one grammar).
void add_sets(CLI::App* command, std::vector<std::string>& sets) {
  // One value per --set: a vector option would otherwise take `--` as the end of its values and
  // parse the controller's own flags after it as hil's.
  command
      ->add_option("--set", sets,
                   "override a scenario key: KEY=VALUE, VALUE in TOML syntax (repeatable; e.g. "
                   "plant.params.initial_tilt_deg=5, device.md25.options.x=1, "
                   "fault[NAME].delay_ms=2; docs/scenarios.md)")
      ->expected(1)
      ->allow_extra_args(false)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
}

/// A scenario argument that is not a file but names one of an installed hil's scenarios (`hil run
/// balance_robot` or `balance_robot.toml`): that file. Anything else is left as it is, for the
/// loader to report.
std::string installed_scenario(std::string& arg) {
  std::error_code ec;
  if (arg.empty() || arg.find('/') != std::string::npos || fs::exists(arg, ec)) return {};
  if (const auto share = hil::app::installed_share_dir(self_dir())) {
    for (const std::string& name : {arg, arg + ".toml"}) {
      const fs::path candidate = *share / "scenarios" / name;
      if (fs::is_regular_file(candidate, ec)) {
        arg = candidate.string();
        break;
      }
    }
  }
  return {};
}

/// The scenario argument of run, serve, check, signals and margin.
template <typename Path>
CLI::Option* add_scenario(CLI::App* command, Path& path) {
  return command
      ->add_option("scenario", path, "scenario TOML file (or an installed scenario's name)")
      ->required()
      ->transform(CLI::Validator(installed_scenario, "", ""));
}

hil::emulator::Scenario load_with_sets(const std::string& path,
                                       const std::vector<std::string>& sets) {
  hil::emulator::ScenarioOverrides overrides;
  overrides.sets = sets;
  return hil::emulator::load_scenario(path, overrides);
}

}  // namespace

int hil::app::hil_main(int argc, char** argv) {
  // A reader of hil's output that goes away (hil run … | head) must not turn the run's verdict
  // into SIGPIPE's exit status: writes then fail instead.
  ::signal(SIGPIPE, SIG_IGN);
  CLI::App app{"hil-bridge: run unchanged controller binaries against emulated devices"};
  app.require_subcommand(1);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));

  hil::app::ServeOptions serve_options;
  auto* serve = app.add_subcommand("serve", "serve a scenario's emulated devices on a socket");
  add_scenario(serve, serve_options.scenario);
  serve->add_option("--listen", serve_options.listen, "unix:PATH or tcp:HOST:PORT")->required();
  serve->add_option("--token-file", serve_options.token_file,
                    "TCP: the token clients must give (default ~/.config/hil-bridge/token, made "
                    "if missing, mode 0600; docs/serve.md)");
  serve->add_flag("--insecure", serve_options.insecure,
                  "TCP on a loopback address without a token");
  serve->add_option("--pcap", serve_options.pcap,
                    "write every I2C message to this pcapng file (LINKTYPE_I2C_LINUX)");
  serve->add_option("--events", serve_options.events,
                    "write device events to this JSON-lines file");
  serve
      ->add_option("--bus-timing", serve_options.bus_timing,
                   "hold replies for the modelled bus time")
      ->check(CLI::IsMember({"on", "off", "scenario"}));
  serve
      ->add_option("--time", serve_options.time,
                   "wall or virtual (default: the scenario's [time] mode)")
      ->check(CLI::IsMember({"wall", "virtual", "scenario"}));
  serve->add_option("--trace", serve_options.trace,
                    "write the scenario's trace (trace.csv format) to this file");
  serve
      ->add_option(
          "--poll-after-reply-us", serve_options.poll_after_reply_us,
          "after a reply, poll this long for the client's next request before sleeping (0: off)")
      ->check(CLI::Range(0, 10'000));
  serve->add_option(
      "--run-dir", serve_options.run_dir,
      "make this a run: write the run directory and a verdict when the last client leaves or the "
      "duration is reached");
  serve->add_flag("--force", serve_options.force,
                  "with --run-dir: replace the run files of a directory that holds a run");
  serve
      ->add_option("--max-connections", serve_options.max_connections,
                   "connections served at once; more get an error and are closed")
      ->check(CLI::Range(1, 4096));
  serve
      ->add_option(
          "--owner-timeout-s", serve_options.owner_timeout_s,
          "virtual time: the clock's owner loses it after this long without a request (0: never)")
      ->check(CLI::Range(0.0, 1e6));
  serve
      ->add_option("--client-wait-s", serve_options.client_wait_s,
                   "with --run-dir: end the run (no_client) if no client has connected after this "
                   "many seconds of "
                   "wall time (0: wait for ever)")
      ->check(CLI::Range(0.0, 1e6));
  serve->add_option("--socket-mode", serve_options.socket_mode,
                    "mode of a unix socket (octal; default 0600)");
  serve->add_option("--live", serve_options.live,
                    "serve a live view on [HOST:]PORT (Foxglove WebSocket; host default "
                    "127.0.0.1); needs --run-dir or --trace");
  serve
      ->add_option("--pace", serve_options.pace,
                   "virtual time: the clients run at most this many times real time")
      ->check(CLI::Range(1e-3, 1e6));
  add_sets(serve, serve_options.sets);
  double serve_duration = 0;
  auto* duration_option = serve
                              ->add_option("--duration", serve_duration,
                                           "end the run after this many seconds "
                                           "(default with --run-dir: [run] duration_s)")
                              ->check(CLI::Range(0.001, 1e6));

  std::string connect;
  std::vector<std::string> command;
  auto* exec = app.add_subcommand(
      "exec", "run a program with /dev/i2c-N and NI-DAQmx served by an emulator");
  exec->add_option("--connect", connect, "unix:PATH or tcp:HOST:PORT of `hil serve`")->required();
  exec->add_option("command", command, "program and arguments (after --)")->required();
  std::string exec_bridge = "auto";
  double exec_wait_s = 0.0;
  exec->add_option("--wait", exec_wait_s,
                   "wait up to this many seconds for the engine to accept a connection before "
                   "starting the program (a container started before its emulator)")
      ->check(CLI::Range(0.0, 3600.0));
  exec->add_option("--bridge", exec_bridge,
                   "preload (LD_PRELOAD), seccomp (static and raw-syscall programs, wall-clock "
                   "time; docs/seccomp.md) or auto (seccomp for a statically linked program)")
      ->check(CLI::IsMember({"auto", "preload", "seccomp"}));

  hil::app::RunOptions run_options;
  std::string out_dir, run_bus_timing = "scenario";
  std::vector<std::string> run_command;
  auto* run =
      app.add_subcommand("run", "run a controller against a scenario and write a run directory");
  add_scenario(run, run_options.scenario);
  run->add_option("command", run_command,
                  "controller and arguments (after --); default: the scenario's [run] command");
  run->add_option("--out", out_dir,
                  "run directory (default runs/<scenario>-<time>[-N], always a new one)");
  run->add_flag("--force", run_options.force,
                "with --out: replace the run files of a directory that holds a run");
  run->add_option("--bus-timing", run_bus_timing, "hold replies for the modelled bus time")
      ->check(CLI::IsMember({"on", "off", "scenario"}));
  run->add_option("--time", run_options.time,
                  "wall or virtual (default: the scenario's [time] mode)")
      ->check(CLI::IsMember({"wall", "virtual", "scenario"}));
  run->add_option("--replay-faults", run_options.replay_faults,
                  "apply this faults.jsonl (of an earlier run) instead of the faults' random "
                  "streams");
  run->add_option("--engine", run_options.engine,
                  "in-process (the World inside the controller's process, no IPC) or served (a hil "
                  "serve socket)")
      ->check(CLI::IsMember({"in-process", "served"}));
  run->add_option("--bridge", run_options.bridge,
                  "how the controller reaches the devices: preload (LD_PRELOAD), seccomp (static "
                  "and raw-syscall programs, wall-clock time; docs/seccomp.md) or auto (the "
                  "preload; seccomp for a statically linked program)")
      ->check(CLI::IsMember({"auto", "preload", "seccomp"}));
  add_sets(run, run_options.sets);
  bool run_report = false;
  std::vector<std::string> run_plots;
  run->add_flag("--report", run_report,
                "write report.html into the run directory at the end (hil report)");
  run->add_option("--plot", run_plots,
                  "with --report: also plot these trace columns (COL[,COL...]; repeatable)");
  run->add_option("--live", run_options.live,
                  "serve a live view on [HOST:]PORT (Foxglove WebSocket; host default 127.0.0.1) "
                  "while the run goes; implies --engine served");
  run->add_option("--live-wait", run_options.live_wait_s,
                  "with --live: wait up to this many seconds for a viewer to subscribe before the "
                  "controller starts")
      ->check(CLI::Range(0.0, 86400.0));
  run->add_option("--pace", run_options.pace,
                  "virtual time: run at most this many times real time (1.0: as fast as the real "
                  "rig), so a person can watch")
      ->check(CLI::Range(1e-3, 1e6));

  hil::app::ReportOptions report_options;
  std::vector<std::string> report_plots;
  auto* report = app.add_subcommand(
      "report", "write report.html of a run directory: verdict, plots, loop periods, bus");
  report->add_option("run_dir", report_options.run_dir, "run directory")->required();
  report->add_option("--plot", report_plots,
                     "also plot these trace columns together (COL[,COL...]; repeatable)");
  report->add_option("--out", report_options.out, "where to write (default RUN_DIR/report.html)");

  std::string check_path;
  std::vector<std::string> check_sets, signals_sets;
  auto* check =
      app.add_subcommand("check", "load a scenario: its first error, or what it resolves to");
  add_scenario(check, check_path);
  add_sets(check, check_sets);

  std::string signals_path;
  bool signals_as_json = false;
  auto* signals = app.add_subcommand(
      "signals", "every signal (with unit) and event kind a scenario can produce");
  add_scenario(signals, signals_path);
  signals->add_flag("--json", signals_as_json, "as one JSON object");
  add_sets(signals, signals_sets);

  std::string types_only;
  bool types_as_json = false, types_as_markdown = false;
  auto* types = app.add_subcommand(
      "types", "every device and plant type: options, parameters, ports, defaults, ranges, units");
  types->add_option("type", types_only, "only this type (md25, maglev, ...)");
  types->add_flag("--json", types_as_json, "as one JSON object");
  types->add_flag("--markdown", types_as_markdown, "as docs/types.md");

  std::string plant_name;
  std::vector<std::string> plant_sets;
  auto* plant = app.add_subcommand("plant", "inspect a plant model");
  plant->require_subcommand(1);
  auto* linearize = plant->add_subcommand(
      "linearize", "A, B, C, D and eigenvalues at the operating point, as JSON");
  linearize->add_option("name", plant_name, "plant type (balance_robot, double_pendulum, ...)")
      ->required();
  linearize->add_option("--set", plant_sets, "override a parameter: key=value (repeatable)")
      ->expected(1)
      ->allow_extra_args(false)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);

  hil::app::MarginOptions margin_options;
  auto* margin = app.add_subcommand("margin", "measure a stability margin of the controller");
  margin->require_subcommand(1);
  auto* margin_delay = margin->add_subcommand(
      "delay", "the delay margin: bisection on an injected transport delay, each probe a run");
  add_scenario(margin_delay, margin_options.scenario);
  margin_delay->add_option("command", margin_options.command,
                           "controller and arguments (after --); default: the scenario's");
  margin_delay->add_option("--at", margin_options.at, "where the delay goes")
      ->check(CLI::IsMember({"actuator", "sensor"}));
  margin_delay->add_option(
      "--signal", margin_options.signal,
      "the plant input or output delayed (default: the only wired one; all: every wired one "
      "on that side)");
  margin_delay->add_option("--judge", margin_options.judge,
                           "the trace column judged for growth (default: the delayed signal)");
  margin_delay->add_option("--max-ms", margin_options.max_ms, "the largest delay tried")
      ->check(CLI::PositiveNumber);
  margin_delay
      ->add_option("--resolution-ms", margin_options.resolution_ms,
                   "stop when the bracket is this narrow")
      ->check(CLI::PositiveNumber);
  margin_delay->add_option("--out", margin_options.out,
                           "directory for the probes' runs and margin.json");
  margin_delay->add_flag("--json", margin_options.json, "print the result as JSON");
  add_sets(margin_delay, margin_options.sets);

  hil::app::CampaignOptions campaign_options;
  std::filesystem::path report_dir;
  auto* campaign =
      app.add_subcommand("campaign",
                         "many runs of a plan: sweeps, Monte Carlo, scenarios x controllers "
                         "(docs/campaigns.md)");
  campaign->require_subcommand(1);
  auto* c_list = campaign->add_subcommand("list", "the plan's numbered runs and what each sets");
  auto* c_run = campaign->add_subcommand(
      "run", "execute the plan's runs (or one chunk of them); runs already complete are skipped");
  auto* c_export = campaign->add_subcommand(
      "export",
      "write the submit script of a Slurm array, a Kubernetes Indexed Job or GNU "
      "parallel");
  auto* c_report = campaign->add_subcommand(
      "report", "aggregate a campaign directory: pass rates, percentiles, worst runs");
  long long c_index = 0, c_count = 0, c_chunk = 0;
  for (auto* c : {c_list, c_run, c_export})
    c->add_option("plan", campaign_options.plan, "campaign plan TOML file")->required();
  c_list->add_flag("--json", campaign_options.json, "one JSON object per run");
  for (auto* c : {c_run, c_export})
    c->add_option("--out", campaign_options.out,
                  "the campaign directory (default campaigns/<name>)");
  c_run->add_option("--jobs", campaign_options.jobs, "runs at once (default: every core)")
      ->check(CLI::Range(1, 4096));
  auto* index_option = c_run->add_option(
      "--index", c_index,
      "run chunk I (default with --chunk/--count: SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX or "
      "PARALLEL_SEQ-1)");
  auto* count_option =
      c_run->add_option("--count", c_count, "the plan is cut into this many chunks");
  auto* chunk_option = c_run->add_option("--chunk", c_chunk, "runs per chunk");
  auto* export_chunk = c_export->add_option(
      "--chunk", c_chunk, "runs per array task / pod (default: at most 100 tasks)");
  c_export->add_option("--jobs", campaign_options.jobs, "runs at once in each task (cores)")
      ->check(CLI::Range(1, 4096));
  bool to_slurm = false, to_k8s = false, to_parallel = false;
  auto* slurm_flag = c_export->add_flag("--slurm", to_slurm, "an sbatch --array script");
  auto* k8s_flag = c_export->add_flag("--k8s", to_k8s, "a Kubernetes Indexed Job manifest");
  auto* parallel_flag =
      c_export->add_flag("--parallel", to_parallel, "a GNU parallel command line");
  slurm_flag->excludes(k8s_flag)->excludes(parallel_flag);
  k8s_flag->excludes(parallel_flag);
  c_export
      ->add_option("--throttle", campaign_options.throttle,
                   "slurm: at most this many array tasks at once (%N)")
      ->check(CLI::Range(0, 1'000'000));
  c_export->add_option("--image", campaign_options.image, "k8s: the container image with hil");
  c_export->add_option("--claim", campaign_options.claim,
                       "k8s: the PersistentVolumeClaim of the shared filesystem");
  c_export->add_option("--mount", campaign_options.mount,
                       "k8s: where the claim is mounted (default: the campaign directory's "
                       "parent)");
  c_export
      ->add_option("--parallelism", campaign_options.parallelism,
                   "k8s: pods at once; parallel: jobs at once")
      ->check(CLI::Range(0, 100'000));
  c_report->add_option("dir", report_dir, "campaign directory")->required();
  c_report->add_flag("--json", campaign_options.json, "print the report as JSON");
  bool campaign_html = false;
  c_report->add_flag("--html", campaign_html,
                     "also write DIR/report.html (pass rates, heat maps, metrics against each "
                     "parameter, ECDFs) and the worst runs' report.html");
  double fail_below = 1.0;
  c_report
      ->add_option("--fail-below", fail_below,
                   "along a swept axis, a point fails when its pass rate is below this (default 1: "
                   "any failing run)")
      ->check(CLI::Range(0.0, 1.0));

  hil::app::PcapDecodeOptions pcap_options;
  auto* pcap = app.add_subcommand("pcap", "read a run's bus.pcapng");
  pcap->require_subcommand(1);
  auto* pcap_decode = pcap->add_subcommand(
      "decode", "every message with its device, registers and values, one line each");
  pcap_decode->add_option("file", pcap_options.file, "bus.pcapng of a run")->required();
  auto* pcap_devices = pcap_decode->add_option(
      "--devices", pcap_options.devices,
      "what answers where, \"BUS:0xADDRESS=TYPE ...\" (default: the map the file carries)");
  pcap_decode
      ->add_option("--scenario", pcap_options.scenario, "take the devices from this scenario")
      ->excludes(pcap_devices);
  auto* pcap_lua = pcap->add_subcommand(
      "lua-tables", "the register tables tools/wireshark/hil_i2c.lua holds (generated)");

  app.set_version_flag("--version", hil::app::version_line());

  std::function<int(int, char**)> dispatch;
  // A campaign's runs are made by workers forked from its executor, many runs each: each run
  // parses its `hil run` arguments with this very CLI, built once in the executor, instead of
  // building it again (about 1.4 ms a run; bench/campaign_bench.py). What the options are bound
  // to is put back to its defaults first: CLI11 leaves alone what a command line does not give,
  // and an option of one run (a controller command, a --set) must not carry over to the next.
  const auto run_defaults = std::make_tuple(log_level, run_options, out_dir, run_bus_timing,
                                            run_command, run_report, run_plots);
  campaign_options.run_here = [&, run_defaults](int ac, char** av) {
    std::tie(log_level, run_options, out_dir, run_bus_timing, run_command, run_report, run_plots) =
        run_defaults;
    app.clear();
    return dispatch(ac, av);
  };
  dispatch = [&](int argc, char** argv) -> int {
    CLI11_PARSE(app, argc, argv);

    spdlog::drop("hil");  // a campaign's forked run calls this again in the executor's copy
    auto logger = spdlog::stderr_color_mt("hil");
    spdlog::set_default_logger(logger);
    spdlog::set_level(spdlog::level::from_str(log_level));
    spdlog::set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");

    try {
      if (*exec) return exec_with_bridge(connect, command, exec_bridge, exec_wait_s);
      if (*run) {
        run_options.command = run_command;
        run_options.out = out_dir;
        run_options.bus_timing = run_bus_timing;
        run_options.preload = find_preload();
        run_options.bin_dir = hil::app::controller_dir(self_dir());
        // The live view needs the engine in hil run's process (the in-process one lives inside the
        // controller): --live chooses it unless --engine says otherwise (then run() refuses).
        if (!run_options.live.empty() && run->count("--engine") == 0) run_options.engine = "served";
        if (run->count("--live") > 0 && run_options.live.empty())
          throw std::invalid_argument("run: --live needs [HOST:]PORT (e.g. --live 8765)");
        if (run->count("--live-wait") > 0 && run_options.live.empty())
          throw std::invalid_argument("run: --live-wait goes with --live");
        if (!run_plots.empty() && !run_report)
          throw std::invalid_argument("run: --plot goes with --report");
        if (run_report) {
          run_options.report_plots = hil::app::plot_columns(run_plots);
          run_options.report = [&](const fs::path& dir, fs::path& written) -> std::string {
            hil::app::ReportOptions r;
            r.run_dir = dir;
            r.plots = run_options.report_plots;
            r.dir_locked = true;  // hil run holds it
            try {
              std::vector<std::string> notes;
              written = hil::app::write_run_report(r, hil::app::built_in_report_assets(), notes);
              for (const std::string& n : notes) std::cerr << "hil report: note: " << n << "\n";
              return "";
            } catch (const std::exception& e) {
              std::cerr << "hil report: " << e.what() << "\n";
              return e.what();
            }
          };
        }
        return hil::app::run(run_options);
      }
      if (*report) {
        report_options.plots = hil::app::plot_columns(report_plots);
        return hil::app::report_command(report_options, hil::app::built_in_report_assets());
      }
      if (*margin_delay) {
        margin_options.self = self_dir() / "hil";
        return hil::app::margin_delay(margin_options);
      }
      if (*pcap_decode) return hil::app::pcap_decode(pcap_options);
      if (*pcap_lua) {
        pcap_options.lua_tables = true;
        return hil::app::pcap_decode(pcap_options);
      }
      if (*linearize) {
        hil::emulator::Options params = hil::emulator::options_from_assignments(plant_sets);
        const auto model = hil::emulator::make_plant(plant_name, params);
        const auto lin = hil::emulator::linearize_plant(*model, plant_name);
        nlohmann::json j;
        j["plant"] = plant_name;
        j["states"] = lin.states;
        j["inputs"] = lin.inputs;
        j["outputs"] = lin.outputs;
        j["x0"] = lin.x0;
        j["u0"] = lin.u0;
        j["A"] = lin.A;
        j["B"] = lin.B;
        j["C"] = lin.C;
        j["D"] = lin.D;
        nlohmann::json ev = nlohmann::json::array();
        for (const auto& [re, im] : lin.eigenvalues) ev.push_back({re, im});
        j["eigenvalues"] = ev;
        std::cout << j.dump() << "\n";
        return 0;
      }
      if (*check) {
        const hil::emulator::World world(load_with_sets(check_path, check_sets));
        std::cout << hil::app::describe_scenario(world);
        return 0;
      }
      if (*signals) {
        const hil::emulator::World world(load_with_sets(signals_path, signals_sets));
        if (signals_as_json)
          std::cout << hil::app::signals_json(world).dump(2) << "\n";
        else
          std::cout << hil::app::signals_text(world);
        return 0;
      }
      if (*types) {
        const nlohmann::json j = hil::app::types_json(types_only);
        if (types_as_json)
          std::cout << j.dump(2) << "\n";
        else if (types_as_markdown)
          std::cout << hil::app::types_markdown(j);
        else
          std::cout << hil::app::types_text(j);
        return 0;
      }
      if (*campaign) {
        campaign_options.self = self_dir() / "hil";
        if (*index_option) campaign_options.index = c_index;
        if (*count_option) campaign_options.count = c_count;
        if (*chunk_option || *export_chunk) campaign_options.chunk = c_chunk;
        if (*c_list) return hil::app::campaign_list(campaign_options);
        if (*c_run) return hil::app::campaign_run(campaign_options);
        if (*c_report)
          return hil::app::campaign_report_command(report_dir, campaign_options.json, fail_below,
                                                   campaign_html);
        if (!*slurm_flag && !*k8s_flag && !*parallel_flag)
          throw std::invalid_argument("campaign export: give --slurm, --k8s or --parallel");
        campaign_options.engine = *slurm_flag ? "slurm" : *k8s_flag ? "k8s" : "parallel";
        return hil::app::campaign_export(campaign_options);
      }
      if (*serve) {
        if (*duration_option) serve_options.duration_s = serve_duration;
        if (serve->count("--live") > 0 && serve_options.live.empty())
          throw std::invalid_argument("serve: --live needs [HOST:]PORT (e.g. --live 8765)");
        return hil::app::serve(serve_options);
      }
    } catch (const hil::emulator::ScenarioError& e) {
      std::cerr << "hil: " << e.what() << "\n";
      return 2;  // invalid input (docs/verdict.md exit codes)
    } catch (const std::invalid_argument& e) {
      std::cerr << "hil: " << e.what() << "\n";
      return 2;
    } catch (const std::exception& e) {
      std::cerr << "hil: " << e.what() << "\n";
      return 3;
    }
    return 0;
  };
  return dispatch(argc, argv);
}

int main(int argc, char** argv) { return hil::app::hil_main(argc, argv); }
