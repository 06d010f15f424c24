// SPDX-License-Identifier: MIT
// AKM AK8975 3-axis magnetometer (datasheet MS1187-E-02, 2010/05; docs/references/devices.md §2.10), the die
// inside the MPU-9150 at 0x0C. Field inputs are in the AK8975's own axes, in µT.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "emulator/event_sink.hpp"
#include "emulator/i2c_target.hpp"
#include "emulator/register_file.hpp"

namespace hil::emulator {

namespace ak8975 {
inline constexpr std::uint8_t kAddress = 0x0C;
inline constexpr std::uint8_t kWia = 0x00, kInfo = 0x01, kSt1 = 0x02, kHxl = 0x03, kHzh = 0x08,
                              kSt2 = 0x09, kCntl = 0x0A, kAstc = 0x0C, kAsax = 0x10, kAsaz = 0x12;
inline constexpr std::uint8_t kWiaValue = 0x48;
inline constexpr std::uint8_t kModePowerDown = 0x0, kModeSingle = 0x1, kModeSelfTest = 0x8,
                              kModeFuseRom = 0xF;
inline constexpr std::uint8_t kDrdy = 0x01;  // ST1[0]
inline constexpr std::uint8_t kDerr = 0x04;  // ST2[2]
inline constexpr std::uint8_t kHofl = 0x08;  // ST2[3]
inline constexpr double kMicroteslaPerLsb = 0.3;
inline constexpr std::array kRegisters{
    RegisterSpec{.address = 0x00, .name = "WIA", .reset_value = kWiaValue, .access = Access::kReadOnly},
    RegisterSpec{.address = 0x01, .name = "INFO", .access = Access::kReadOnly},
    RegisterSpec{.address = 0x02, .name = "ST1", .access = Access::kReadOnly},
    RegisterSpec{.address = 0x03, .name = "HXL", .access = Access::kReadOnly},
    RegisterSpec{.address = 0x04, .name = "HXH", .access = Access::kReadOnly},
    RegisterSpec{.address = 0x05, .name = "HYL", .access = Access::kReadOnly},
    RegisterSpec{.address = 0x06, .name = "HYH", .access = Access::kReadOnly},
    RegisterSpec{.address = 0x07, .name = "HZL", .access = Access::kReadOnly},
    RegisterSpec{.address = 0x08, .name = "HZH", .access = Access::kReadOnly},
    RegisterSpec{.address = 0x09, .name = "ST2", .access = Access::kReadOnly},
    RegisterSpec{.address = 0x0A, .name = "CNTL", .writable_mask = 0x0F},
    RegisterSpec{.address = 0x0B, .name = "RSV"},
    RegisterSpec{.address = 0x0C, .name = "ASTC", .writable_mask = 0x40},
    RegisterSpec{.address = 0x0D, .name = "TS1"},
    RegisterSpec{.address = 0x0E, .name = "TS2"},
    RegisterSpec{.address = 0x0F, .name = "I2CDIS", .writable_mask = 0x01},
    RegisterSpec{.address = 0x10, .name = "ASAX", .access = Access::kReadOnly},
    RegisterSpec{.address = 0x11, .name = "ASAY", .access = Access::kReadOnly},
    RegisterSpec{.address = 0x12, .name = "ASAZ", .access = Access::kReadOnly},
};
/// Burst reads wrap 0x0C -> 0x00 and 0x12 -> 0x10.
std::uint8_t next_address(std::uint8_t address);
}  // namespace ak8975

struct Ak8975Options {
  /// Fuse-ROM sensitivity adjustment per axis (ASAX/Y/Z); 128 means no correction.
  std::array<std::uint8_t, 3> asa{128, 128, 128};
  /// Single-measurement time; datasheet 7.3 ms typical, 9 ms max ([R], §5 #14).
  SimTime measurement_time{std::chrono::microseconds(7300)};
  /// Self-test field, µT, applied when MODE = self-test and ASTC.SELF = 1 (inside the pass
  /// windows HX, HY in -100..100 LSB, HZ in -1000..-300 LSB, [R]).
  std::array<double, 3> self_test_field_ut{0.0, 0.0, -180.0};
};

class Ak8975 final : public I2cTarget {
 public:
  /// Every event kind the AK8975 emits (under "<imu>.mag").
  static constexpr std::array<std::string_view, 3> kEventKinds{"write_read_only", "invalid_mode",
                                                               "mode_change_without_power_down"};
  explicit Ak8975(Ak8975Options options = {}, EventSink& events = NullEventSink::instance(),
                  std::string name = "ak8975");

  /// Magnetic flux density along the AK8975's axes, µT.
  void set_field(const std::array<double, 3>& field_ut) { field_ut_ = field_ut; }
  void reset();
  void advance(SimTime now);
  [[nodiscard]] bool measuring() const { return measuring_; }

  Ack on_start(Direction direction) override;
  Ack on_write(std::uint8_t byte) override;
  std::uint8_t on_read() override;
  void on_stop() override {}

 private:
  void start_measurement(bool self_test);
  void complete_measurement();

  Ak8975Options options_;
  EventSink& events_;
  std::string name_;
  RegisterFile registers_{ak8975::kRegisters};
  RegisterPointer pointer_{&ak8975::next_address};
  std::array<double, 3> field_ut_{};
  SimTime now_{0};
  SimTime done_at_{0};
  bool measuring_ = false;
  bool self_test_ = false;
};

}  // namespace hil::emulator
