// SPDX-License-Identifier: MIT
// Faults on the controller loop (target "loop"; docs/faults.md "Kinds on the controller loop"),
// through the Engine's front door as both engines reach it: a wake latency serves the first call
// after a wait late and holds its reply that long; loop_cpu holds that call's reply; call_cpu
// holds every call's, I2C and DAQ alike. Each effect is recorded with its call number.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include <fmt/format.h>

#include "emulator/engine.hpp"
#include "emulator/faults.hpp"
#include "emulator/scenario.hpp"
#include "test_support.hpp"

namespace hil::emulator {
namespace {

namespace wire = protocol::wire;

/// `base` (a shipped scenario) in `mode`.
Scenario loop_rig(const std::string& faults, const char* base = "md25_bench",
                  const char* mode = "virtual") {
  return parse_scenario(fmt::format(R"(extends = "{}/scenarios/{}.toml"
[time]
mode = "{}"
cpu_time = "fixed"
[run]
duration_s = 4.0
)",
                                    HIL_SOURCE_DIR, base, mode) +
                            faults,
                        "loop.toml");
}

/// The engine's options: no bus time in a reply's hold (only the faults').
EngineOptions no_bus_timing() {
  EngineOptions o;
  o.bus_timing = false;
  return o;
}

/// MD25 register 13 (software revision) at `t` ms; `after_wait`: the first call after a wait.
wire::Frame read_version(double t_ms, bool after_wait) {
  wire::I2cTransfer t{1,
                      {{0x58, 0, {13}}, {0x58, protocol::msg_flags::kRead, {0}}},
                      static_cast<std::uint64_t>(t_ms * 1e6)};
  t.after_wait = after_wait ? 1 : 0;
  return wire::Frame{1, std::move(t)};
}

struct Served {
  std::uint64_t hold_ns;
  SimTime world_at;  ///< the World's time after the call (when it was served)
};
Served call(Engine& e, double t_ms, bool after_wait) {
  const auto reply = e.handle(read_version(t_ms, after_wait), 1);
  EXPECT_TRUE(reply && std::holds_alternative<wire::I2cReply>(reply->body));
  const auto& r = std::get<wire::I2cReply>(reply->body);
  EXPECT_EQ(r.status, protocol::I2cStatus::kOk);
  return {r.hold_ns, e.world().now()};
}

std::vector<FaultRecord>& recorded(Engine& e) {
  static std::vector<FaultRecord> records;
  records.clear();
  e.world().faults()->on_record([](const FaultRecord& r) { records.push_back(r); });
  return records;
}

TEST(LoopFaultTest, AWakeLatencyServesTheFirstCallAfterAWaitLateAndHoldsItsReply) {
  Engine e(loop_rig(R"(
[[fault]]
name = "jitter"
target = "loop"
kind = "wake_latency"
delay_ms = 3.0
from_s = 0.1
for_s = 0.2
)"),
           no_bus_timing());
  auto& records = recorded(e);
  // Before the window: on time.
  Served s = call(e, 50, true);
  EXPECT_EQ(s.hold_ns, 0u);
  EXPECT_EQ(s.world_at, SimTime(50'000'000));
  // Inside, the first call after a wait: the controller woke 3 ms late, so the call is served
  // at 153 ms (what it reads is the plant then) and returns 3 ms after it was made.
  s = call(e, 150, true);
  EXPECT_EQ(s.hold_ns, 3'000'000u);
  EXPECT_EQ(s.world_at, SimTime(153'000'000));
  // The next call in the same loop (no wait between): as it is.
  s = call(e, 153.5, false);
  EXPECT_EQ(s.hold_ns, 0u);
  EXPECT_EQ(s.world_at, SimTime(153'500'000));
  ASSERT_EQ(records.size(), 1u);
  EXPECT_EQ(records[0].effect, "wake late");
  EXPECT_EQ(records[0].value, 3.0);
  EXPECT_EQ(records[0].seq, 2u);  // the World's second bridge call
  EXPECT_EQ(records[0].time, SimTime(150'000'000));
  EXPECT_EQ(e.world().faults()->count(0).applied, 1u);
  // After the window: on time again.
  EXPECT_EQ(call(e, 400, true).hold_ns, 0u);
}

TEST(LoopFaultTest, LoopCpuHoldsTheFirstCallAfterAWaitAndCallCpuEveryCall) {
  Engine e(loop_rig(R"(
[[fault]]
name = "loop"
target = "loop"
kind = "loop_cpu"
delay_ms = 2.0
[[fault]]
name = "driver"
target = "loop"
kind = "call_cpu"
delay_ms = 0.25
every_n = 2
)"),
           no_bus_timing());
  auto& records = recorded(e);
  // Served on time (the CPU comes after the call), returned late: 2 ms for the loop's first
  // call, 0.25 ms for every second call.
  Served s = call(e, 10, true);  // call 1: loop_cpu
  EXPECT_EQ(s.world_at, SimTime(10'000'000));
  EXPECT_EQ(s.hold_ns, 2'000'000u);
  EXPECT_EQ(call(e, 12.5, false).hold_ns, 250'000u);  // call 2: call_cpu
  EXPECT_EQ(call(e, 13, false).hold_ns, 0u);          // call 3
  EXPECT_EQ(call(e, 20, true).hold_ns, 2'250'000u);   // call 4: both
  ASSERT_EQ(records.size(), 4u);
  EXPECT_EQ(records[0].fault->name, "loop");
  EXPECT_EQ(records[1].fault->name, "driver");
  EXPECT_EQ(records[1].effect, "cpu");
  EXPECT_EQ(records[1].seq, 2u);
}

TEST(LoopFaultTest, ADaqCallsReplyCarriesTheHoldToo) {
  Engine e(loop_rig(R"(
[[fault]]
name = "driver"
target = "loop"
kind = "call_cpu"
delay_ms = 1.5
distribution = "uniform"
jitter_ms = 0.5
)",
                    "daq_bench"),
           no_bus_timing());
  for (int k = 0; k < 20; ++k) {
    auto q = test::daq_request(wire::DaqOp::kSample, {{.kind = protocol::daq::ChannelKind::kAi}});
    q.time_ns = static_cast<std::uint64_t>(k) * 10'000'000;
    const auto reply = e.handle(wire::Frame{1, q}, 1);
    ASSERT_TRUE(reply && std::holds_alternative<wire::DaqReply>(reply->body));
    const auto& r = std::get<wire::DaqReply>(reply->body);
    EXPECT_EQ(r.status, 0) << r.message;
    EXPECT_GE(r.hold_ns, 1'000'000u) << k;  // uniform on [1, 2] ms
    EXPECT_LE(r.hold_ns, 2'000'000u) << k;
  }
  EXPECT_EQ(e.world().faults()->count(0).applied, 20u);
}

TEST(LoopFaultTest, ABusDelayBelowANanosecondIsLoggedButNotApplied) {
  // Every draw of this law rounds to 0 ns: the transfers are as they were, so the fault never
  // took effect (and the run is invalid), though each draw is in the log for a replay.
  Engine e(loop_rig(R"(
[[fault]]
name = "tiny"
target = "i2c-1/0x58"
kind = "delay"
distribution = "empirical"
samples_ms = [0.0, 4e-7]
)"),
           no_bus_timing());
  auto& records = recorded(e);
  for (int k = 0; k < 10; ++k) EXPECT_EQ(call(e, 10.0 * k, false).hold_ns, 0u);
  EXPECT_EQ(records.size(), 10u);
  EXPECT_EQ(e.world().faults()->count(0).applied, 0u);
}

TEST(LoopFaultTest, WhatTheLoopCannotTakeIsRefusedAtLoad) {
  auto error = [](const std::string& faults, const char* mode = "virtual") {
    try {
      (void)loop_rig(faults, "md25_bench", mode);
    } catch (const ScenarioError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const std::string wake = R"(
[[fault]]
name = "jitter"
target = "loop"
kind = "wake_latency"
delay_ms = 1.0
)";
  EXPECT_EQ(error(wake), "accepted");
  EXPECT_EQ(error(wake, "wall"), "accepted");  // in wall time the engine waits it out
  for (const char* kind : {"call_cpu", "loop_cpu"})
    EXPECT_EQ(error(fmt::format("[[fault]]\nname = \"x\"\ntarget = \"loop\"\nkind = \"{}\"\n"
                                "delay_ms = 1.0\n",
                                kind),
                    "wall"),
              "accepted")
        << kind;
  EXPECT_NE(error(R"(
[[fault]]
name = "x"
target = "loop"
kind = "call_cpu"
)")
                .find("a call_cpu fault needs delay_ms"),
            std::string::npos);
  EXPECT_NE(error(R"(
[[fault]]
name = "x"
target = "loop"
kind = "stuck"
)")
                .find("\"stuck\" acts on a signal, not on \"loop\"; kinds on the controller loop: "
                      "call_cpu, loop_cpu, wake_latency"),
            std::string::npos);
  // What could never act: a probability of 0, a delay below the clock's 1 ns.
  EXPECT_NE(error(R"(
[[fault]]
name = "x"
target = "loop"
kind = "call_cpu"
delay_ms = 1.0
probability = 0.0
)")
                .find("probability = 0 never picks a match"),
            std::string::npos);
  EXPECT_NE(error(R"(
[[fault]]
name = "x"
target = "loop"
kind = "call_cpu"
delay_ms = 1e-7
)")
                .find("below the 1 ns the clock resolves"),
            std::string::npos);
}

}  // namespace
}  // namespace hil::emulator
