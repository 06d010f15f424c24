// SPDX-License-Identifier: MIT
#include "emulator/devices/md25_core.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>

namespace hil::emulator {
namespace {

constexpr double kTickSeconds = 0.025;

std::array<int, 2> mix(int speed, int turn) {
  // §1.3: forward: m1 = speed - turn, m2 = speed + turn; reverse: the signs swap. When one
  // side saturates the other moves by the excess, so the difference (the turn) is kept.
  int m1 = speed >= 0 ? speed - turn : speed + turn;
  int m2 = speed >= 0 ? speed + turn : speed - turn;
  auto shift_excess = [](int& a, int& b) {
    if (a > 127) {
      b -= a - 127;
      a = 127;
    } else if (a < -128) {
      b += -128 - a;
      a = -128;
    }
  };
  shift_excess(m1, m2);
  shift_excess(m2, m1);
  return {std::clamp(m1, -128, 127), std::clamp(m2, -128, 127)};
}

}  // namespace

void Md25Options::validate() const {
  plants::validate_params<Md25Options>(md25::kOptions, *this, "md25 option");
}

Md25Core::Md25Core(Md25Options options, EventSink& events, std::string name)
    : options_(options), events_(events), name_(std::move(name)) {
  options_.validate();
  reset();
}

void Md25Core::reset() {
  // §1.8: mode 0, acceleration 5, regulation and timeout on; speed registers at "stop".
  speed_regs_ = {128, 128};
  accel_ = 5;
  mode_ = 0;
  regulation_ = true;
  watchdog_enabled_ = true;
  watchdog_tripped_ = false;
  level_ = {0, 0};
  duty_ = {0.0, 0.0};
  integral_ = {0.0, 0.0};
  encoder_offset_ = {raw_count(0), raw_count(1)};
  last_count_ = encoder_offset_;
  last_activity_ = now_;
  next_tick_ = now_ + kTick;
}

void Md25Core::write_speed(int index, std::uint8_t value) { speed_regs_[index] = value; }

bool Md25Core::write_acceleration(std::uint8_t value) {
  if (value < 1 || value > 10) {
    events_.emit(name_, "invalid_acceleration",
                 fmt::format("acceleration {} outside 1..10 ignored (kept {})", value, accel_));
    return false;
  }
  accel_ = value;
  return true;
}

bool Md25Core::write_mode(std::uint8_t value) {
  if (value > 3) {
    events_.emit(name_, "invalid_mode",
                 fmt::format("mode {} outside 0..3 ignored (kept {})", value, mode_));
    return false;
  }
  mode_ = value;
  return true;
}

void Md25Core::set_watchdog(bool on) {
  watchdog_enabled_ = on;
  watchdog_tripped_ = false;
}

void Md25Core::reset_encoders() {
  encoder_offset_ = {raw_count(0), raw_count(1)};
  last_count_ = encoder_offset_;
}

std::int64_t Md25Core::raw_count(int index) const {
  return static_cast<std::int64_t>(std::floor(inputs_.wheel_angle_rad[index] *
                                              options_.counts_per_turn / (2.0 * std::numbers::pi)));
}

std::int32_t Md25Core::encoder(int index) const {
  const auto diff = static_cast<std::uint64_t>(raw_count(index) - encoder_offset_[index]);
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(diff));  // 32-bit wrap
}

double Md25Core::battery_terminal_v() const {
  const double load = std::abs(inputs_.motor_current_a[0]) + std::abs(inputs_.motor_current_a[1]) +
                      options_.logic_current_a;
  return std::max(
      0.0, options_.battery_open_circuit_v - options_.battery_internal_resistance_ohm * load);
}

std::uint8_t Md25Core::battery_register() const {
  return static_cast<std::uint8_t>(std::clamp(std::lround(battery_terminal_v() * 10.0), 0L, 255L));
}

std::uint8_t Md25Core::current_register(int index) const {
  return static_cast<std::uint8_t>(
      std::clamp(std::lround(std::abs(inputs_.motor_current_a[index]) * 10.0), 0L, 255L));
}

std::array<int, 2> Md25Core::targets() const {
  const bool signed_mode = mode_ == 1 || mode_ == 3;
  auto decode = [signed_mode](std::uint8_t v) {
    return signed_mode ? static_cast<int>(static_cast<std::int8_t>(v)) : static_cast<int>(v) - 128;
  };
  const int a = decode(speed_regs_[0]);
  const int b = decode(speed_regs_[1]);
  if (mode_ <= 1) return {a, b};
  return mix(a, b);
}

void Md25Core::tick() {
  if (watchdog_enabled_ && !watchdog_tripped_ && now_ - last_activity_ >= kWatchdog) {
    watchdog_tripped_ = true;
    const std::uint8_t stop = (mode_ == 1 || mode_ == 3) ? 0 : 128;
    speed_regs_ = {stop, stop};
    level_ = {0, 0};
    integral_ = {0.0, 0.0};
    events_.emit(name_, "watchdog_stop", "no communication for 2 s: both motors stopped");
  }
  const std::array<int, 2> target = targets();
  for (int m = 0; m < 2; ++m) {
    // §1.5: every 25 ms the power steps toward the target by the acceleration value.
    const int diff = target[m] - level_[m];
    const int step = std::min<int>(accel_, std::abs(diff));
    level_[m] += diff > 0 ? step : -step;

    const double open_loop = std::clamp(level_[m] / 127.0, -1.0, 1.0);
    const std::int64_t count = raw_count(m);
    if (!regulation_ || level_[m] == 0) {
      duty_[m] = level_[m] == 0 ? 0.0 : open_loop;
      integral_[m] = 0.0;
    } else {
      const double measured_rpm = static_cast<double>(count - last_count_[m]) /
                                  options_.counts_per_turn / kTickSeconds * 60.0;
      const double error = (open_loop * options_.regulation_full_scale_rpm - measured_rpm) /
                           options_.regulation_full_scale_rpm;
      integral_[m] =
          std::clamp(integral_[m] + options_.regulation_ki * error * kTickSeconds, -1.0, 1.0);
      duty_[m] = std::clamp(open_loop + options_.regulation_kp * error + integral_[m], -1.0, 1.0);
    }
    last_count_[m] = count;
  }
}

void Md25Core::advance(SimTime now) {
  while (next_tick_ <= now) {
    now_ = next_tick_;
    tick();
    next_tick_ += kTick;
  }
  now_ = std::max(now_, now);
}

Md25Outputs Md25Core::outputs() const {
  Md25Outputs out;
  out.battery_v = battery_terminal_v();
  for (int m = 0; m < 2; ++m) {
    out.duty[m] = duty_[m];
    out.motor_voltage_v[m] = duty_[m] * out.battery_v;
  }
  return out;
}

}  // namespace hil::emulator
