// SPDX-License-Identifier: MIT
// Embeds an installed hil-bridge's World: loads the MD25 bench scenario, drives motor 1 the way
// a controller would over I2C and reads the MD25's registers back (Devantech MD25 I2C page:
// address 0xB0 = 7-bit 0x58; register 0 speed 1, mode 0: 128 stop, 255 full forward; registers
// 2-5 encoder 1, big-endian, counts up driving forward; register 13 software revision).
// Prints "encoder1 N revision R" and exits 0 only when the motor moved and the revision is the
// I2C page's 1. Usage: consumer SCENARIO
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <vector>

#include "emulator/scenario.hpp"
#include "emulator/world.hpp"

namespace {

constexpr std::uint8_t kBus = 1;
constexpr std::uint16_t kMd25 = 0x58;

std::vector<std::uint8_t> read_registers(hil::emulator::World& world, std::uint8_t first,
                                         std::size_t count) {
  std::vector<hil::protocol::I2cMessage> messages{
      {kMd25, 0, {first}},
      {kMd25, hil::protocol::msg_flags::kRead, std::vector<std::uint8_t>(count)}};
  const auto result = world.transfer(kBus, messages);
  if (result.status != hil::protocol::I2cStatus::kOk) {
    std::fprintf(stderr, "consumer: reading register %u failed\n", first);
    return {};
  }
  return messages[1].data;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer SCENARIO\n");
    return 2;
  }
  try {
    hil::emulator::World world(hil::emulator::load_scenario(argv[1]));
    std::vector<hil::protocol::I2cMessage> drive{{kMd25, 0, {0, 255}}};  // speed 1 = full forward
    if (world.transfer(kBus, drive).status != hil::protocol::I2cStatus::kOk) {
      std::fprintf(stderr, "consumer: the speed write failed\n");
      return 1;
    }
    world.advance_to(world.now() + std::chrono::seconds(1));
    const auto encoder = read_registers(world, 2, 4);
    const auto revision = read_registers(world, 13, 1);
    if (encoder.size() != 4 || revision.size() != 1) return 1;
    const auto counts = static_cast<std::int32_t>(
        (std::uint32_t{encoder[0]} << 24) | (std::uint32_t{encoder[1]} << 16) |
        (std::uint32_t{encoder[2]} << 8) | std::uint32_t{encoder[3]});
    std::printf("encoder1 %d revision %u\n", counts, revision[0]);
    return counts > 0 && revision[0] == 1 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
}
