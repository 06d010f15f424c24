// SPDX-License-Identifier: MIT
// libFuzzer target: whatever a client sends, the emulated bench rig (MD25, MPU-9150, AK8975)
// must not crash, with bus, signal and device faults acting on the transfers, wires and samples
// (docs/faults.md).
// Input: a sequence of transactions on bus 1, each
//   [time step byte][message count byte][per message: address, flags byte, length, data...].
#include <cstdint>
#include <vector>

#include "emulator/scenario.hpp"
#include "emulator/world.hpp"

namespace {
const char* kScenario = R"(
[plant]
type = "bench"
[[bus]]
number = 1
adapter = "generic"
[[device]]
name = "md25"
type = "md25"
[[device]]
name = "imu"
type = "mpu9150"
[[wire]]
from = "md25.motor1_voltage_v"
to = "plant.left_voltage_v"
[[wire]]
from = "plant.left_angle_rad"
to = "md25.encoder1_angle_rad"
[[wire]]
from = "plant.imu_accel_z_mps2"
to = "imu.accel_z_mps2"
[[fault]]
name = "flaky-data"
target = "i2c-1/0x58"
kind = "nack_data"
byte = 2
probability = 0.3
[[fault]]
name = "hangs"
target = "i2c-1/0x58"
kind = "timeout"
every_n = 11
[[fault]]
name = "stale-imu"
target = "i2c-1/0x68/0x3b..0x48"
kind = "stale"
probability = 0.5
[[fault]]
name = "flips"
target = "i2c-1/0x68"
kind = "bitflip"
bit_rate = 0.01
[[fault]]
name = "drops"
target = "i2c-1/0x68"
kind = "nack_address"
every_n = 7
[[fault]]
name = "late"
target = "i2c-1"
kind = "delay"
distribution = "normal"
delay_ms = 1
jitter_ms = 0.5
probability = 0.2
[[fault]]
name = "lag"
target = "plant.left_voltage_v"
kind = "delay"
delay_ms = 3.3
[[fault]]
name = "hiss"
target = "imu.accel_z_mps2"
kind = "noise"
stddev = 0.1
[[fault]]
name = "lossy-imu"
target = "imu"
kind = "dropout"
probability = 0.3
)";
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace hil;
  static const emulator::Scenario scenario = emulator::parse_scenario(kScenario, "fuzz.toml");
  emulator::World world(scenario);
  std::size_t i = 0;
  auto next = [&]() -> std::uint8_t { return i < size ? data[i++] : 0; };
  emulator::SimTime t{0};
  while (i < size) {
    t += std::chrono::microseconds(next() * 200);
    world.advance_to(t);
    const std::size_t count = 1 + next() % 4;
    std::vector<protocol::I2cMessage> messages;
    for (std::size_t m = 0; m < count && i < size; ++m) {
      protocol::I2cMessage msg;
      const std::uint8_t sel = next();
      // Mostly the devices that exist (and the AK8975 when bypassed), sometimes anything.
      static constexpr std::uint8_t kAddresses[] = {0x58, 0x68, 0x0C, 0x59};
      msg.address = sel < 200 ? kAddresses[sel % 4] : sel & 0x7F;
      const std::uint8_t f = next();
      msg.flags = static_cast<std::uint16_t>((f & 1 ? protocol::msg_flags::kRead : 0) |
                                             (f & 2 ? protocol::msg_flags::kRecvLen : 0));
      const std::size_t len = next() % 40;
      if (msg.is_read()) {
        msg.data.assign(std::max<std::size_t>(len, (f & 2) ? 1 : 0), 0);
      } else {
        for (std::size_t b = 0; b < len; ++b) msg.data.push_back(next());
      }
      messages.push_back(std::move(msg));
    }
    (void)world.transfer(1, messages);
  }
  return 0;
}
