// SPDX-License-Identifier: MIT
#include "bridge/in_process/in_process_engine.hpp"

#include <fcntl.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <fstream>
#include <stdexcept>

#include <fmt/format.h>

#include "bridge/real_libc.hpp"
#include "emulator/engine.hpp"
#include "emulator/record_file.hpp"
#include "emulator/scenario.hpp"

namespace hil::bridge {

namespace fs = std::filesystem;

namespace {
void say(const std::string& line) {
  const std::string text = line + "\n";
  ::syscall(SYS_write, STDERR_FILENO, text.data(), text.size());
}
}  // namespace

InProcessEngine::InProcessEngine(const InProcessConfig& config) : config_(config) {
  const emulator::Scenario scenario =
      config.fingerprint.empty() ? emulator::load_scenario(config.scenario)
                                 : emulator::load_scenario(config.scenario, config.fingerprint);
  if (!config.time.empty() && config.time != scenario.time_mode)
    throw std::runtime_error(
        fmt::format("the bridge serves {} time (HIL_TIME) but {} says time.mode = \"{}\"",
                    config.time, config.scenario, scenario.time_mode));
  emulator::EngineOptions o;
  o.bus_timing = scenario.bus_timing;
  o.pace = config.pace;
  if (config.start_ns >= 0) {
    // steady_clock is CLOCK_MONOTONIC: hil run's start, in this process's clock.
    const auto now = std::chrono::steady_clock::now();
    o.start = now - std::chrono::nanoseconds(
                        std::max<std::int64_t>(0, real::monotonic_ns() - config.start_ns));
  }
  if (!config.run_dir.empty()) {
    const fs::path dir = config.run_dir;
    o.write_into(dir);
  }
  o.on_event = [](const emulator::Event& e) {
    say(fmt::format("hil: event t={:.6f}s {} {}: {}", static_cast<double>(e.time.count()) * 1e-9,
                    e.source, e.kind, e.detail));
  };
  engine_ = std::make_unique<emulator::Engine>(scenario, o);
  hello_ = engine_->hello();
  if (!config.run_dir.empty()) {
    // Space for engine.json, removed just before it is written: a disk that fills during the run
    // still gets the engine's results (and its report of which write failed).
    const fs::path reserve = fs::path(config.run_dir) / ".engine-reserve";
    const int fd = ::open(reserve.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd >= 0) {
      if (::posix_fallocate(fd, 0, 64 * 1024) != 0) {
      }
      ::close(fd);
    }
  }
}

InProcessEngine::~InProcessEngine() = default;

std::string InProcessEngine::describe() const {
  return fmt::format("in-process engine ({})", config_.scenario);
}

int InProcessEngine::call(protocol::wire::Frame& request, protocol::wire::Frame& reply,
                          std::chrono::milliseconds, std::string& error) {
  if (finished_) {
    error = "the in-process engine has finished its run";
    return EIO;
  }
  // Keep the files current for whoever watches the run directory (and for a SIGKILL): flush
  // every half second of wall time, checked every 16 requests.
  if ((++calls_ & 0xF) == 0) {
    const std::int64_t now = real::monotonic_ns();
    if (now - last_flush_ns_ > 500'000'000) {
      engine_->flush();
      last_flush_ns_ = now;
    }
  }
  try {
    auto r = engine_->handle(std::move(request), 1);
    if (!r) {
      error = "the in-process engine refused a reply-type frame";
      return EIO;
    }
    reply = std::move(*r);
    return 0;
  } catch (const std::exception& e) {
    error = std::string("in-process engine internal error: ") + e.what();
    return EIO;
  }
}

void InProcessEngine::flush() {
  if (!finished_) engine_->flush();
}

void InProcessEngine::finish(std::optional<std::int64_t> end_ns) {
  if (finished_) return;
  finished_ = true;
  try {
    emulator::World& world = engine_->world();
    const emulator::SimTime end = end_ns ? emulator::SimTime(*end_ns) : engine_->wall_now();
    world.advance_to(end);  // as a served engine does on the bridge's final Sync
    engine_->finish_files();
    engine_->flush();
    if (!config_.run_dir.empty()) {
      const fs::path dir = config_.run_dir;
      const std::string text =
          engine_->summary(nlohmann::json{{"engine", "in-process"}}).dump(2) + "\n";
      ::unlink((dir / ".engine-reserve").c_str());
      const fs::path tmp = dir / "engine.json.tmp";
      const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
      bool ok = fd >= 0;
      for (std::size_t done = 0; ok && done < text.size();) {
        const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
        if (n < 0 && errno == EINTR) continue;
        ok = n > 0;
        if (ok) done += static_cast<std::size_t>(n);
      }
      if (fd >= 0 && ::close(fd) != 0) ok = false;
      if (ok && ::rename(tmp.c_str(), (dir / "engine.json").c_str()) == 0) return;
      say(fmt::format("hil-bridge: in-process engine: cannot write {}: {}",
                      (dir / "engine.json").string(), emulator::describe_errno(errno)));
      ::unlink(tmp.c_str());
    }
  } catch (const std::exception& e) {
    say(std::string("hil-bridge: in-process engine: finishing the run failed: ") + e.what());
  }
}

}  // namespace hil::bridge
