// SPDX-License-Identifier: MIT
// The controller's virtual clock: what each POSIX clock reads, charges, stop signals.
#include "bridge/virtual_clock.hpp"

#include <gtest/gtest.h>

namespace hil::bridge {
namespace {

protocol::wire::TimeConfig config() {
  protocol::wire::TimeConfig c;
  c.mode = protocol::wire::TimeConfig::kVirtual;
  c.now_ns = 0;
  c.epoch_ns = 1'767'225'600'000'000'000ull;  // 2026-01-01T00:00:00Z
  c.monotonic_ns = 100'000'000'000ull;
  c.duration_ns = 10'000'000'000ull;
  c.cpu_time = protocol::wire::TimeConfig::kFixedCost;
  c.call_cost_ns = 2'000;
  c.cpu_scale = 1.0;
  return c;
}

TEST(VirtualClockTest, ClocksAreClassifiedAsMonotonicRealtimeTaiOrReal) {
  for (clockid_t id : {CLOCK_MONOTONIC, CLOCK_MONOTONIC_RAW, CLOCK_MONOTONIC_COARSE, CLOCK_BOOTTIME,
                       CLOCK_BOOTTIME_ALARM})
    EXPECT_EQ(classify(id), ClockKind::kMonotonic) << id;
  for (clockid_t id : {CLOCK_REALTIME, CLOCK_REALTIME_COARSE, CLOCK_REALTIME_ALARM})
    EXPECT_EQ(classify(id), ClockKind::kRealtime) << id;
  EXPECT_EQ(classify(CLOCK_TAI), ClockKind::kTai);
  EXPECT_EQ(classify(CLOCK_PROCESS_CPUTIME_ID), ClockKind::kReal);
  EXPECT_EQ(classify(CLOCK_THREAD_CPUTIME_ID), ClockKind::kReal);
  EXPECT_EQ(classify(static_cast<clockid_t>(-6)),
            ClockKind::kReal);  // a thread's CPU clock (MAKE_THREAD_CPUCLOCK)
}

TEST(VirtualClockTest, ReadingsAreOffsetsOfEngineTimeAndInvertExactly) {
  VirtualClock c(config());
  c.advance_to(1'234'567'891);
  EXPECT_EQ(c.reading(ClockKind::kMonotonic, c.now()), 101'234'567'891);
  EXPECT_EQ(c.reading(ClockKind::kRealtime, c.now()), 1'767'225'601'234'567'891);
  EXPECT_EQ(c.reading(ClockKind::kTai, c.now()), 1'767'225'638'234'567'891);  // + 37 s
  for (ClockKind k : {ClockKind::kMonotonic, ClockKind::kRealtime, ClockKind::kTai})
    EXPECT_EQ(c.engine_time(k, c.reading(k, 42)), 42);
}

TEST(VirtualClockTest, TheClockNeverGoesBackwards) {
  VirtualClock c(config());
  c.advance_to(5'000);
  c.advance_to(4'000);
  c.advance_by(-7);
  EXPECT_EQ(c.now(), 5'000);
  c.advance_by(kNever);
  EXPECT_EQ(c.now(), kNever);  // saturates instead of wrapping
}

TEST(VirtualClockTest, ChargesAreScaledCpuTimeOrAFixedCost) {
  auto cfg = config();
  cfg.cpu_scale = 2.5;
  VirtualClock c(cfg);
  c.charge_call();
  EXPECT_EQ(c.now(), 5'000);  // 2 µs × 2.5
  c.charge_cpu(1'000'000);
  EXPECT_EQ(c.now(), 2'505'000);  // + 1 ms × 2.5
  c.charge_cpu(-3);
  EXPECT_EQ(c.now(), 2'505'000);
  EXPECT_TRUE(c.fixed_cost());
}

TEST(VirtualClockTest, StopSignalsComeAtTheDurationThenTwoAndThreeSecondsLater) {
  VirtualClock c(config());
  EXPECT_EQ(c.next_stop(), 10'000'000'000);
  c.advance_to(9'999'999'999);
  EXPECT_EQ(c.take_due_signal(), 0);
  c.advance_to(10'000'000'000);
  EXPECT_EQ(c.take_due_signal(), SIGINT);
  EXPECT_EQ(c.take_due_signal(), 0);
  EXPECT_EQ(c.next_stop(), 12'000'000'000);
  c.advance_to(20'000'000'000);
  EXPECT_EQ(c.take_due_signal(), SIGTERM);
  EXPECT_EQ(c.take_due_signal(), SIGKILL);
  EXPECT_EQ(c.take_due_signal(), 0);
  EXPECT_EQ(c.next_stop(), kNever);
}

TEST(VirtualClockTest, ARunWithoutDurationNeverStops) {
  auto cfg = config();
  cfg.duration_ns = 0;
  VirtualClock c(cfg);
  c.advance_to(1'000'000'000'000);
  EXPECT_EQ(c.take_due_signal(), 0);
  EXPECT_EQ(c.next_stop(), kNever);
}

TEST(VirtualClockTest, TimespecConversionsAndIntervalChecks) {
  EXPECT_EQ(to_ns(timespec{3, 5}), 3'000'000'005);
  const timespec t = to_timespec(3'000'000'005);
  EXPECT_EQ(t.tv_sec, 3);
  EXPECT_EQ(t.tv_nsec, 5);
  EXPECT_TRUE(valid_interval(timespec{0, 999'999'999}));
  EXPECT_FALSE(valid_interval(timespec{0, 1'000'000'000}));
  EXPECT_FALSE(valid_interval(timespec{-1, 0}));
  EXPECT_FALSE(valid_interval(timespec{0, -1}));
}

}  // namespace
}  // namespace hil::bridge
