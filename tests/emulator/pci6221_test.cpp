// SPDX-License-Identifier: MIT
// PCI-6221 board model against docs/references/devices.md §3.1: 16-bit codes per AI range (LSB =
// 2·range/65536), clipping at full scale, the ±10 V DAC, X1/X2/X4 decoding of a known rotation,
// direction, 32-bit wrap, Z-index reload, edge counting, the default PFI lines, clocked
// acquisition.
#include "emulator/devices/pci6221.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace hil::emulator {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

DaqChannel ai(std::uint8_t index, std::uint8_t range, AiTerminal t = AiTerminal::kRse) {
  return DaqChannel{DaqChannel::Kind::kAi, index, t, range};
}

/// A 2000 pulses/rev encoder (the rig's Omron E6B2-CWZ6C) with a Z pulse per revolution, on
/// ctr0's default terminals, following an angle in rad.
Pci6221 board_with_joint_encoder(bool zero_at_signal_zero = true) {
  Pci6221Options o;
  EncoderSpec e;
  e.cycles_per_unit = 2000.0 / kTwoPi;
  e.index_every = 2000;
  e.zero_at_signal_zero = zero_at_signal_zero;
  o.encoders.push_back(e);
  return Pci6221(o);
}

TEST(Pci6221Test, AiLsbPerRangeIs16Bit) {
  EXPECT_DOUBLE_EQ(Pci6221::ai_lsb(0), 305.17578125e-6);   // ±10 V
  EXPECT_DOUBLE_EQ(Pci6221::ai_lsb(1), 152.587890625e-6);  // ±5 V
  EXPECT_DOUBLE_EQ(Pci6221::ai_lsb(2), 30.517578125e-6);   // ±1 V
  EXPECT_DOUBLE_EQ(Pci6221::ai_lsb(3), 6.103515625e-6);    // ±0.2 V
  EXPECT_DOUBLE_EQ(Pci6221::ao_lsb(), 305.17578125e-6);    // AO ±10 V only
}

TEST(Pci6221Test, AiQuantisesToTheNearestCodeOfTheChosenRange) {
  Pci6221 b;
  b.set_ai_input(0, 1.0);
  EXPECT_EQ(b.ai_code(ai(0, 0)), 3277);   // 1 V / 305.18 µV = 3276.8
  EXPECT_EQ(b.ai_code(ai(0, 1)), 6554);   // 6553.6
  EXPECT_EQ(b.ai_code(ai(0, 2)), 32767);  // 1 V is the top of ±1 V: clipped to the last code
  b.set_ai_input(3, 0.1234);
  EXPECT_EQ(b.ai_code(ai(3, 3)), 20218);  // 0.1234 / 6.1035 µV = 20217.86
  b.set_ai_input(3, -0.1234);
  EXPECT_EQ(b.ai_code(ai(3, 3)), -20218);
}

TEST(Pci6221Test, AiClipsAtFullScaleOfTheRange) {
  Pci6221 b;
  b.set_ai_input(15, 12.0);
  EXPECT_EQ(b.ai_code(ai(15, 0)), 32767);
  b.set_ai_input(15, -0.3);
  EXPECT_EQ(b.ai_code(ai(15, 3)), -32768);
  b.set_ai_input(15, -10.0);
  EXPECT_EQ(b.ai_code(ai(15, 0)), -32768);  // −10 V is exactly the lowest code
}

TEST(Pci6221Test, DifferentialPairsChannelIWithIPlus8) {
  Pci6221 b;
  b.set_ai_input(2, 3.0);
  b.set_ai_input(10, 1.0);
  EXPECT_EQ(b.ai_code(ai(2, 0, AiTerminal::kDiff)), 6554);  // 2 V
  EXPECT_EQ(b.ai_code(ai(2, 0, AiTerminal::kRse)), 9830);   // 3 V = 9830.4
  EXPECT_EQ(b.check(ai(8, 0, AiTerminal::kDiff)), daq_status::kPhysicalChanDoesNotExist);
  EXPECT_EQ(b.check(ai(15, 0, AiTerminal::kNrse)), daq_status::kOk);
  EXPECT_EQ(b.check(ai(16, 0)), daq_status::kPhysicalChanDoesNotExist);
}

TEST(Pci6221Test, RangeSelectionPicksTheSmallestCoveringRange) {
  EXPECT_EQ(Pci6221::ai_range_for(-10.0, 10.0), 0);
  EXPECT_EQ(Pci6221::ai_range_for(0.0, 5.0), 1);
  EXPECT_EQ(Pci6221::ai_range_for(-1.0, 0.5), 2);
  EXPECT_EQ(Pci6221::ai_range_for(-0.1, 0.2), 3);
  EXPECT_EQ(Pci6221::ai_range_for(0.0, 5.01), 0);
  EXPECT_EQ(Pci6221::ai_range_for(-10.5, 0.0), std::nullopt);
}

TEST(Pci6221Test, AoIsA16BitDacOnTenVolts) {
  Pci6221 b;
  EXPECT_EQ(Pci6221::ao_code_for(2.5), 8192);
  b.write_ao_code(0, Pci6221::ao_code_for(2.5));
  EXPECT_DOUBLE_EQ(b.ao_output(0), 2.5);
  b.write_ao_code(1, Pci6221::ao_code_for(1.0));
  EXPECT_DOUBLE_EQ(b.ao_output(1), 3277 * 305.17578125e-6);  // 1.000061 V
  EXPECT_EQ(Pci6221::ao_code_for(11.0), 32767);
  EXPECT_EQ(Pci6221::ao_code_for(-11.0), -32768);
  b.reset();
  EXPECT_EQ(b.ao_output(0), 0.0);
}

TEST(Pci6221Test, OneRevolutionGives2000X1_4000X2_8000X4Counts) {
  for (const auto& [mode, expected] :
       {std::pair{CounterMode::kX1, 2000}, std::pair{CounterMode::kX2, 4000},
        std::pair{CounterMode::kX4, 8000}}) {
    Pci6221 b = board_with_joint_encoder();
    b.set_encoder_position(0, 0.0);
    CounterConfig c;
    c.mode = mode;
    b.arm_counter(0, c);
    for (int i = 1; i <= 100; ++i) b.set_encoder_position(0, kTwoPi * i / 100.0 + 1e-9);
    EXPECT_EQ(static_cast<std::int32_t>(b.counter_value(0)), expected) << static_cast<int>(mode);
    // Back to −90°: the count goes negative (two's complement in 32 bits).
    for (int i = 99; i >= -25; --i) b.set_encoder_position(0, kTwoPi * i / 100.0 + 1e-9);
    EXPECT_EQ(static_cast<std::int32_t>(b.counter_value(0)), -expected / 4)
        << static_cast<int>(mode);
  }
}

TEST(Pci6221Test, CountsFromTheSignalZeroOrFromArming) {
  Pci6221 absolute = board_with_joint_encoder(true);
  absolute.set_encoder_position(0, 0.1);  // θ1 = 0.1 rad when the controller arms its counter
  absolute.arm_counter(0, CounterConfig{});
  EXPECT_EQ(absolute.counter_value(0), 127u);  // floor(0.1 · 8000 / 2π) = floor(127.32)
  Pci6221 incremental = board_with_joint_encoder(false);
  incremental.set_encoder_position(0, 0.1);
  incremental.arm_counter(0, CounterConfig{});
  EXPECT_EQ(incremental.counter_value(0), 0u);
}

TEST(Pci6221Test, CounterWrapsAt32Bits) {
  Pci6221 b = board_with_joint_encoder(false);
  b.set_encoder_position(0, 0.0);
  CounterConfig c;
  c.initial = 0xFFFFFFF0u;
  b.arm_counter(0, c);
  b.set_encoder_position(0, 32.5 * kTwoPi / 8000.0);  // 32 quadrature edges forward
  EXPECT_EQ(b.counter_value(0), 0x10u);
}

TEST(Pci6221Test, ZIndexReloadsTheCountInTheChosenPhase) {
  Pci6221 b = board_with_joint_encoder(false);
  b.set_encoder_position(0, -0.01);
  CounterConfig c;
  c.z_enable = true;
  c.z_phase = IndexPhase::kAHighBHigh;
  c.z_value = 100;
  b.arm_counter(0, c);
  b.set_encoder_position(0, -1e-6);
  EXPECT_EQ(static_cast<std::int32_t>(b.counter_value(0)),
            12);  // 0.01 rad · 8000/2π = 12.7 edges, no index yet
  // Passing the index (Z high for the first A cycle of the revolution, A and B high at state 2).
  b.set_encoder_position(0, 2.5 * kTwoPi / 8000.0);
  EXPECT_EQ(b.counter_value(0), 100u);
  b.set_encoder_position(0, kTwoPi / 4 + 1e-9);  // a quarter turn: 2000 edges past state 2
  EXPECT_EQ(b.counter_value(0), 100u + 1998u);
  // Without Z enabled the same motion just counts.
  Pci6221 plain = board_with_joint_encoder(false);
  plain.set_encoder_position(0, -0.01);
  plain.arm_counter(0, CounterConfig{});
  plain.set_encoder_position(0, kTwoPi / 4 + 1e-9);
  EXPECT_EQ(plain.counter_value(0), 2000u + 12u + 1u);
}

TEST(Pci6221Test, EdgeCountingCountsRisingAEdgesInTheConfiguredDirection) {
  Pci6221 b = board_with_joint_encoder(false);
  b.set_encoder_position(0, 0.0);
  CounterConfig c;
  c.mode = CounterMode::kCountEdges;
  b.arm_counter(0, c);
  b.set_encoder_position(0, 10.0 * kTwoPi / 2000.0 + 1e-9);  // 10 A cycles forward
  b.set_encoder_position(0, 0.0 + 1e-9);                     // and back: 10 more rising edges
  EXPECT_EQ(b.counter_value(0), 20u);
  c.direction = CountDirection::kDown;
  c.initial = 5;
  b.arm_counter(0, c);
  b.set_encoder_position(0, 3.0 * kTwoPi / 2000.0 + 1e-9);
  EXPECT_EQ(b.counter_value(0), 2u);
}

TEST(Pci6221Test, SwappedAAndBCountTheRotationBackwards) {
  // The encoder's A on the counter's B input and B on its A input (DAQmx_CI_Encoder_AInputTerm
  // and BInputTerm exchanged): B now leads A, so one turn forward counts -2000 in X1 and
  // -8000 in X4, and back again to 0.
  for (const auto& [mode, per_turn] :
       {std::pair{CounterMode::kX1, 2000}, std::pair{CounterMode::kX4, 8000}}) {
    Pci6221 b = board_with_joint_encoder();
    b.set_encoder_position(0, 0.0);
    CounterConfig c;
    c.mode = mode;
    std::swap(c.a_pfi, c.b_pfi);
    b.arm_counter(0, c);
    for (int i = 1; i <= 100; ++i) b.set_encoder_position(0, kTwoPi * i / 100.0 + 1e-9);
    EXPECT_EQ(static_cast<std::int32_t>(b.counter_value(0)), -per_turn) << static_cast<int>(mode);
    for (int i = 99; i >= 0; --i) b.set_encoder_position(0, kTwoPi * i / 100.0 + 1e-9);
    EXPECT_EQ(static_cast<std::int32_t>(b.counter_value(0)), 0) << static_cast<int>(mode);
  }
}

TEST(Pci6221Test, CounterOnOtherTerminalsSeesNothing) {
  Pci6221 b = board_with_joint_encoder(false);
  b.set_encoder_position(0, 0.0);
  CounterConfig c;  // ctr1's defaults: PFI3/11/4, where no encoder is wired
  c.a_pfi = Pci6221::kDefaultCounterPfi[1][0];
  c.b_pfi = Pci6221::kDefaultCounterPfi[1][1];
  c.z_pfi = Pci6221::kDefaultCounterPfi[1][2];
  b.arm_counter(1, c);
  b.set_encoder_position(0, 1.0);
  EXPECT_EQ(b.counter_value(1), 0u);
}

TEST(Pci6221Test, FiniteAcquisitionTakesExactlyNScansAtTheClock) {
  Pci6221 b;
  b.set_ai_input(0, 1.0);
  const auto id = b.start_acquisition({ai(0, 0), DaqChannel{DaqChannel::Kind::kCounter, 0}},
                                      SimTime{0}, std::chrono::milliseconds(1), 5, 5);
  b.advance(std::chrono::microseconds(2500));
  auto f = b.fetch(id, 100);
  ASSERT_EQ(f.values.size(), 4u);  // scans at 1 and 2 ms
  EXPECT_EQ(f.values[0], 3277u);
  EXPECT_FALSE(f.done);
  b.advance(std::chrono::milliseconds(10));
  f = b.fetch(id, 100);
  EXPECT_EQ(f.values.size(), 6u);  // 3 more: 5 in total, then the clock stops
  EXPECT_EQ(f.acquired, 5u);
  EXPECT_TRUE(f.done);
}

TEST(Pci6221Test, ContinuousAcquisitionReportsOverwrittenSamples) {
  Pci6221 b;
  const auto id = b.start_acquisition({ai(0, 0)}, SimTime{0}, std::chrono::milliseconds(1), 0, 10);
  b.advance(std::chrono::milliseconds(10));
  EXPECT_EQ(b.fetch(id, 100).values.size(), 10u);
  b.advance(std::chrono::milliseconds(25));
  EXPECT_EQ(b.fetch(id, 100).status, daq_status::kSamplesNoLongerAvailable);
  EXPECT_EQ(b.fetch(id, 100).status, daq_status::kOk);  // reported once; the read goes on
}

TEST(Pci6221Test, Port0LinesAreInputsUntilDrivenAsOutputs) {
  Pci6221 b;
  b.set_dio_input(3, true);
  EXPECT_EQ(b.read_dio(), 0x08);
  b.set_dio_direction(0x0F);
  b.write_dio(0x05);
  EXPECT_EQ(b.read_dio(), 0x05);  // lines 0-3 driven, 4-7 inputs (low)
  EXPECT_TRUE(b.dio_output(2));
  EXPECT_FALSE(b.dio_output(4));
}

}  // namespace
}  // namespace hil::emulator

// The DAQ service and the Sabertooth element, through a World built from a scenario.
#include "emulator/daq_service.hpp"
#include "emulator/devices/signal_chain.hpp"
#include "emulator/scenario.hpp"
#include "emulator/world.hpp"
#include "test_support.hpp"

namespace hil::emulator {
namespace {

namespace wire = protocol::wire;
using protocol::daq::ChannelKind;

TEST(SabertoothTest, AnalogModeIsVoltsAboveTheStopPointClippedToZeroToFive) {
  EXPECT_DOUBLE_EQ(sabertooth_transfer(2.5, 2.5, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(sabertooth_transfer(4.0, 2.5, 0.0), 1.5);
  EXPECT_DOUBLE_EQ(sabertooth_transfer(1.0, 2.5, 0.0), -1.5);
  EXPECT_DOUBLE_EQ(sabertooth_transfer(7.0, 2.5, 0.0), 2.5);    // clipped at 5 V
  EXPECT_DOUBLE_EQ(sabertooth_transfer(-3.0, 2.5, 0.0), -2.5);  // clipped at 0 V
  EXPECT_DOUBLE_EQ(sabertooth_transfer(2.6, 2.5, 0.2), 0.0);    // inside the deadband
  EXPECT_NEAR(sabertooth_transfer(2.8, 2.5, 0.2), 0.3, 1e-12);
}

const char* kDaqScenario = R"(
[plant]
type = "linear_state_space"
[plant.params]
states = ["shaft_rad"]
inputs = ["u"]
outputs = ["shaft_rad", "ref_v"]
A = [[0.0]]
B = [[1.0]]
C = [[1.0], [0.0]]
output_offset = [0.0, 3.0]
[[device]]
name = "Dev1"
type = "pci6221"
[device.options]
ctr1_pulses_per_rev = 2000
ctr1_zero_at_signal_zero = false
[[device]]
name = "amp"
type = "sabertooth"
[[wire]]
from = "Dev1.ao0"
to = "amp.input_v"
[[wire]]
from = "amp.output_v"
to = "plant.u"
[[wire]]
from = "plant.ref_v"
to = "Dev1.ai4"
[[wire]]
from = "plant.shaft_rad"
to = "Dev1.ctr1_encoder"
)";

constexpr auto request = test::daq_request;

TEST(DaqServiceTest, AoThroughTheSabertoothTurnsAShaftThatCtr1Counts) {
  World world(parse_scenario(kDaqScenario, "daq.toml"));
  ASSERT_EQ(board_info(world).size(), 1u);
  EXPECT_EQ(board_info(world)[0].product_type, "PCI-6221");
  auto arm = request(wire::DaqOp::kArmCounter, {{.kind = ChannelKind::kCounter, .index = 1}});
  arm.counter = wire::DaqCounterSetup{
      .mode = CounterMode::kX4, .a_pfi = 3, .b_pfi = 11, .z_pfi = 4};  // ctr1's default PFI lines
  ASSERT_EQ(serve_daq(world, arm).status, 0);
  // 3.5 V into the Sabertooth = 1 V above stop = 1 rad/s on this plant, from the instant of the
  // write (t = 0) on: through the board and the drive to the plant with no step of lag.
  ASSERT_EQ(
      serve_daq(world, request(wire::DaqOp::kWrite,
                               {{.kind = ChannelKind::kAo,
                                 .value = static_cast<std::uint32_t>(Pci6221::ao_code_for(3.5))}}))
          .status,
      0);
  world.advance_to(std::chrono::milliseconds(500));
  const double dac_v = 11469 * 20.0 / 65536.0;  // 3.5 V → code 11469 → 3.500061 V
  const double shaft = (dac_v - 2.5) * 0.5;
  EXPECT_NEAR(world.signal("plant.shaft_rad"), shaft, 1e-9);
  const auto r = serve_daq(
      world, request(wire::DaqOp::kSample, {{.kind = ChannelKind::kCounter, .index = 1},
                                            {.kind = ChannelKind::kAi, .index = 4, .range = 1}}));
  ASSERT_EQ(r.status, 0);
  // X4: floor(0.500031 rad · 8000 / 2π) = floor(636.66) edges.
  EXPECT_EQ(r.values[0], static_cast<std::uint32_t>(std::floor(shaft * 8000.0 / kTwoPi)));
  EXPECT_EQ(r.values[0], 636u);
  EXPECT_EQ(static_cast<std::int32_t>(r.values[1]), 19661);  // 3 V on ±5 V
}

TEST(DaqServiceTest, BadRequestsGetDaqmxCodesNamingTheItem) {
  World world(parse_scenario(kDaqScenario, "daq.toml"));
  auto q = request(wire::DaqOp::kSample, {{.kind = ChannelKind::kAi, .index = 16}});
  auto r = serve_daq(world, q);
  EXPECT_EQ(r.status, daq_status::kPhysicalChanDoesNotExist);
  EXPECT_NE(r.message.find("Dev1/ai16"), std::string::npos) << r.message;
  q.board = "Dev9";
  r = serve_daq(world, q);
  EXPECT_EQ(r.status, daq_status::kInvalidDeviceId);
  EXPECT_NE(r.message.find("Dev9"), std::string::npos);
  // A clock faster than the board's 250 kS/s or slower than its slowest, or a buffer beyond what
  // the emulator holds.
  auto clock = request(wire::DaqOp::kStartClock, {{.kind = ChannelKind::kAi, .index = 0},
                                                  {.kind = ChannelKind::kAi, .index = 1}});
  clock.period_ns = 5000;
  EXPECT_EQ(serve_daq(world, clock).status, daq_status::kInvalidAttributeValue);
  // Slower than 2^32 ticks of the 100 kHz timebase (42 949.67296 s): no clock the board makes.
  clock.period_ns = 42'949'672'960'001;
  const auto slow = serve_daq(world, clock);
  EXPECT_EQ(slow.status, daq_status::kInvalidAttributeValue);
  EXPECT_NE(slow.message.find("slowest clock"), std::string::npos) << slow.message;
  clock.period_ns = 1'000'000;
  clock.buffer = 1ull << 40;
  EXPECT_EQ(serve_daq(world, clock).status, daq_status::kInvalidAttributeValue);
  auto fetch = request(wire::DaqOp::kFetch, {});
  fetch.id = 77;
  EXPECT_EQ(serve_daq(world, fetch).status, daq_status::kInvalidTask);
}

TEST(DaqServiceTest, BytesThatNameNothingAreRefused) {
  // The wire carries any byte (EmulatorWireTest.DaqBytesThatNameNothingStillDecode).
  World world(parse_scenario(kDaqScenario, "daq.toml"));
  for (const int kind : {0, 5, 255}) {
    const auto r =
        serve_daq(world, request(wire::DaqOp::kSample, {{.kind = static_cast<ChannelKind>(kind)}}));
    EXPECT_EQ(r.status, daq_status::kInvalidAttributeValue) << kind;
    EXPECT_NE(r.message.find("bad channel kind or terminal"), std::string::npos) << r.message;
  }
  EXPECT_EQ(serve_daq(world,
                      request(wire::DaqOp::kSample,
                              {{.kind = ChannelKind::kAi, .terminal = static_cast<AiTerminal>(3)}}))
                .status,
            daq_status::kInvalidAttributeValue);
  auto arm = request(wire::DaqOp::kArmCounter, {{.kind = ChannelKind::kCounter, .index = 0}});
  for (const int mode : {0, 3, 7}) {
    arm.counter = {};
    arm.counter.mode = static_cast<CounterMode>(mode);
    EXPECT_EQ(serve_daq(world, arm).status, daq_status::kInvalidAttributeValue) << mode;
  }
  arm.counter = {};
  arm.counter.z_phase = static_cast<IndexPhase>(4);
  EXPECT_EQ(serve_daq(world, arm).status, daq_status::kInvalidAttributeValue);
  arm.counter = {};
  arm.counter.direction = static_cast<CountDirection>(3);
  const auto r = serve_daq(world, arm);
  EXPECT_EQ(r.status, daq_status::kInvalidAttributeValue);
  EXPECT_NE(r.message.find("Dev1/ctr0: bad counter setup"), std::string::npos) << r.message;
  arm.counter = {};
  EXPECT_EQ(serve_daq(world, arm).status, daq_status::kOk);
}

TEST(DaqServiceTest, OneTimedTaskPerSubsystemAndAClientsAcquisitionsEndWithIt) {
  World world(parse_scenario(kDaqScenario, "daq.toml"));
  auto ai = request(wire::DaqOp::kStartClock, {{.kind = ChannelKind::kAi, .index = 0}});
  ai.period_ns = 1'000'000;
  ai.buffer = 1000;
  const auto first = serve_daq(world, ai, 1);
  ASSERT_EQ(first.status, 0);
  // NI reserves the AI converter for one timed task: a second one, from any client, is refused.
  auto second = ai;
  second.channels = {{.kind = ChannelKind::kAi, .index = 3}};
  const auto refused = serve_daq(world, second, 2);
  EXPECT_EQ(refused.status, daq_status::kResourceReserved);
  EXPECT_EQ(refused.status, -50103);
  EXPECT_NE(refused.message.find("reserved"), std::string::npos) << refused.message;
  auto ctr = request(wire::DaqOp::kStartClock,
                     {{.kind = ChannelKind::kCounter, .index = 0}});  // ctr0: another subsystem
  ctr.period_ns = 1'000'000;
  ctr.buffer = 1000;
  ASSERT_EQ(serve_daq(world, ctr, 2).status, 0);
  EXPECT_EQ(world.daq_board("Dev1")->acquisitions(), 2u);
  // A buffer beyond 32 MiB: the board cannot allocate it.
  auto huge = request(wire::DaqOp::kStartClock, {{.kind = ChannelKind::kAo, .index = 0}});
  huge.period_ns = 1'000'000;
  huge.buffer = 16u << 20;  // 16 Mi scans × 1 channel × 4 bytes = 64 MiB
  EXPECT_EQ(serve_daq(world, huge, 3).status, daq_status::kMemoryFull);
  // Client 1 leaves without stopping its task: the AI is free again.
  release_client(world, 1);
  EXPECT_EQ(world.daq_board("Dev1")->acquisitions(), 1u);
  EXPECT_EQ(serve_daq(world, second, 2).status, 0);
  release_client(world, 2);
  EXPECT_EQ(world.daq_board("Dev1")->acquisitions(), 0u);
}

TEST(DaqServiceTest, ScenarioErrorsNameTheKey) {
  auto bad = [](const std::string& device_options) {
    const std::string text =
        "[plant]\ntype = \"double_pendulum\"\n[[device]]\nname = \"Dev1\"\ntype = \"pci6221\"\n" +
        device_options;
    try {
      World w(parse_scenario(text, "bad.toml"));
    } catch (const ScenarioError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(bad("[device.options]\nctr0_pulses_per_rev = 500\nctr0_pulses_per_m = 10\n")
                .find("ctr0_pulses_per_m"),
            std::string::npos);
  EXPECT_NE(bad("bus = 1\n").find("not on an I2C bus"), std::string::npos);
  EXPECT_NE(bad("[device.options]\nctr2_pulses_per_rev = 5\n").find("ctr2_pulses_per_rev"),
            std::string::npos);
}

}  // namespace
}  // namespace hil::emulator

namespace hil::emulator {
namespace {

TEST(DaqServiceTest, AWireToACounterWithoutAnEncoderIsAnErrorNamingThePort) {
  const std::string text = std::string(kDaqScenario) +
                           "[[wire]]\nfrom = \"plant.shaft_rad\"\nto = \"Dev1.ctr0_encoder\"\n";
  try {
    World w(parse_scenario(text, "daq.toml"));
    FAIL() << "accepted a wire to ctr0_encoder with no ctr0_pulses_per_rev";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("no input port \"ctr0_encoder\""), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("ctr1_encoder"), std::string::npos)
        << e.what();  // the list of inputs
  }
}

}  // namespace
}  // namespace hil::emulator
