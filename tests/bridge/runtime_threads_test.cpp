// SPDX-License-Identifier: MIT
// The preload's runtime under threads (issue #19): a controller's threads call the bridge at
// once — I2C transfers, the rate-limited event records, the end of the run racing them — through
// the in-process engine (HIL_THREADS_SERVED=0) or a socket to a served one (=1). Built into a
// plain test executable (no interposers), and under ThreadSanitizer by scripts/test.sh, which
// then sees every lock the runtime takes (HIL_REAL_SYNC_DIRECT).
#include <gtest/gtest.h>
#include <stdlib.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "bridge/preload/preload_runtime.hpp"
#include "emulator/engine.hpp"
#include "emulator/scenario.hpp"
#include "emulator/server/server.hpp"
#include "protocol/emulator_wire.hpp"

#ifndef HIL_THREADS_SERVED
#define HIL_THREADS_SERVED 0
#endif

namespace hil::bridge {
namespace {

namespace fs = std::filesystem;
namespace wire = protocol::wire;

constexpr int kThreads = 4;
constexpr int kCallsPerThread = 300;

wire::Frame read_revision() {
  // MD25 register 13 (software revision): one byte, the same every time.
  return wire::Frame{
      1, wire::I2cTransfer{
             1, {{0x58, 0, {13}}, {0x58, protocol::msg_flags::kRead, {0}}}, wire::kServerClock}};
}

/// The run's directory and, served, the engine and its server on a thread of their own.
class Rig {
 public:
  Rig() {
    char templ[] = "/tmp/hil-threads-test-XXXXXX";
    dir_ = ::mkdtemp(templ);
    const std::string scenario = HIL_SOURCE_DIR "/scenarios/md25_bench.toml";
    ::setenv("HIL_TIME", "wall", 1);
    ::setenv("HIL_REPORT", (dir_ / "bridge.json").c_str(), 1);
#if HIL_THREADS_SERVED
    emulator::EngineOptions eo;
    engine_.emplace(emulator::load_scenario(scenario), eo);
    emulator::ServerOptions so;
    so.listen = "unix:" + (dir_ / "h.sock").string();
    server_.emplace(*engine_, so);
    server_thread_ = std::thread([this] { server_->run(); });
    ::setenv("HIL_CONNECT", so.listen.c_str(), 1);
#else
    ::setenv("HIL_SCENARIO", scenario.c_str(), 1);
    ::setenv("HIL_RUN_DIR", dir_.c_str(), 1);
#endif
  }
  ~Rig() {
#if HIL_THREADS_SERVED
    server_->stop();
    server_thread_.join();
#endif
    fs::remove_all(dir_);
  }
  [[nodiscard]] const fs::path& dir() const { return dir_; }

 private:
  fs::path dir_;
#if HIL_THREADS_SERVED
  std::optional<emulator::Engine> engine_;
  std::optional<emulator::Server> server_;
  std::thread server_thread_;
#endif
};

TEST(RuntimeThreadsTest, ThreadsCallingTheBridgeAtOnceAndTheRunEndingUnderThem) {
  Rig rig;
  PreloadRuntime& rt = PreloadRuntime::get();
  std::string error;
  ASSERT_NE(rt.hello(error), nullptr) << error;

  // Every thread's transfers are answered, each with the chip's one revision byte.
  std::atomic<int> ok{0}, wrong{0};
  std::atomic<int> first_revision{-1};
  {
    std::vector<std::thread> threads;
    for (int i = 0; i < kThreads; ++i)
      threads.emplace_back([&, i] {
        for (int n = 0; n < kCallsPerThread; ++n) {
          wire::Frame request = read_revision(), reply;
          std::string e;
          if (rt.call(request, reply, std::chrono::milliseconds(5000), e) != 0) {
            ++wrong;
            continue;
          }
          const auto* r = std::get_if<wire::I2cReply>(&reply.body);
          if (r == nullptr || r->status != protocol::I2cStatus::kOk || r->read_data.size() != 1 ||
              r->read_data[0].size() != 1) {
            ++wrong;
            continue;
          }
          int expected = -1;
          first_revision.compare_exchange_strong(expected, r->read_data[0][0]);
          if (r->read_data[0][0] == first_revision.load())
            ++ok;
          else
            ++wrong;
          if (n % 50 == 0)
            rt.record("daqmx_error", static_cast<std::uint64_t>(i), "a test record from a thread");
        }
      });
    for (auto& t : threads) t.join();
  }
  EXPECT_EQ(ok.load(), kThreads * kCallsPerThread);
  EXPECT_EQ(wrong.load(), 0);

  // The end of the run while threads still call: never a crash or a hang; calls after it fail
  // cleanly or are answered.
  std::atomic<bool> go{true};
  std::atomic<int> calling{0};
  std::vector<std::thread> threads;
  for (int i = 0; i < kThreads; ++i)
    threads.emplace_back([&] {
      bool counted = false;
      while (go.load()) {
        wire::Frame request = read_revision(), reply;
        std::string e;
        (void)rt.call(request, reply, std::chrono::milliseconds(2000), e);
        if (!counted) ++calling;
        counted = true;
      }
    });
  while (calling.load() < kThreads) std::this_thread::yield();  // every thread is in its loop
  rt.finalize();
  go = false;
  for (auto& t : threads) t.join();
  EXPECT_TRUE(fs::exists(rig.dir() / "bridge.json"));
#if !HIL_THREADS_SERVED
  EXPECT_TRUE(fs::exists(rig.dir() / "engine.json"));
#endif
}

}  // namespace
}  // namespace hil::bridge
