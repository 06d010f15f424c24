// SPDX-License-Identifier: MIT
// The World integrates the plant to the exact instants something samples it or acts on it
// (issue #14 item 7): a DAQ conversion at a sample-clock edge between plant steps sees the plant
// at that edge, an AO write between steps acts from its instant, a value passes through a chain
// of devices (sensor → AI, AO → amplifier → plant) at one instant, and a transport delay on a
// device's output delivers a step exactly d late.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "emulator/devices/pci6221.hpp"
#include "emulator/world.hpp"
#include "protocol/pci6221_facts.hpp"
#include "test_support.hpp"

namespace hil::emulator {
namespace {

using std::chrono::microseconds;
using std::chrono::milliseconds;

/// ẋ = u, y = x on 1 ms plant steps; Dev1.ao0 → amplifier (gain 1, no slew limit) → plant.u and
/// plant.y → gap sensor (1 V per m the gap grows: volts = y) → Dev1.ai0; then `faults`.
Scenario chain_rig(const std::string& faults = "") {
  return parse_scenario("[time]\nstep_ms = 1.0\n" + test::integrator_plant() + R"(
[[device]]
name = "Dev1"
type = "pci6221"
[[device]]
name = "amp"
type = "coil_amplifier"
[device.options]
gain = 1.0
min_v = -10.0
max_v = 10.0
slew_v_per_us = 0.0
[[device]]
name = "sensor"
type = "optical_gap_sensor"
[device.options]
gain_v_per_mm = -0.001
reference_gap_mm = 0.0
offset_v = 0.0
min_v = -10.0
max_v = 10.0
[[wire]]
from = "Dev1.ao0"
to = "amp.input_v"
[[wire]]
from = "amp.coil_v"
to = "plant.u"
[[wire]]
from = "plant.y"
to = "sensor.gap_m"
[[wire]]
from = "sensor.volts"
to = "Dev1.ai0"
)" + faults,
                        "chain.toml");
}

/// The volts the DAC makes of 1 V (code 3277 on ±10 V).
double dac_of_1v() {
  return Pci6221::ao_code_for(1.0) * protocol::pci6221::lsb(Pci6221::kAoRangeV);
}

/// The AI code the ±0.2 V range gives for `volts` (range index 3).
std::uint32_t ai_code_02(double volts) {
  return static_cast<std::uint32_t>(protocol::pci6221::code_for(volts, 0.2));
}

TEST(ExactSamplingTest, AnAoWriteBetweenStepsActsFromItsInstantThroughTheAmplifier) {
  World w(chain_rig());
  w.advance_to(microseconds(300));
  w.daq_board("Dev1")->write_ao_code(0, Pci6221::ao_code_for(1.0));
  w.advance_to(milliseconds(2));
  // From 0.3 ms on, not from the step boundary at 0 or at 1 ms: x = 1 V · 1.7 ms.
  EXPECT_NEAR(w.plant_state()[0], dac_of_1v() * 1.7e-3, 1e-15);
  EXPECT_EQ(w.now(), milliseconds(2));
}

TEST(ExactSamplingTest, AScanBetweenStepsConvertsThePlantAtEachSampleClockEdge) {
  World w(chain_rig());
  w.advance_to(microseconds(300));
  Pci6221& b = *w.daq_board("Dev1");
  b.write_ao_code(0, Pci6221::ao_code_for(1.0));
  DaqChannel ai;
  ai.range = 3;  // ±0.2 V: 6.1 µV per code, and x grows 0.7 mV per 0.7 ms period
  const auto id = b.start_acquisition({ai}, w.now(), microseconds(700), 10, 16, 1);
  w.advance_to(milliseconds(8));
  const auto f = b.fetch(id, 16);
  ASSERT_EQ(f.values.size(), 10u);
  for (std::size_t k = 1; k <= 10; ++k) {
    // Edge k at 0.3 + 0.7 k ms sees x = 1 V · 0.7 k ms, through sensor and board at that instant
    // (a plant step stale, edge 2 at 1.7 ms would read x(1 ms) = 0.7 mV, not 1.4 mV).
    EXPECT_EQ(f.values[k - 1], ai_code_02(dac_of_1v() * 0.7e-3 * static_cast<double>(k))) << k;
  }
}

TEST(ExactSamplingTest, AnOnDemandReadBetweenStepsSeesThePlantAtItsInstant) {
  World w(chain_rig());
  Pci6221& b = *w.daq_board("Dev1");
  b.write_ao_code(0, Pci6221::ao_code_for(1.0));  // at t = 0
  DaqChannel ai;
  ai.range = 3;
  for (const int us : {250, 1250, 2999}) {
    w.advance_to(microseconds(us));
    EXPECT_EQ(b.sample(ai), ai_code_02(dac_of_1v() * us * 1e-6)) << us;
  }
}

TEST(ExactSamplingTest, ATransportDelayOnADevicesOutputDeliversAStepExactlyDLate) {
  World w(chain_rig(R"(
[[fault]]
name = "actuator-lag"
target = "plant.u"
kind = "delay"
delay_ms = 10.37
)"));
  w.advance_to(microseconds(1300));
  w.daq_board("Dev1")->write_ao_code(0, Pci6221::ao_code_for(1.0));
  w.advance_to(milliseconds(11));
  EXPECT_EQ(w.plant_state()[0], 0.0);  // 1.3 + 10.37 = 11.67 ms: not yet
  w.advance_to(milliseconds(20));
  // The step reaches the plant at 11.67 ms exactly, not smeared over the step it falls in.
  EXPECT_NEAR(w.plant_state()[0], dac_of_1v() * (20.0 - 11.67) * 1e-3, 1e-15);
  EXPECT_GT(w.faults()->count(0).applied, 0u);
}

TEST(ExactSamplingTest, ATransportDelayOnAPlantOutputIsItsValueDEarlierAtEachConversion) {
  World w(chain_rig(R"(
[[fault]]
name = "sensor-lag"
target = "plant.y"
kind = "delay"
delay_ms = 0.35
)"));
  Pci6221& b = *w.daq_board("Dev1");
  b.write_ao_code(0, Pci6221::ao_code_for(1.0));  // x ramps from t = 0
  DaqChannel ai;
  ai.range = 3;
  const auto id = b.start_acquisition({ai}, SimTime{0}, microseconds(700), 6, 8, 1);
  w.advance_to(milliseconds(5));
  const auto f = b.fetch(id, 8);
  ASSERT_EQ(f.values.size(), 6u);
  // A ramp is linear between the line's samples: each conversion reads x(t − 0.35 ms) exactly.
  for (std::size_t k = 1; k <= 6; ++k)
    EXPECT_EQ(f.values[k - 1],
              ai_code_02(dac_of_1v() * (0.7e-3 * static_cast<double>(k) - 0.35e-3)))
        << k;
}

TEST(TimeVaryingDelayTest, ARampedDelayOnAPlantOutputIsItsValueDOfTEarlier) {
  // d(t) = 1 + (5 - 1)(t - 0.1 s)/0.2 s ms over [0.1, 0.3) s, on y = 1 V · t (x ramps from 0).
  World w(chain_rig(R"(
[[fault]]
name = "sweep"
target = "plant.y"
kind = "delay"
delay_ms = 1.0
ramp_to_ms = 5.0
from_s = 0.1
for_s = 0.2
)"));
  Pci6221& b = *w.daq_board("Dev1");
  b.write_ao_code(0, Pci6221::ao_code_for(1.0));
  DaqChannel ai;
  ai.range = 2;  // ±1 V: 31 µV per code; y reaches 0.3 V
  for (const double t_ms : {150.25, 200.0, 262.5, 299.9}) {
    w.advance_to(SimTime(static_cast<std::int64_t>(t_ms * 1e6)));
    const double d_ms = 1.0 + 4.0 * (t_ms - 100.0) / 200.0;
    EXPECT_EQ(b.sample(ai), static_cast<std::uint32_t>(protocol::pci6221::code_for(
                                dac_of_1v() * (t_ms - d_ms) * 1e-3, 1.0)))
        << t_ms;
  }
  w.advance_to(milliseconds(320));  // after the window: the signal as it is
  EXPECT_EQ(b.sample(ai),
            static_cast<std::uint32_t>(protocol::pci6221::code_for(dac_of_1v() * 0.320, 1.0)));
}

TEST(TimeVaryingDelayTest, AJitteryDelayDrawsALengthEachStepAndRecordsIt) {
  World w(chain_rig(R"(
[[fault]]
name = "jitter"
target = "plant.y"
kind = "delay"
delay_ms = 2.0
distribution = "uniform"
jitter_ms = 1.0
from_s = 0.01
for_s = 0.02
)"));
  std::vector<FaultRecord> records;
  w.faults()->on_record([&](const FaultRecord& r) { records.push_back(r); });
  Pci6221& b = *w.daq_board("Dev1");
  b.write_ao_code(0, Pci6221::ao_code_for(1.0));
  DaqChannel ai;
  ai.range = 3;  // ±0.2 V
  std::vector<std::pair<int, std::uint32_t>> read;
  for (int ms = 1; ms <= 40; ++ms) {
    w.advance_to(milliseconds(ms));
    read.emplace_back(ms, b.sample(ai));
  }
  std::vector<double> drawn;
  for (const FaultRecord& r : records)
    if (r.effect == "delay") drawn.push_back(*r.value);
  ASSERT_EQ(drawn.size(), 20u);  // one length per plant step of the 20 ms window
  for (std::size_t k = 0; k < drawn.size(); ++k) {
    EXPECT_GE(drawn[k], 1.0);
    EXPECT_LE(drawn[k], 3.0);
    // At step 10 + k the converter reads y(t - d_k): the ramp, d_k ms ago.
    const int ms = 10 + static_cast<int>(k);
    EXPECT_EQ(read[static_cast<std::size_t>(ms - 1)].second,
              ai_code_02(dac_of_1v() * (ms - drawn[k]) * 1e-3))
        << ms;
  }
}

TEST(TimeVaryingDelayTest, WhatARampCannotBeIsRefusedAtLoad) {
  auto error = [](const std::string& keys) {
    try {
      (void)chain_rig("[[fault]]\nname = \"r\"\ntarget = \"plant.u\"\nkind = \"delay\"\n" + keys);
    } catch (const ScenarioError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(error("delay_ms = 0.0\nramp_to_ms = 10.0\nfor_s = 1.0\n"), "accepted");
  EXPECT_NE(error("delay_ms = 1.0\nramp_to_ms = 10.0\n").find("a delay ramp needs for_s"),
            std::string::npos);
  EXPECT_NE(error("delay_ms = 4.0\nramp_to_ms = 4.0\nfor_s = 1.0\n").find("a constant delay"),
            std::string::npos);
  EXPECT_NE(error("delay_ms = 1.0\nramp_to_ms = 3.0\nfor_s = 1.0\ndistribution = \"uniform\"\n")
                .find("a delay ramp has no distribution"),
            std::string::npos);
  EXPECT_NE(
      error("delay_ms = 1.0\nramp_to_ms = 3.0\nfor_s = 1.0\njitter_ms = 1.0\n").find("jitter_ms"),
      std::string::npos)
      << "a key the ramp does not read is an error";
  EXPECT_NE(error("delay_ms = 2.0\ndistribution = \"normal\"\n").find("needs jitter_ms"),
            std::string::npos);
}

TEST(ClockJitterTest, EachBufferedEdgeInTheWindowConvertsAtItsMovedInstant) {
  World w(chain_rig(R"(
[[fault]]
name = "jitter"
target = "Dev1"
kind = "clock_jitter"
distribution = "uniform"
jitter_ms = 0.2
from_s = 0.005
for_s = 0.01
)"));
  std::vector<FaultRecord> records;
  w.faults()->on_record([&](const FaultRecord& r) { records.push_back(r); });
  Pci6221& b = *w.daq_board("Dev1");
  b.write_ao_code(0, Pci6221::ao_code_for(1.0));  // y ramps at 1 V/s from t = 0
  DaqChannel ai;
  ai.range = 3;
  const auto id = b.start_acquisition({ai}, SimTime{0}, milliseconds(1), 20, 32, 1);
  w.advance_to(milliseconds(25));
  const auto f = b.fetch(id, 32);
  ASSERT_EQ(f.values.size(), 20u);
  // Edges at 1..20 ms; those due in [5, 15) ms moved, each by its logged draw, the rest not.
  ASSERT_EQ(records.size(), 10u);
  std::set<double> moves;
  for (std::size_t k = 0; k < 20; ++k) {
    const SimTime nominal = milliseconds(static_cast<int>(k) + 1);
    double moved_ms = 0.0;
    for (const FaultRecord& r : records)
      if (r.time == nominal) moved_ms = *r.value;
    if (nominal >= milliseconds(5) && nominal < milliseconds(15)) {
      EXPECT_LE(std::abs(moved_ms), 0.2) << k;
      moves.insert(moved_ms);
    }
    EXPECT_EQ(f.values[k], ai_code_02(dac_of_1v() * (static_cast<double>(k + 1) + moved_ms) * 1e-3))
        << k;
  }
  EXPECT_GT(moves.size(), 5u);  // draws, not one offset
  EXPECT_TRUE(std::any_of(moves.begin(), moves.end(), [](double m) { return m < 0; }));  // early
  EXPECT_EQ(w.faults()->count(0).applied, 10u);
}

TEST(ClockJitterTest, OnlyABoardHasItAndItsLawIsSymmetric) {
  auto error = [](const std::string& fault) {
    try {
      (void)chain_rig("[[fault]]\nname = \"j\"\nkind = \"clock_jitter\"\n" + fault);
    } catch (const ScenarioError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(error("target = \"Dev1\"\njitter_ms = 0.01\n"), "accepted");
  EXPECT_NE(error("target = \"sensor\"\njitter_ms = 0.01\n").find("has no clock_jitter"),
            std::string::npos);
  EXPECT_NE(error("target = \"Dev1\"\n").find("a clock_jitter fault needs jitter_ms"),
            std::string::npos);
  EXPECT_NE(error("target = \"Dev1\"\njitter_ms = 0.01\ndistribution = \"pareto\"\n")
                .find("a clock's jitter is \"normal\""),
            std::string::npos);
}

TEST(TimeVaryingDelayTest, DelaysOnOutputsThatChangeAtEveryInstantCutBoundedlyOften) {
  // The MD25's motor volts change at every instant (the battery sags with the current). A delay
  // line delivers each change at an instant of its own; a delivery's own change must not be
  // delivered again, nor one wheel's feed the other's, or the cuts multiply without end.
  for (const char* law :
       {"ramp_to_ms = 5.0\nfor_s = 2.0\n", "distribution = \"uniform\"\njitter_ms = 0.5\n", ""}) {
    std::string faults;
    for (const char* side : {"left", "right"})
      faults += fmt::format(
          "[[fault]]\nname = \"{}\"\ntarget = \"plant.{}_voltage_v\"\nkind = \"delay\"\n"
          "delay_ms = 1.0\n{}",
          side, side, law);
    World w(parse_scenario("extends = \"" HIL_SOURCE_DIR "/scenarios/md25_bench.toml\"\n" + faults,
                           "md25.toml"));
    ASSERT_EQ(test::write_regs(w.bus(1), 0x58, 0, {200}), protocol::I2cStatus::kOk);  // speed 1
    ASSERT_EQ(test::write_regs(w.bus(1), 0x58, 1, {60}), protocol::I2cStatus::kOk);   // speed 2
    for (int ms = 10; ms <= 1000; ms += 10) {
      w.advance_to(milliseconds(ms));
      if (ms % 500 == 0) (void)test::read_regs(w.bus(1), 0x58, 2, 4);  // keep the watchdog fed
    }
    EXPECT_GT(std::abs(w.signal("plant.left_voltage_v")), 1.0) << law;  // the motors run
    // 1000 whole steps, the requests, and at most a delivery cut per change per line.
    EXPECT_LT(w.integrations(), 6'000u) << law;
  }
}

TEST(TimeVaryingDelayTest, AReplayedLengthBeyondItsLawIsRefused) {
  // The line keeps only what its law reaches back to (here 1.5 ms): a logged 100 ms could not be
  // delivered as logged, and a replay must not pretend it was.
  const Scenario s = chain_rig(R"(
[[fault]]
name = "jitter"
target = "plant.y"
kind = "delay"
delay_ms = 1.0
distribution = "uniform"
jitter_ms = 0.5
)");
  auto line = [](double ms) {
    return fmt::format(R"({{"t":0.001,"seq":1,"fault":"jitter","target":"plant.y","kind":"delay",)"
                       R"("effect":"delay","value":{}}})",
                       ms) +
           "\n";
  };
  EXPECT_NO_THROW((void)parse_fault_replay(line(1.4), "log.jsonl", s));
  try {
    (void)parse_fault_replay(line(100.0), "log.jsonl", s);
    ADD_FAILURE() << "a 100 ms length was accepted";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("log.jsonl:1: key 'value': a delay of 100 ms is longer "
                                         "than fault \"jitter\"'s law gives (at most 1.5 ms)"),
              std::string::npos)
        << e.what();
  }
}

TEST(ExactSamplingTest, TheTraceKeepsItsRowsOnTheStepGrid) {
  World w(chain_rig());
  std::vector<SimTime> rows;
  w.on_step([&](SimTime t) { rows.push_back(t); });
  Pci6221& b = *w.daq_board("Dev1");
  DaqChannel ai;
  b.start_acquisition({ai}, SimTime{0}, microseconds(330), 0, 64, 1);
  for (const int us : {170, 1010, 1990, 4000}) w.advance_to(microseconds(us));
  ASSERT_EQ(rows.size(), 4u);  // 1, 2, 3, 4 ms: the cuts at edges and requests make no rows
  for (std::size_t i = 0; i < rows.size(); ++i)
    EXPECT_EQ(rows[i], milliseconds(static_cast<int>(i) + 1));
}

/// ẋ = 1000 u, y = x rad/s into an MPU-9150's gyro Y (no noise), u from Dev1.ao0; `step_ms`.
Scenario imu_rig(double step_ms) {
  return parse_scenario(
      "[time]\nstep_ms = " + std::to_string(step_ms) + "\n" + test::integrator_plant("1000") + R"(
[[bus]]
number = 1
adapter = "bcm2835"
[[device]]
name = "Dev1"
type = "pci6221"
[[device]]
name = "imu"
type = "mpu9150"
address = 0x68
[device.options]
gyro_noise_dps_per_rthz = 0.0
[[wire]]
from = "Dev1.ao0"
to = "plant.u"
[[wire]]
from = "plant.y"
to = "imu.gyro_y_radps"
)",
      "imu.toml");
}

/// GYRO_YOUT after: wake at 0.3 ms (its 1 kHz clock then ticks at 1.3, 2.3, … ms: between the
/// plant's steps), DLPF 44 Hz, a sample per tick, ±250 °/s, the rate ramping from 0.3 ms; read at
/// each of `at_us`.
std::vector<std::int16_t> gyro_y(double step_ms, const std::vector<int>& at_us) {
  World w(imu_rig(step_ms));
  w.advance_to(microseconds(300));
  auto& bus = w.bus(1);
  EXPECT_EQ(test::write_regs(bus, 0x68, 0x6B, {0x01}), protocol::I2cStatus::kOk);
  EXPECT_EQ(test::write_regs(bus, 0x68, 0x1A, {0x03}), protocol::I2cStatus::kOk);
  EXPECT_EQ(test::write_regs(bus, 0x68, 0x19, {0x00}), protocol::I2cStatus::kOk);
  w.daq_board("Dev1")->write_ao_code(0, Pci6221::ao_code_for(1.0));
  std::vector<std::int16_t> out;
  for (const int us : at_us) {
    w.advance_to(microseconds(us));
    out.push_back(test::be16(test::read_regs(bus, 0x68, 0x45, 2), 0));
  }
  return out;
}

TEST(ExactSamplingTest, AnImuTicksBetweenStepsSeeThePlantAtTheirInstants) {
  // The same run on 1 ms plant steps and on 10 µs ones: the IMU's ticks (and its filter's inputs)
  // land at the same instants whatever the plant's grid, so the registers agree to one code.
  const std::vector<int> at{1900, 2900, 3900};
  const auto coarse = gyro_y(1.0, at), fine = gyro_y(0.01, at);
  ASSERT_EQ(coarse.size(), fine.size());
  for (std::size_t i = 0; i < at.size(); ++i) {
    EXPECT_GT(fine[i], 100) << at[i];  // the ramp has reached the filter's output
    EXPECT_NEAR(coarse[i], fine[i], 1) << at[i] << " us";
  }
}

}  // namespace
}  // namespace hil::emulator
