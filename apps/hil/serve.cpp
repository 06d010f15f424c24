// SPDX-License-Identifier: MIT
#include "apps/hil/serve.hpp"

#include <fcntl.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <optional>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "apps/hil/provenance.hpp"
#include "apps/hil/run.hpp"
#include "apps/hil/run_dir.hpp"
#include "apps/hil/verdict.hpp"
#include "emulator/engine.hpp"
#include "emulator/scenario.hpp"
#include "emulator/server/live_server.hpp"
#include "emulator/server/server.hpp"
#include "emulator/world.hpp"

namespace hil::app {

namespace fs = std::filesystem;

namespace {

/// The host of "tcp:HOST:PORT" is this machine's loopback.
bool loopback(const std::string& listen) {
  std::string host = listen.substr(4, listen.rfind(':') - 4);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  return host == "localhost" || host == "::1" || host.starts_with("127.");
}

}  // namespace

std::string serve_token(fs::path file, fs::path& used) {
  if (file.empty()) {
    const char* config = std::getenv("XDG_CONFIG_HOME");
    const char* home = std::getenv("HOME");
    const fs::path base = config != nullptr && *config != '\0' ? fs::path(config)
                          : home != nullptr && *home != '\0'   ? fs::path(home) / ".config"
                                                               : fs::path("/tmp");
    file = base / "hil-bridge" / "token";
  }
  used = file;
  struct stat st {};
  if (::stat(file.c_str(), &st) != 0) {
    if (errno != ENOENT)
      throw std::invalid_argument(
          fmt::format("token file {}: {}", file.string(), std::strerror(errno)));
    std::error_code ec;
    fs::create_directories(file.parent_path(), ec);
    unsigned char raw[32];
    if (::getrandom(raw, sizeof raw, 0) != static_cast<ssize_t>(sizeof raw))
      throw std::invalid_argument(std::string("getrandom: ") + std::strerror(errno));
    std::string token;
    for (const unsigned char b : raw) token += fmt::format("{:02x}", b);
    const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0 || ::write(fd, (token + "\n").data(), token.size() + 1) !=
                      static_cast<ssize_t>(token.size() + 1)) {
      const std::string why = std::strerror(errno);
      if (fd >= 0) ::close(fd);
      throw std::invalid_argument(
          fmt::format("cannot write the token file {}: {}", file.string(), why));
    }
    ::close(fd);
    return token;
  }
  if (!S_ISREG(st.st_mode))
    throw std::invalid_argument(fmt::format("token file {}: not a regular file", file.string()));
  if ((st.st_mode & 077) != 0)
    throw std::invalid_argument(
        fmt::format("token file {} can be read by others (mode {:04o}): chmod 600 it",
                    file.string(), st.st_mode & 07777));
  std::ifstream in(file);
  std::string token;
  std::getline(in, token);
  while (!token.empty() && (token.back() == '\r' || token.back() == ' ')) token.pop_back();
  if (token.size() < 16)
    throw std::invalid_argument(fmt::format(
        "token file {}: its first line must be a token of at least 16 characters", file.string()));
  return token;
}

int serve(const ServeOptions& o) {
  auto prepared =
      prepare_scenario(o.scenario, o.time, o.bus_timing, o.duration_s, {}, o.sets, "serve");
  if (!prepared) return kExitInvalid;
  const emulator::Scenario& scenario = prepared->scenario;
  const bool is_run = !o.run_dir.empty();
  const bool bounded = is_run || o.duration_s.has_value();
  if (!o.live.empty() && !is_run && o.trace.empty()) {
    std::cerr << "hil serve: --live shows what the run records: give --run-dir or --trace\n";
    return kExitInvalid;
  }
  if (!(o.pace == 0.0 || (o.pace >= 1e-3 && o.pace <= 1e6))) {
    std::cerr << "hil serve: --pace must be a number from 0.001 to 1e6\n";
    return kExitInvalid;
  }
  if (o.pace != 0.0 && scenario.time_mode != "virtual") {
    std::cerr << fmt::format(
        "hil serve: --pace {} applies to virtual time; this scenario runs in wall-clock time\n",
        o.pace);
    return kExitInvalid;
  }
  if (o.pace != 0.0) prepared->overrides["pace"] = o.pace;
  std::optional<emulator::LiveServer> live;  // before the engine, which feeds it
  if (const int rc = start_live(live, o.live, scenario.name, prepared->overrides, "serve"); rc != 0)
    return rc;
  std::optional<RunDir> dir;
  nlohmann::json base;
  if (is_run) {
    base = {{"scenario", scenario.name},
            {"engine", "served"},
            {"listen", o.listen},
            {"time_mode", scenario.time_mode},
            {"duration_s", scenario.duration_s},
            {"provenance", provenance(scenario, prepared->resolved, {}, prepared->overrides)}};
    if (const int rc =
            open_run_dir(dir, o.run_dir, o.force, scenario.name, prepared->resolved, base, "serve");
        rc != 0)
      return rc;
  }

  emulator::EngineOptions eo;
  eo.bus_timing = scenario.bus_timing;
  if (is_run) {
    eo.write_into(dir->path());
  } else {
    if (!o.pcap.empty()) eo.pcap_path = o.pcap;
    if (!o.events.empty()) eo.events_path = o.events;
    if (!o.trace.empty()) eo.trace_path = o.trace;
  }
  eo.on_event = emulator::log_event;
  eo.live = live ? &*live : nullptr;
  eo.pace = o.pace;
  eo.stop_at_duration = bounded;  // virtual time: the clients' bridges stop them at the duration
  std::optional<emulator::Engine> engine;
  std::optional<emulator::Server> server;
  try {
    engine.emplace(scenario, eo);
    emulator::ServerOptions so;
    so.listen = o.listen;
    so.poll_after_reply = std::chrono::microseconds(o.poll_after_reply_us);
    so.stop_when_idle = is_run;
    so.max_connections = static_cast<std::size_t>(o.max_connections);
    so.owner_timeout = std::chrono::milliseconds(std::llround(o.owner_timeout_s * 1000.0));
    char* end = nullptr;
    const unsigned long mode = std::strtoul(o.socket_mode.c_str(), &end, 8);
    if (o.socket_mode.empty() || *end != '\0' || mode > 0777)
      throw std::invalid_argument(fmt::format(
          "--socket-mode {}: expected an octal mode such as 0600 or 0660", o.socket_mode));
    so.socket_mode = static_cast<unsigned>(mode);
    if (o.listen.starts_with("tcp:")) {
      if (o.insecure) {
        if (!loopback(o.listen))
          throw std::invalid_argument(fmt::format(
              "--insecure serves without a token on loopback addresses only, not {}", o.listen));
        spdlog::warn("serving {} without a token (--insecure)", o.listen);
      } else {
        fs::path used;
        so.token = serve_token(o.token_file, used);
        std::cerr << fmt::format(
            "hil serve: TCP clients must give the token in {}: HIL_TOKEN_FILE=<a copy of it> or "
            "HIL_TOKEN=<its contents> in their environment\n",
            used.string());
      }
    } else if (o.insecure || !o.token_file.empty()) {
      throw std::invalid_argument("--insecure and --token-file are for --listen tcp:HOST:PORT");
    }
    server.emplace(*engine, so);
  } catch (const std::invalid_argument& e) {
    std::cerr << "hil serve: " << e.what() << "\n";
    return kExitInvalid;
  } catch (const std::exception& e) {
    std::cerr << "hil serve: " << e.what() << "\n";
    return kExitError;
  }
  const auto start = std::chrono::steady_clock::now();
  const auto duration = std::chrono::duration<double>(scenario.duration_s);
  if (bounded) {
    // The clients are stopped at the duration (SIGINT, then SIGTERM and SIGKILL 2 and 3 s later:
    // wall time by their hil exec, virtual time by their bridges); past that the run is over. A
    // run nobody came to ends after --client-wait-s.
    server->set_tick_hook([&] {
      if (is_run && o.client_wait_s > 0 && !server->attended() &&
          std::chrono::steady_clock::now() - start >=
              std::chrono::duration<double>(o.client_wait_s)) {
        spdlog::warn("no client connected in {} s (--client-wait-s); ending the run",
                     o.client_wait_s);
        return true;
      }
      // Wall time: the clients' hil exec stops them at the duration (SIGINT, SIGTERM, SIGKILL 2
      // and 3 s later); the run ends when the last has left, at the latest 4 s after the end.
      if (!engine->virtual_time())
        return std::chrono::steady_clock::now() - start >= duration + std::chrono::seconds(4);
      return engine->world().now() >=
             emulator::SimTime(std::llround((scenario.duration_s + 3.5) * 1e9));
    });
  }
  server->run();
  if (live)
    live->close(fmt::format("the emulator has stopped at engine time {:.3f} s",
                            std::chrono::duration<double>(engine->world().now()).count()),
                std::chrono::seconds(1));
  if (!is_run) return server->interrupted() ? kExitInterrupted : kExitPass;

  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  engine->flush();
  nlohmann::json summary = engine->summary(nlohmann::json::object());
  const nlohmann::json engine_summary = summary;
  summary.update(base);
  summary["wall_time_s"] = wall_s;
  summary["clients"] = server->clients();
  if (live) summary["live"] = live->summary();
  summary["interrupted"] = server->interrupted();
  server.reset();
  engine.reset();  // closes the files
  auto [files, problems] = files_report(dir->path(), engine_summary, true);
  summary["files"] = files;
  Inputs in;
  in.scenario = &scenario;
  in.controller.started = false;
  in.engine = engine_summary;
  in.end_s = engine_summary.value("engine_time_s", -1.0);
  in.interrupted = summary["interrupted"].get<bool>();
  in.file_problems = problems;
  in.no_client = summary["clients"].get<std::uint64_t>() == 0;
  // What the clients' bridges refused (their notes): the run cannot be evaluated as asked.
  if (engine_summary.contains("refused")) in.bridge = {{"refused", engine_summary["refused"]}};
  const Verdict v = decide(in);
  summary["verdict"] = v.to_json();
  summary["passed"] = v.result == "PASS";
  std::error_code ec;
  fs::remove(dir->path() / ".hil-reserve", ec);
  bool written = true;
  try {
    write_atomically(dir->path() / "summary.json", summary.dump(2) + "\n");
  } catch (const std::exception& e) {
    std::cerr << "hil serve: " << e.what() << "\n";
    written = false;
  }
  print_summary(summary, scenario.name, scenario.time_mode, wall_s,
                engine_summary.value("time_mode", "") == "virtual", "", "", "", "serve");
  return written ? v.exit_code : kExitError;
}

}  // namespace hil::app
