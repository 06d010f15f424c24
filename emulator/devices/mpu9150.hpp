// SPDX-License-Identifier: MIT
// InvenSense MPU-9150: MPU-6050-class accelerometer/gyroscope core (RM-MPU-6000A-00 rev 4.2,
// PS-MPU-6000A-00 rev 3.4; docs/references/devices.md §2) with the AK8975 die as a child target that appears
// on the host bus at 0x0C while INT_PIN_CFG.I2C_BYPASS_EN = 1 and USER_CTRL.I2C_MST_EN = 0.
#pragma once

#include <array>
#include <random>
#include <cstdint>
#include <string>

#include "emulator/devices/ak8975.hpp"
#include "emulator/devices/mpu9150_registers.hpp"
#include "emulator/event_sink.hpp"
#include "emulator/i2c_bus.hpp"
#include "emulator/i2c_target.hpp"
#include "emulator/register_file.hpp"

namespace hil::emulator {

struct Vec3 {
  double x = 0.0, y = 0.0, z = 0.0;
};

/// The analog side of the part. Defaults are the datasheet's (PS-MPU-6000A-00 rev 3.4 §6.1-6.2):
/// noise densities on, DLPF dynamics on, ideal sensitivity and offsets (set them, or read the
/// tolerances in docs/models.md), plausible factory trims.
struct Mpu9150Options {
  bool dlpf = true;                    ///< DLPF_CFG as filters with the table's group delays
  bool noise = true;                   ///< white noise at the configured densities
  double gyro_noise_dps_per_rthz = 0.005;   ///< rate noise density [°/s/√Hz]
  double accel_noise_ug_per_rthz = 400.0;   ///< accelerometer noise density [µg/√Hz]
  std::array<double, 3> gyro_offset_dps{};       ///< zero-rate output (ZRO), ±20 °/s on parts
  std::array<double, 3> accel_offset_mg{};       ///< zero-g output, ±50 mg X/Y, ±80 mg Z on parts
  std::array<double, 3> gyro_sensitivity_error_pct{};   ///< ±3 % on parts
  std::array<double, 3> accel_sensitivity_error_pct{};  ///< ±3 % on parts
  double cross_axis_pct = 0.0;         ///< each axis picks up this share of the other two (±2 %)
  bool factory_trims = true;           ///< non-zero trim and self-test registers, as a real part
  std::uint64_t seed = 1;              ///< the noise generator's seed
  /// No filters, no noise, no trims: exact values for register-semantics tests.
  static Mpu9150Options ideal() {
    Mpu9150Options o;
    o.dlpf = o.noise = o.factory_trims = false;
    return o;
  }
};

class Mpu9150 final : public I2cTarget {
 public:
  /// Every event kind the MPU-9150 emits under its own name (its AK8975 adds Ak8975::kEventKinds).
  static constexpr std::array<std::string_view, 8> kEventKinds{"write_read_only", "write_unmapped", "device_reset",
                                                               "sleep",           "wake",           "bypass_conflict",
                                                               "bypass_on",       "bypass_off"};
  static constexpr std::uint8_t kDefaultAddress = 0x68;
  static constexpr double kStandardGravity = 9.80665;  ///< 1 g [m/s²] for LSB/g scaling.

  /// Physical truth at the sensor, in the MPU's own axes.
  struct Inputs {
    Vec3 specific_force_mps2{0.0, 0.0, kStandardGravity};  ///< At rest face up: +1 g on Z.
    Vec3 angular_rate_radps{};
    double die_temperature_c = 25.0;
  };

  explicit Mpu9150(Mpu9150Options options = {}, Ak8975Options mag_options = {},
                   EventSink& events = NullEventSink::instance(), std::string name = "mpu9150");
  ~Mpu9150() override;

  /// Puts the MPU on `bus` at `address` and lets it attach/detach its AK8975 there.
  void attach_to(I2cBus& bus, std::uint8_t address = kDefaultAddress);
  void set_inputs(const Inputs& inputs) { inputs_ = inputs; }
  [[nodiscard]] Ak8975& magnetometer() { return mag_; }
  void reset();  ///< Power-on state: every reset value, asleep, pointer 0.
  /// Runs the sample clock (and the magnetometer) up to `now`.
  void advance(SimTime now);

  /// Sample rate from SMPLRT_DIV and DLPF_CFG, Hz (§2.4); 0 while no samples are produced.
  [[nodiscard]] double sample_rate_hz() const;
  [[nodiscard]] bool asleep() const;
  [[nodiscard]] bool magnetometer_visible() const { return mag_visible_; }
  [[nodiscard]] std::size_t fifo_count() const { return fifo_count_; }

  Ack on_start(Direction direction) override;
  Ack on_write(std::uint8_t byte) override;
  std::uint8_t on_read() override;
  void on_stop() override {}

 private:
  void latch_outputs();
  void on_register_write(std::uint8_t address, std::uint8_t old_value, std::uint8_t new_value);
  void take_sample();
  void update_magnetometer_visibility();
  void internal_tick(bool accel_tick);
  void apply_trims();
  double gaussian();
  void fifo_push(const std::uint8_t* data, std::size_t n);
  std::uint8_t fifo_pop();
  void fifo_append_sample();
  void run_aux_master();
  [[nodiscard]] SimTime sample_period() const;

  Mpu9150Options options_;
  EventSink& events_;
  std::string name_;
  RegisterFile registers_{mpu9150::kRegisters};
  RegisterPointer pointer_;
  Ak8975 mag_;
  I2cBus* bus_ = nullptr;
  I2cBus aux_{protocol::AdapterProfile{protocol::AdapterKind::kGeneric, 400'000}};  // the MPU's own I2C master bus
  static constexpr std::size_t kFifoSize = 1024;
  std::array<std::uint8_t, kFifoSize> fifo_{};
  std::size_t fifo_head_ = 0, fifo_count_ = 0;
  std::uint8_t fifo_last_ = 0;            // re-returned when the FIFO is empty
  std::uint16_t fifo_count_latched_ = 0;  // FIFO_COUNTH read latches the pair
  std::uint32_t sample_index_ = 0;        // for the aux master's delay divider
  // Signal path: internal ticks at the gyro output rate, the accelerometer at 1 kHz.
  SimTime next_tick_{0};
  SimTime next_accel_tick_{0};
  std::uint32_t gyro_ticks_ = 0;          // since the last sample
  bool filters_primed_ = false;
  std::array<std::array<double, 2>, 6> filter_{};  // two one-pole stages per axis (accel xyz, gyro xyz)
  std::mt19937_64 rng_;
  Inputs inputs_;
  std::array<std::uint8_t, 14> internal_{};  // ACCEL_XOUT_H..GYRO_ZOUT_L, updated per sample
  std::array<std::uint8_t, 14> latched_{};   // what a burst read sees
  SimTime now_{0};
  SimTime next_sample_{0};
  bool sampling_ = false;
  bool cycle_mode_ = false;
  bool mag_visible_ = false;
};

}  // namespace hil::emulator
