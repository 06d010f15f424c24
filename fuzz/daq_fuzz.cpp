// SPDX-License-Identifier: MIT
// libFuzzer target: whatever DAQ requests a client sends, the World with two PCI-6221 boards
// (and faults on their AI, AO and counter channels and Dev2's sample clock) must not crash or
// hang. Input: a sequence of
// [time step byte][encoded DaqRequest payload length u8][payload], decoded by the wire decoder and
// served like `hil serve` does.
#include <cstdint>
#include <span>
#include <string>

#include "emulator/daq_service.hpp"
#include "emulator/scenario.hpp"
#include "emulator/world.hpp"

namespace {
const char* kScenario = R"(
[plant]
type = "double_pendulum"
[[device]]
name = "Dev1"
type = "pci6221"
[device.options]
ctr0_pulses_per_rev = 500
ctr1_pulses_per_rev = 2000
[[device]]
name = "Dev2"
type = "pci6221"
[device.options]
ctr0_pulses_per_m = 12500
[[device]]
name = "amp"
type = "sabertooth"
[[wire]]
from = "plant.motor_angle_rad"
to = "Dev1.ctr0_encoder"
[[wire]]
from = "plant.theta1_rad"
to = "Dev1.ctr1_encoder"
[[wire]]
from = "plant.x_m"
to = "Dev2.ctr0_encoder"
[[wire]]
from = "Dev1.ao0"
to = "amp.input_v"
[[wire]]
from = "amp.output_v"
to = "plant.v"
[[wire]]
from = "plant.theta2_rad"
to = "Dev1.ai3"
[[fault]]
name = "ai-hiss"
target = "Dev1/ai3"
kind = "noise"
stddev = 0.05
burst = { enter = 0.1, leave = 0.3 }
[[fault]]
name = "ai-spikes"
target = "Dev1/ai0"
kind = "spike"
amplitude = 2.0
every_n = 7
[[fault]]
name = "ao-clip"
target = "Dev1/ao0"
kind = "clipped"
min_v = -3.0
max_v = 3.0
[[fault]]
name = "lost-edges"
target = "Dev1/ctr0"
kind = "missed_counts"
probability = 0.2
[[fault]]
name = "bounce"
target = "Dev2/ctr0"
kind = "spurious_counts"
every_n = 5
[[fault]]
name = "wobbly-clock"
target = "Dev2"
kind = "clock_jitter"
jitter_ms = 0.3
correlation = 0.9
)";
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace hil;
  static const emulator::Scenario scenario = emulator::parse_scenario(kScenario, "fuzz.toml");
  emulator::World world(scenario);
  std::size_t i = 0;
  emulator::SimTime t{0};
  while (i + 2 <= size) {
    t += std::chrono::microseconds(data[i++] * 100);
    world.advance_to(t);
    const std::size_t len = data[i++];
    const std::size_t n = std::min(len, size - i);
    std::string error;
    const auto body = protocol::wire::decode_body(protocol::wire::MessageType::kDaqRequest,
                                                  std::span(data + i, n), error);
    i += n;
    if (!body) continue;
    (void)emulator::serve_daq(world, std::get<protocol::wire::DaqRequest>(*body));
  }
  return 0;
}
