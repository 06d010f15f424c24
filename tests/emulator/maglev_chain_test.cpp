// SPDX-License-Identifier: MIT
// The maglev signal chain: optical gap sensor → PCI-6221 AI, AO → coil amplifier → plant, with
// hand-computed volts, clipping and the DAQ's quantisation on the chosen ranges.
#include <gtest/gtest.h>

#include <cmath>

#include "emulator/daq_service.hpp"
#include "emulator/devices/pci6221.hpp"
#include "emulator/devices/signal_chain.hpp"
#include "emulator/scenario.hpp"
#include "emulator/world.hpp"
#include "test_support.hpp"

namespace hil::emulator {
namespace {

namespace wire = protocol::wire;
using protocol::daq::ChannelKind;
using namespace std::chrono_literals;

TEST(OpticalSensorTest, VoltsRiseAsTheGapShrinks) {
  const OpticalSensorOptions o;  // B = 1.14 V/mm, 5 V at 8 mm, 0-10 V
  EXPECT_DOUBLE_EQ(optical_sensor_volts(o, 0.008), 5.0);
  EXPECT_NEAR(optical_sensor_volts(o, 0.007), 6.14, 1e-12);  // 1 mm closer: +1.14 V
  EXPECT_NEAR(optical_sensor_volts(o, 0.012), 0.44, 1e-12);  // 4 mm further: −4.56 V
  EXPECT_DOUBLE_EQ(optical_sensor_volts(o, 0.002), 10.0);    // 5 + 6.84 clipped at 10 V
  EXPECT_DOUBLE_EQ(optical_sensor_volts(o, 0.020), 0.0);     // 5 − 13.68 clipped at 0 V
  EXPECT_DOUBLE_EQ(optical_sensor_volts(o, NAN), 0.0);
}

TEST(CoilAmplifierTest, GainOfFourClippedToTheSupply) {
  const CoilAmplifierOptions o;                              // 4 V/V, 0-40 V
  EXPECT_NEAR(coil_amplifier_volts(o, 5.32), 21.28, 1e-12);  // R i0: the equilibrium
  EXPECT_DOUBLE_EQ(coil_amplifier_volts(o, 12.0), 40.0);
  EXPECT_DOUBLE_EQ(coil_amplifier_volts(o, -1.0), 0.0);
  EXPECT_DOUBLE_EQ(coil_amplifier_volts(o, NAN), 0.0);
}

const char* kChain = R"(
[time]
step_ms = 0.1
[plant]
type = "maglev"
[plant.params]
initial_gap_m = 0.0075
hold_s = 100.0
[[device]]
name = "Dev1"
type = "pci6221"
[[device]]
name = "sensor"
type = "optical_gap_sensor"
[[device]]
name = "amp"
type = "coil_amplifier"
[device.options]
slew_v_per_us = 0.01
[[wire]]
from = "plant.gap_m"
to = "sensor.gap_m"
[[wire]]
from = "sensor.volts"
to = "Dev1.ai0"
[[wire]]
from = "Dev1.ao0"
to = "amp.input_v"
[[wire]]
from = "amp.coil_v"
to = "plant.coil_v"
)";

constexpr auto request = test::daq_request;

TEST(MaglevChainTest, SensorVoltsReachTheAiQuantisedOnTheChosenRange) {
  World world(parse_scenario(kChain, "chain.toml"));
  world.advance_to(1ms);
  // Ball held at 7.5 mm: 5 + 1.14 × 0.5 = 5.57 V.
  EXPECT_NEAR(world.signal("sensor.volts"), 5.57, 1e-12);
  // ±10 V range, 20 V / 65536 = 305.18 µV per code: 5.57 V → code round(18251.78) = 18252.
  auto q = request(wire::DaqOp::kSample, {{.kind = ChannelKind::kAi, .index = 0}});
  auto r = serve_daq(world, q);
  ASSERT_EQ(r.status, 0) << r.message;
  EXPECT_EQ(static_cast<std::int32_t>(r.values.at(0)), 18252);
  // ±5 V range: 5.57 V is beyond full scale, the ADC saturates at +32767.
  q.channels[0].range = 1;
  r = serve_daq(world, q);
  EXPECT_EQ(static_cast<std::int32_t>(r.values.at(0)), 32767);
}

TEST(MaglevChainTest, AoCodeThroughTheAmplifierWithItsSlewLimit) {
  World world(parse_scenario(kChain, "chain.toml"));
  world.advance_to(1ms);
  // 5.32 V on the ±10 V DAC: code round(5.32 / 305.18 µV) = 17433 → 5.320129 V → ×4 = 21.2805 V.
  const std::int32_t code = Pci6221::ao_code_for(5.32);
  EXPECT_EQ(code, 17433);
  auto r = serve_daq(
      world, request(wire::DaqOp::kWrite,
                     {{.kind = ChannelKind::kAo, .value = static_cast<std::uint32_t>(code)}}));
  ASSERT_EQ(r.status, 0) << r.message;
  const double target = 4.0 * 17433 * 20.0 / 65536.0;
  // 0.01 V/µs = 10 V/ms: from 0 V the output needs 2.128 ms to reach 21.28 V.
  world.advance_to(2ms);  // ≈ 1 ms of slewing (the write takes effect at the next plant step)
  EXPECT_NEAR(world.signal("amp.coil_v"), 10.0, 1.01);
  world.advance_to(5ms);
  EXPECT_NEAR(world.signal("amp.coil_v"), target, 1e-9);
  EXPECT_NEAR(target, 21.2805, 1e-4);
}

TEST(MaglevChainTest, SensorNoiseIsSeededWhiteNoiseOfTheGivenRms) {
  std::string text = kChain;
  const std::string type_line = "type = \"optical_gap_sensor\"";
  text.replace(text.find(type_line), type_line.size(),
               type_line + "\n[device.options]\nnoise_v_rms = 0.01\nseed = 7");
  auto samples = [&] {
    World world(parse_scenario(text, "chain.toml"));
    std::vector<double> v;
    for (int k = 1; k <= 20000; ++k) {
      world.advance_to(SimTime(k * 100'000));  // one plant step (0.1 ms) each
      v.push_back(world.signal("sensor.volts") - 5.57);
    }
    return v;
  };
  const auto a = samples(), b = samples();
  EXPECT_EQ(a, b);  // same seed, same noise, bit for bit
  double sum = 0, sq = 0, lag = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sum += a[i];
    sq += a[i] * a[i];
    if (i > 0) lag += a[i] * a[i - 1];
  }
  const double n = static_cast<double>(a.size());
  EXPECT_NEAR(sum / n, 0.0, 3 * 0.01 / std::sqrt(n) + 1e-6);
  EXPECT_NEAR(std::sqrt(sq / n), 0.01, 0.0005);
  EXPECT_NEAR(lag / sq, 0.0, 0.03);  // white: successive samples uncorrelated
}

TEST(MaglevChainTest, ScenarioErrorsNameTheOption) {
  std::string text = kChain;
  text.replace(text.find("slew_v_per_us = 0.01"), 20, "max_v = -5.0");
  try {
    World world(parse_scenario(text, "chain.toml"));
    FAIL();
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("max_v"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hil::emulator
