// SPDX-License-Identifier: MIT
// The controller's clock in virtual-time mode (docs/virtual-time.md): engine time in ns, what
// each POSIX clock reads at it, the charge for CPU time used between bridge calls, and the
// stop signals at the end of the run. Pure logic, no system calls.
#pragma once

#include <signal.h>
#include <time.h>

#include <cstdint>
#include <limits>
#include <optional>
#include <utility>

#include "protocol/emulator_wire.hpp"

namespace hil::bridge {

inline constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();
/// CLOCK_TAI runs ahead of CLOCK_REALTIME by the leap seconds (37 s since 2017).
inline constexpr std::int64_t kTaiOffsetNs = 37'000'000'000;

enum class ClockKind { kMonotonic, kRealtime, kTai, kReal };

/// Which family `id` belongs to: the virtual ones, or kReal (CPU-time clocks, unknown ids).
ClockKind classify(clockid_t id);

std::int64_t to_ns(const timespec& t);
timespec to_timespec(std::int64_t ns);
/// A timespec a sleep or timer may take: 0 <= tv_nsec < 1e9 and tv_sec >= 0.
bool valid_interval(const timespec& t);

/// Stamps a device request (I2C transfer or DAQ call) with the controller's time and whether it
/// is its first since a wait (WIRE.md `time_ns`, `after_wait`); other requests are left alone.
void stamp(protocol::wire::Frame& request, std::uint64_t time_ns, std::uint8_t after_wait);

class VirtualClock {
 public:
  explicit VirtualClock(const protocol::wire::TimeConfig& config)
      : config_(config), now_(static_cast<std::int64_t>(config.now_ns)) {}

  /// Engine time (ns since the engine started).
  [[nodiscard]] std::int64_t now() const { return now_; }
  /// Time moves on to `t` by a wait (a sleep, a timer, a wait's deadline).
  void advance_to(std::int64_t t) {
    if (t <= now_) return;
    now_ = t;
    waited_ = true;
  }
  /// Whether time moved by a wait since the last call (and clears it): the request the
  /// controller makes now is its first after a wait (WIRE.md `after_wait`; loop faults).
  bool take_waited() { return std::exchange(waited_, false); }
  void advance_by(std::int64_t dt) {
    if (dt > 0) now_ = dt > kNever - now_ ? kNever : now_ + dt;
  }

  /// What clock `kind` reads at engine time `t`.
  [[nodiscard]] std::int64_t reading(ClockKind kind, std::int64_t t) const;
  /// The engine time at which clock `kind` reads `value` (an absolute deadline).
  [[nodiscard]] std::int64_t engine_time(ClockKind kind, std::int64_t value) const;

  /// Charges the controller's CPU time since the last bridge call (measured mode), or the fixed
  /// cost of one call (fixed mode), times cpu_scale.
  void charge_cpu(std::int64_t cpu_ns);
  void charge_call();
  [[nodiscard]] bool fixed_cost() const {
    return config_.cpu_time == protocol::wire::TimeConfig::kFixedCost;
  }

  /// The end of the run: SIGINT at the duration, SIGTERM 2 s later, SIGKILL 1 s after that (as
  /// `hil run` does in wall-clock mode). Engine time of the next one still due, or kNever.
  [[nodiscard]] std::int64_t next_stop() const;
  /// The stop signal due at now() (and moves on to the next), or 0.
  int take_due_signal();

  [[nodiscard]] const protocol::wire::TimeConfig& config() const { return config_; }

 private:
  protocol::wire::TimeConfig config_;
  std::int64_t now_;
  int stage_ = 0;  // stop signals already delivered
  bool waited_ = false;
};

}  // namespace hil::bridge
