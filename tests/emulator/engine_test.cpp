// SPDX-License-Identifier: MIT
// The Engine behind both front doors: request times in virtual mode, clock ownership, Sync,
// the HelloReply's time configuration, loop pacing statistics.
#include "emulator/engine.hpp"

#include <gtest/gtest.h>

#include <cerrno>
#include <thread>

#include "emulator/scenario.hpp"

namespace hil::emulator {
namespace {

namespace wire = protocol::wire;

Scenario virtual_bench() {
  Scenario s = load_scenario(HIL_SOURCE_DIR "/scenarios/md25_bench.toml");
  s.time_mode = "virtual";
  s.cpu_time = "fixed";
  s.call_cost_ns = 1'500;
  s.cpu_scale = 2.0;
  s.duration_s = 4.0;
  return s;
}

wire::Frame read_version(std::uint64_t t) {
  // MD25 register 13 (software revision): write the register number, read one byte.
  return wire::Frame{
      1, wire::I2cTransfer{1, {{0x58, 0, {13}}, {0x58, protocol::msg_flags::kRead, {0}}}, t}};
}

TEST(EngineTest, HelloCarriesTheTimeConfiguration) {
  Engine e(virtual_bench(), {});
  const wire::HelloReply h = e.hello();
  EXPECT_EQ(h.time.mode, wire::TimeConfig::kVirtual);
  EXPECT_EQ(h.time.epoch_ns, 1'767'225'600'000'000'000ull);
  EXPECT_EQ(h.time.monotonic_ns, kVirtualMonotonicBaseNs);
  EXPECT_EQ(h.time.duration_ns, 4'000'000'000ull);
  EXPECT_EQ(h.time.cpu_time, wire::TimeConfig::kFixedCost);
  EXPECT_EQ(h.time.call_cost_ns, 1'500u);
  EXPECT_EQ(h.time.cpu_scale, 2.0);
  EXPECT_EQ(h.time.now_ns, 0u);
  ASSERT_EQ(h.buses.size(), 1u);
}

TEST(EngineTest, VirtualRequestsAreServedAtTheirOwnTimeNeverBackwards) {
  Engine e(virtual_bench(), {});
  auto r = e.handle(read_version(250'000'000), 1);
  ASSERT_TRUE(r);
  const auto& rep = std::get<wire::I2cReply>(r->body);
  EXPECT_EQ(rep.status, protocol::I2cStatus::kOk);
  EXPECT_GT(rep.hold_ns, 0u);  // the bus time, for the client to add to its clock
  EXPECT_EQ(e.world().now(), SimTime(250'000'000));
  e.handle(read_version(100'000'000), 1);
  EXPECT_EQ(e.world().now(), SimTime(250'000'000));
  e.handle(read_version(wire::kServerClock), 1);  // no time: the engine's own
  EXPECT_EQ(e.world().now(), SimTime(250'000'000));
  auto s = e.handle(wire::Frame{2, wire::Sync{3'000'000'000}}, 1);
  ASSERT_TRUE(s);
  EXPECT_EQ(std::get<wire::SyncReply>(s->body).time_ns, 3'000'000'000u);
  EXPECT_EQ(e.world().now(), SimTime(3'000'000'000));
}

TEST(EngineTest, OneClientAtATimeOwnsTheVirtualClock) {
  Engine e(virtual_bench(), {});
  EXPECT_TRUE(std::holds_alternative<wire::HelloReply>(
      e.handle(wire::Frame{1, wire::Hello{2, "other", {}}}, 2)->body));
  ASSERT_TRUE(e.handle(read_version(1'000), 1));
  // WIRE.md: a Hello while another client owns the clock is refused at once.
  const auto hello = e.handle(wire::Frame{1, wire::Hello{3, "third", {}}}, 3);
  ASSERT_TRUE(std::holds_alternative<wire::ErrorReply>(hello->body));
  EXPECT_EQ(std::get<wire::ErrorReply>(hello->body).code, EBUSY);
  const auto refused = e.handle(read_version(2'000), 2);
  ASSERT_TRUE(refused);
  const auto* err = std::get_if<wire::ErrorReply>(&refused->body);
  ASSERT_NE(err, nullptr);
  EXPECT_EQ(err->code, EBUSY);
  EXPECT_NE(err->message.find("another process owns"), std::string::npos);
  e.disconnected(1);
  EXPECT_TRUE(std::holds_alternative<wire::I2cReply>(e.handle(read_version(3'000), 2)->body));
}

TEST(EngineTest, NoTimeFieldBypassesTheClockOwner) {
  Engine e(virtual_bench(), {});
  ASSERT_TRUE(std::holds_alternative<wire::I2cReply>(e.handle(read_version(1'000), 1)->body));
  // "now, by the server's clock" (2^64 - 1) from another client changes nothing either.
  for (wire::Frame f :
       {read_version(wire::kServerClock), wire::Frame{2, wire::Sync{wire::kServerClock}},
        wire::Frame{3, wire::Note{wire::kServerClock, "daqmx_error", "x"}}}) {
    const auto r = e.handle(std::move(f), 2);
    ASSERT_TRUE(std::holds_alternative<wire::ErrorReply>(r->body));
    EXPECT_EQ(std::get<wire::ErrorReply>(r->body).code, EBUSY);
  }
  wire::DaqRequest q;
  q.op = wire::DaqOp::kReset;
  q.board = "Dev1";
  q.time_ns = wire::kServerClock;
  const auto r = e.handle(wire::Frame{4, q}, 2);
  ASSERT_TRUE(std::holds_alternative<wire::ErrorReply>(r->body));
  EXPECT_EQ(std::get<wire::ErrorReply>(r->body).code, EBUSY);
}

TEST(EngineTest, ASilentClockOwnerLosesTheClockWithAnEvent) {
  Engine e(virtual_bench(), {});
  ASSERT_TRUE(std::holds_alternative<wire::I2cReply>(e.handle(read_version(1'000), 1)->body));
  EXPECT_FALSE(e.expire_owner(std::chrono::milliseconds(60'000)));  // it was just here
  EXPECT_FALSE(e.expire_owner(std::chrono::milliseconds(0)));       // 0: never
  ASSERT_TRUE(std::holds_alternative<wire::ErrorReply>(e.handle(read_version(2'000), 2)->body));
  EXPECT_TRUE(e.expire_owner(std::chrono::milliseconds(1)) ||
              (std::this_thread::sleep_for(std::chrono::milliseconds(5)),
               e.expire_owner(std::chrono::milliseconds(1))));
  ASSERT_FALSE(e.world().events().empty());
  EXPECT_EQ(e.world().events().back().source, "engine");
  EXPECT_EQ(e.world().events().back().kind, "clock_released");
  EXPECT_TRUE(std::holds_alternative<wire::I2cReply>(e.handle(read_version(3'000), 2)->body));
}

TEST(EngineTest, AFarRequestIsAdvancedInSlicesFirst) {
  Engine e(virtual_bench(), {});
  ASSERT_TRUE(std::holds_alternative<wire::I2cReply>(e.handle(read_version(1'000), 1)->body));
  EXPECT_FALSE(e.long_advance(read_version(40'000'000), 1));  // 40 ms: served at once
  const auto target = e.long_advance(read_version(3'000'000'000), 1);
  ASSERT_TRUE(target);
  EXPECT_EQ(*target, SimTime(3'000'000'000));
  EXPECT_FALSE(
      e.long_advance(read_version(3'000'000'000), 2));  // not the owner: handle() refuses it
  int slices = 0;
  while (!e.advance_for(*target, std::chrono::microseconds(1))) ++slices;
  EXPECT_GT(slices, 10);  // 10 ms of engine time per step, each slice at least one
  EXPECT_EQ(e.world().now(), SimTime(3'000'000'000));
  EXPECT_TRUE(
      std::holds_alternative<wire::I2cReply>(e.handle(read_version(3'000'000'000), 1)->body));
}

TEST(EngineTest, PacingStatisticsKeepABoundedNumberOfSeries) {
  PacingStats p;
  for (std::uint64_t k = 0; k < 100'000; ++k)
    p.note(k, SimTime(static_cast<std::int64_t>(k)), [] { return std::string("x"); });
  for (int i = 0; i < 10; ++i) p.note(7, SimTime(200'000 + i), [] { return std::string("x"); });
  const auto j = p.summary();
  EXPECT_EQ(j["loop_request"], "other requests");  // everything past the 256th kind
}

TEST(EngineTest, ARequestFurtherAheadThanTheScenarioAllowsIsRefusedNotIntegrated) {
  Scenario s = virtual_bench();
  s.max_request_advance_s = 3600.0;
  Engine e(s, {});
  const auto r = e.handle(read_version(3'600'000'000'001), 1);
  ASSERT_TRUE(r);
  const auto* err = std::get_if<wire::ErrorReply>(&r->body);
  ASSERT_NE(err, nullptr);
  EXPECT_EQ(err->code, EINVAL);
  EXPECT_NE(err->message.find("more than 3600 s ahead"), std::string::npos) << err->message;
  EXPECT_EQ(e.world().now(), SimTime(0));
  ASSERT_TRUE(
      std::holds_alternative<wire::I2cReply>(e.handle(read_version(10'000'000'000), 1)->body));
}

TEST(EngineTest, WithoutACapARequestFarAheadIsIntegratedToTheDuration) {
  Engine e(virtual_bench(), {});  // max_request_advance_s = 0: no cap
  const auto r = e.handle(read_version(3'000'000'000), 1);
  ASSERT_TRUE(r);
  EXPECT_TRUE(std::holds_alternative<wire::I2cReply>(r->body));
  EXPECT_GE(e.world().now(), SimTime(3'000'000'000));
}

TEST(EngineTest, HilExecNotesRecordHowAProgramEndedWithoutTakingTheClock) {
  Engine e(virtual_bench(), {});
  ASSERT_TRUE(std::holds_alternative<wire::I2cReply>(
      e.handle(read_version(1'000'000'000), 1)->body));  // 1 owns it
  const auto note = [&](std::string kind, std::string detail) {
    return e
        .handle(wire::Frame{2, wire::Note{wire::kServerClock, std::move(kind), std::move(detail)}},
                2)
        ->body;
  };
  EXPECT_TRUE(std::holds_alternative<wire::SyncReply>(
      note("client_start", R"({"pid": 7, "program": "ctl"})")));
  EXPECT_TRUE(std::holds_alternative<wire::SyncReply>(
      note("client_exit", R"({"pid": 7, "program": "ctl", "exit_code": 3})")));
  EXPECT_TRUE(std::holds_alternative<wire::SyncReply>(
      note("client_exit", R"({"pid": 8, "program": "b", "signal": "SIGSEGV"})")));
  for (const char* bad : {"", "[]", "{\"pid\": -1, \"program\": \"x\", \"exit_code\": 0}",
                          R"({"pid": 7})", R"({"pid": 7, "program": "x"})",
                          R"({"pid": 7, "program": "x", "exit_code": 0, "signal": "SIGINT"})",
                          R"({"pid": 7, "program": 5, "exit_code": 0})"}) {
    const auto r = note("client_exit", bad);
    ASSERT_TRUE(std::holds_alternative<wire::ErrorReply>(r)) << bad;
    EXPECT_EQ(std::get<wire::ErrorReply>(r).code, EINVAL) << bad;
  }
  // A note at a time of its own is the program's time: only the clock's owner may send one.
  const auto r = e.handle(wire::Frame{3, wire::Note{2'000'000'000, "refused", "x"}}, 2);
  ASSERT_TRUE(std::holds_alternative<wire::ErrorReply>(r->body));
  EXPECT_EQ(std::get<wire::ErrorReply>(r->body).code, EBUSY);
  EXPECT_TRUE(std::holds_alternative<wire::SyncReply>(
      e.handle(wire::Frame{4, wire::Note{2'000'000'000, "refused", "a semaphore"}}, 1)->body));
  const nlohmann::json s = e.summary(nlohmann::json::object());
  ASSERT_EQ(s["client_exits"].size(), 2u);
  EXPECT_EQ(s["client_exits"][0]["exit_code"], 3);
  EXPECT_DOUBLE_EQ(s["client_exits"][0]["t_s"].get<double>(), 1.0);
  EXPECT_EQ(s["client_exits"][1]["signal"], "SIGSEGV");
  EXPECT_EQ(s["refused"], "a semaphore");
  EXPECT_EQ(s["bridge_notes"]["client_exit"], 2);
}

TEST(EngineTest, APlainServerTellsClientsNoDuration) {
  EngineOptions o;
  o.stop_at_duration = false;
  Engine e(virtual_bench(), o);
  EXPECT_EQ(e.hello().time.duration_ns, 0u);
}

TEST(EngineTest, WallModeIgnoresRequestTimes) {
  Scenario s = load_scenario(HIL_SOURCE_DIR "/scenarios/md25_bench.toml");
  Engine e(s, {});
  EXPECT_EQ(e.hello().time.mode, wire::TimeConfig::kWallClock);
  e.handle(read_version(5'000'000'000), 1);
  EXPECT_LT(e.world().now(), SimTime(1'000'000'000));  // the wall clock since the engine started
}

TEST(EngineTest, ReplyTypeFramesCloseTheConnection) {
  Engine e(virtual_bench(), {});
  EXPECT_FALSE(e.handle(wire::Frame{1, wire::Pong{}}, 1));
  EXPECT_FALSE(e.handle(wire::Frame{1, wire::SyncReply{}}, 1));
}

TEST(PacingStatsTest, TheMostRepeatedRequestIsTheLoopAndLongPeriodsAreLate) {
  PacingStats p;
  const auto name = [] { return std::string("loop"); };
  const auto other = [] { return std::string("other"); };
  std::int64_t t = 0;
  for (int i = 0; i < 100; ++i) {
    t += (i == 50) ? 31'000'000
                   : (i == 70 ? 29'000'000 : 20'000'000);  // one 31 ms (late), one 29 ms (not)
    p.note(7, SimTime(t), name);
    if (i % 10 == 0) p.note(8, SimTime(t + 1000), other);
  }
  const auto j = p.summary();
  EXPECT_EQ(j["loop_request"], "loop");
  EXPECT_EQ(j["loops"], 99);
  EXPECT_DOUBLE_EQ(j["period_ms"]["p50"].get<double>(), 20.0);
  EXPECT_DOUBLE_EQ(j["period_ms"]["max"].get<double>(), 31.0);
  EXPECT_DOUBLE_EQ(j["period_ms"]["min"].get<double>(), 20.0);
  EXPECT_EQ(j["late"], 1);
}

TEST(PacingStatsTest, TooFewRepeatsGiveNoReport) {
  PacingStats p;
  p.note(1, SimTime(0), [] { return std::string("x"); });
  p.note(1, SimTime(10), [] { return std::string("x"); });
  EXPECT_TRUE(p.summary().empty());
}

}  // namespace
}  // namespace hil::emulator
