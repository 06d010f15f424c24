// SPDX-License-Identifier: MIT
#include "bridge/virtual_clock.hpp"

#include <cmath>
#include <variant>

namespace hil::bridge {

ClockKind classify(clockid_t id) {
  switch (id) {
    case CLOCK_MONOTONIC:
    case CLOCK_MONOTONIC_RAW:
    case CLOCK_MONOTONIC_COARSE:
    case CLOCK_BOOTTIME:
    case CLOCK_BOOTTIME_ALARM:
      return ClockKind::kMonotonic;
    case CLOCK_REALTIME:
    case CLOCK_REALTIME_COARSE:
    case CLOCK_REALTIME_ALARM:
      return ClockKind::kRealtime;
    case CLOCK_TAI:
      return ClockKind::kTai;
    default:
      return ClockKind::kReal;  // CLOCK_PROCESS_CPUTIME_ID, CLOCK_THREAD_CPUTIME_ID, per-pid/thread
                                // ids
  }
}

std::int64_t to_ns(const timespec& t) {
  return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

timespec to_timespec(std::int64_t ns) {
  timespec t{};
  t.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
  t.tv_nsec = static_cast<long>(ns % 1'000'000'000);
  if (t.tv_nsec < 0) {
    t.tv_nsec += 1'000'000'000;
    --t.tv_sec;
  }
  return t;
}

bool valid_interval(const timespec& t) {
  return t.tv_sec >= 0 && t.tv_nsec >= 0 && t.tv_nsec < 1'000'000'000;
}

std::int64_t VirtualClock::reading(ClockKind kind, std::int64_t t) const {
  switch (kind) {
    case ClockKind::kMonotonic:
      return static_cast<std::int64_t>(config_.monotonic_ns) + t;
    case ClockKind::kRealtime:
      return static_cast<std::int64_t>(config_.epoch_ns) + t;
    case ClockKind::kTai:
      return static_cast<std::int64_t>(config_.epoch_ns) + kTaiOffsetNs + t;
    case ClockKind::kReal:
      break;
  }
  return t;
}

std::int64_t VirtualClock::engine_time(ClockKind kind, std::int64_t value) const {
  return value - reading(kind, 0);
}

void VirtualClock::charge_cpu(std::int64_t cpu_ns) {
  if (cpu_ns > 0) advance_by(std::llround(static_cast<double>(cpu_ns) * config_.cpu_scale));
}

void VirtualClock::charge_call() {
  advance_by(std::llround(static_cast<double>(config_.call_cost_ns) * config_.cpu_scale));
}

void stamp(protocol::wire::Frame& request, std::uint64_t time_ns, std::uint8_t after_wait) {
  if (auto* i2c = std::get_if<protocol::wire::I2cTransfer>(&request.body)) {
    i2c->time_ns = time_ns;
    i2c->after_wait = after_wait;
  }
  if (auto* daq = std::get_if<protocol::wire::DaqRequest>(&request.body)) {
    daq->time_ns = time_ns;
    daq->after_wait = after_wait;
  }
}

std::int64_t VirtualClock::next_stop() const {
  if (config_.duration_ns == 0) return kNever;
  const auto d = static_cast<std::int64_t>(config_.duration_ns);
  switch (stage_) {
    case 0:
      return d;
    case 1:
      return d + 2'000'000'000;
    case 2:
      return d + 3'000'000'000;
    default:
      return kNever;
  }
}

int VirtualClock::take_due_signal() {
  if (now_ < next_stop()) return 0;
  static constexpr int kSignals[] = {SIGINT, SIGTERM, SIGKILL};
  return kSignals[stage_++];
}

}  // namespace hil::bridge
