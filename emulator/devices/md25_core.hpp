// SPDX-License-Identifier: MIT
// Devantech MD25 dual H-bridge: the behaviour behind both front ends (speeds, mixing, the
// acceleration ramp, speed regulation, the 2 s watchdog, encoders, battery and currents).
// Source: Robot Electronics "MD25 - Dual 12 V 2.8 A H-Bridge Motor Drive" I2C and serial
// documentation (docs/references/devices.md §1).
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "emulator/event_sink.hpp"
#include "plants/param_table.hpp"

namespace hil::emulator {

/// Options a scenario may set for one MD25. Defaults are the datasheet's where it has one.
struct Md25Options {
  std::uint8_t software_revision = 1;  ///< Reg 13: the I2C page says 1, the serial page 4 (§5 #1).
  double battery_open_circuit_v = 12.0;          ///< Battery EMF [V].
  double battery_internal_resistance_ohm = 0.1;  ///< Source resistance [Ω] (sag under load).
  double logic_current_a = 0.05;                 ///< Board + encoders draw on the battery [A].
  double counts_per_turn = 360.0;                ///< EMG30: 360 counts per output-shaft turn.
  /// Speed regulation model (ours; the datasheet only says it exists, §1.4): a PI loop on the
  /// encoder speed measured over each 25 ms ramp tick. Level ±127 demands ±full scale.
  double regulation_full_scale_rpm = 200.0;  ///< EMG30 measured off-load maximum at 12 V.
  double regulation_kp = 0.5;                ///< Duty per unit of (speed error / full scale).
  double regulation_ki = 6.0;  ///< Duty per second per unit of (speed error / full scale).
  void validate() const;       ///< Throws std::invalid_argument naming the bad option.
};

namespace md25 {
/// The options of Md25Options as a scenario's [device.options] names them (docs/types.md).
inline constexpr std::array<plants::Param<Md25Options>, 8> kOptions{{
    {"software_revision", &Md25Options::software_revision, 0, 255, "",
     "register 13 (the I2C page says 1, the serial page 4)"},
    {"battery_open_circuit_v", &Md25Options::battery_open_circuit_v, 0.1, 30.0, "V", "battery EMF"},
    {"battery_internal_resistance_ohm", &Md25Options::battery_internal_resistance_ohm, 0.0, 10.0,
     "ohm", "battery source resistance (the voltage sags under load)"},
    {"logic_current_a", &Md25Options::logic_current_a, 0.0, 5.0, "A",
     "board and encoders' draw on the battery"},
    {"counts_per_turn", &Md25Options::counts_per_turn, 1.0, 1e6, "",
     "encoder counts per output-shaft turn (EMG30: 360)"},
    {"regulation_full_scale_rpm", &Md25Options::regulation_full_scale_rpm, 1.0, 1e5, "rpm",
     "speed regulation (ours): the speed level ±127 demands"},
    {"regulation_kp", &Md25Options::regulation_kp, 0.0, 100.0, "",
     "speed regulation (ours): duty per unit of speed error / full scale"},
    {"regulation_ki", &Md25Options::regulation_ki, 0.0, 1000.0, "1/s",
     "speed regulation (ours): duty per second per unit of speed error / full scale"},
}};
}  // namespace md25

/// Outputs at the device edge, SI units.
struct Md25Outputs {
  std::array<double, 2> motor_voltage_v{};  ///< Applied to each motor, + = forward.
  std::array<double, 2> duty{};             ///< -1..1.
  double battery_v = 0.0;                   ///< Terminal voltage.
};

/// Physical inputs from the plant.
struct Md25Inputs {
  std::array<double, 2> wheel_angle_rad{};  ///< Output-shaft angles.
  std::array<double, 2> motor_current_a{};
};

class Md25Core final {
 public:
  /// Every event kind this core emits (World checks each emitted kind against it).
  static constexpr std::array<std::string_view, 3> kEventKinds{"invalid_acceleration",
                                                               "invalid_mode", "watchdog_stop"};
  static constexpr SimTime kTick = std::chrono::milliseconds(25);  ///< Ramp step period.
  static constexpr SimTime kWatchdog = std::chrono::seconds(2);    ///< Comms timeout.

  explicit Md25Core(Md25Options options = {}, EventSink& events = NullEventSink::instance(),
                    std::string name = "md25");

  void reset();  ///< Power-on state (§1.8).
  void set_inputs(const Md25Inputs& inputs) { inputs_ = inputs; }
  [[nodiscard]] Md25Outputs outputs() const;
  /// Runs ramp ticks, regulation and the watchdog up to `now`.
  void advance(SimTime now);
  /// Any host access to the board: feeds the watchdog.
  void note_activity() { last_activity_ = now_; }

  // Register-level operations shared by the I2C and serial front ends.
  void write_speed(int index, std::uint8_t value);  ///< index 0 = Speed1, 1 = Speed2/Turn.
  [[nodiscard]] std::uint8_t speed(int index) const { return speed_regs_[index]; }
  /// Returns false (register unchanged, event logged) when outside 1..10.
  bool write_acceleration(std::uint8_t value);
  [[nodiscard]] std::uint8_t acceleration() const { return accel_; }
  /// Returns false (unchanged, event logged) when outside 0..3.
  bool write_mode(std::uint8_t value);
  [[nodiscard]] std::uint8_t mode() const { return mode_; }
  void reset_encoders();
  void set_regulation(bool on) { regulation_ = on; }
  void set_watchdog(bool on);
  [[nodiscard]] bool regulation() const { return regulation_; }
  [[nodiscard]] bool watchdog() const { return watchdog_enabled_; }
  /// Signed 32-bit encoder count, + = forward.
  [[nodiscard]] std::int32_t encoder(int index) const;
  [[nodiscard]] std::uint8_t battery_register() const;           ///< Volts × 10.
  [[nodiscard]] std::uint8_t current_register(int index) const;  ///< Amps × 10.
  [[nodiscard]] const Md25Options& options() const { return options_; }
  [[nodiscard]] EventSink& events() const { return events_; }
  [[nodiscard]] const std::string& name() const { return name_; }
  /// The power level (-128..127) each motor is ramping through.
  [[nodiscard]] int level(int index) const { return level_[index]; }

 private:
  [[nodiscard]] std::array<int, 2> targets() const;  // after mode decoding and turn mixing
  void tick();
  [[nodiscard]] double battery_terminal_v() const;
  [[nodiscard]] std::int64_t raw_count(int index) const;

  Md25Options options_;
  EventSink& events_;
  std::string name_;
  Md25Inputs inputs_;
  SimTime now_{0};
  SimTime next_tick_{kTick};
  SimTime last_activity_{0};
  std::array<std::uint8_t, 2> speed_regs_{128, 128};
  std::uint8_t accel_ = 5;
  std::uint8_t mode_ = 0;
  bool regulation_ = true;
  bool watchdog_enabled_ = true;
  bool watchdog_tripped_ = false;
  std::array<int, 2> level_{};
  std::array<double, 2> duty_{};
  std::array<double, 2> integral_{};
  std::array<std::int64_t, 2> encoder_offset_{};
  std::array<std::int64_t, 2> last_count_{};
};

}  // namespace hil::emulator
