// SPDX-License-Identifier: MIT
#include "emulator/recorder.hpp"
#include "emulator/record_file.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <vector>

namespace hil::emulator {
namespace {

TEST(RecorderTest, SamplesOnTheStepGridAndEvaluatesWindows) {
  // y = t: a second state that is always 1 drives the first.
  const std::string clock = R"(
[plant]
type = "linear_state_space"
[plant.params]
states = ["t", "one"]
inputs = ["u"]
outputs = ["y"]
A = [[0, 1], [0, 0]]
B = [[0], [0]]
C = [[1, 0]]
initial_state = [0, 1]
[[bus]]
number = 1
[trace]
rate_hz = 10
[[assert]]
name = "below 0.55 until 0.4 s"
signal = "plant.y"
max = 0.55
to_s = 0.4
[[assert]]
name = "below 0.55 for ever"
signal = "plant.y"
max = 0.55
[[assert]]
no_event = "i2c_nack"
[[assert]]
name = "between two plant steps"
signal = "plant.y"
max = 10
from_s = 0.5002
to_s = 0.5008
[[assert]]
name = "after the run"
signal = "plant.y"
max = 10
from_s = 2.0
)";
  World world(parse_scenario(clock, "clock.toml"));
  const auto path = std::filesystem::temp_directory_path() / "hil_recorder_test.csv";
  {
    Recorder rec(world, path);
    world.advance_to(std::chrono::seconds(1));
    rec.flush();
    const auto summary = rec.summary({});
    EXPECT_EQ(rec.samples(), 11u);  // t = 0, 0.1, ..., 1.0
    EXPECT_TRUE(summary["assertions"][0]["passed"].get<bool>());
    EXPECT_FALSE(summary["assertions"][1]["passed"].get<bool>());
    // Evaluated on every 1 ms plant step, not at the 10 Hz trace rate: the first violation is at
    // 0.551 s (y = t > 0.55), not at the next trace sample (0.6 s).
    EXPECT_EQ(summary["assertions"][1]["samples"].get<int>(), 1001);
    EXPECT_NE(summary["assertions"][1]["detail"].get<std::string>().find("t = 0.551"),
              std::string::npos)
        << summary.dump();
    EXPECT_TRUE(summary["assertions"][2]["passed"].get<bool>());
    // A window without samples fails, saying why: no 1 ms step falls in it, or the run ended first.
    EXPECT_FALSE(summary["assertions"][3]["passed"].get<bool>());
    EXPECT_EQ(summary["assertions"][3]["detail"],
              "no samples in the window: no plant step (every 0.001 s) falls in "
              "[0.5002, 0.5008] s");
    EXPECT_FALSE(summary["assertions"][4]["passed"].get<bool>());
    EXPECT_EQ(summary["assertions"][4]["detail"],
              "no samples in the window (the run ended at t = 1.000000 s, before it)");
    EXPECT_FALSE(summary["passed"].get<bool>());
  }
  std::ifstream in(path);
  std::string header, first, second;
  std::getline(in, header);
  std::getline(in, first);
  std::getline(in, second);
  EXPECT_EQ(header.rfind("t_s,x.t,x.one,u.u,y.y", 0), 0u) << header;
  EXPECT_EQ(second.rfind("0.100000,0.1", 0), 0u) << second;
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace hil::emulator

namespace hil::emulator {
namespace {

// y'' + 2ζω y' + ω² y = ω² from rest: a unit step response with overshoot exp(−πζ/√(1−ζ²)) =
// 16.30 % for ζ = 0.5, and a first-order lag (τ = 0.1 s) whose 2 % settling time is τ ln 50 =
// 0.391 s.
TEST(RecorderTest, StepResponseAssertionsMeasureOvershootAndSettling) {
  const std::string plant = R"(
[time]
step_ms = 0.1
[plant]
type = "linear_state_space"
[plant.params]
states = ["y", "v", "one", "lag"]
inputs = ["u"]
outputs = ["y", "lag"]
A = [[0, 1, 0, 0], [-400, -20, 400, 0], [0, 0, 0, 0], [0, 0, 10, -10]]
B = [[0], [0], [0], [0]]
C = [[1, 0, 0, 0], [0, 0, 0, 1]]
initial_state = [0, 0, 1, 0]
[[bus]]
number = 1
[trace]
rate_hz = 1000
[[assert]]
signal = "plant.y"
step_from = 0.0
step_to = 1.0
from_s = 0.0
max_overshoot = 0.20
[[assert]]
signal = "plant.y"
step_from = 0.0
step_to = 1.0
from_s = 0.0
max_overshoot = 0.10
[[assert]]
signal = "plant.lag"
step_from = 0.0
step_to = 1.0
from_s = 0.0
max_settle_s = 0.40
[[assert]]
signal = "plant.lag"
step_from = 0.0
step_to = 1.0
from_s = 0.0
max_settle_s = 0.35
[[assert]]
signal = "plant.lag"
step_from = 0.0
step_to = 1.0
from_s = 0.0
to_s = 0.3
)";
  World world(parse_scenario(plant, "step.toml"));
  const auto path = std::filesystem::temp_directory_path() / "hil_recorder_step_test.csv";
  Recorder rec(world, path);
  world.advance_to(std::chrono::seconds(1));
  const auto s = rec.summary({});
  const auto& a = s["assertions"];
  EXPECT_NEAR(a[0]["overshoot_pct"].get<double>(), 16.30, 0.05) << a[0].dump();
  EXPECT_TRUE(a[0]["passed"].get<bool>());
  EXPECT_FALSE(a[1]["passed"].get<bool>());
  EXPECT_NEAR(a[2]["settling_s"].get<double>(), 0.391, 0.0015) << a[2].dump();
  EXPECT_DOUBLE_EQ(a[2]["overshoot_pct"].get<double>(), 0.0);
  EXPECT_TRUE(a[2]["passed"].get<bool>());
  EXPECT_FALSE(a[3]["passed"].get<bool>());
  EXPECT_FALSE(a[4]["passed"].get<bool>());  // still outside the band when its window ends
  EXPECT_NE(a[4]["detail"].get<std::string>().find("never settled"), std::string::npos)
      << a[4].dump();
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace hil::emulator

namespace hil::emulator {
namespace {

TEST(RecorderTest, AViolationBetweenTraceSamplesFailsTheAssertion) {
  // y = sin(2π·10 t): at the 10 Hz trace rate every sample is a zero crossing (|y| < 1e-6), but
  // the peaks of 1 in between exceed the limit, and the assertion sees every plant step.
  const std::string oscillator = R"(
[plant]
type = "linear_state_space"
[plant.params]
states = ["s", "c"]
inputs = ["u"]
outputs = ["y"]
A = [[0, 62.83185307179586], [-62.83185307179586, 0]]
B = [[0], [0]]
C = [[1, 0]]
initial_state = [0, 1]
[[bus]]
number = 1
[trace]
rate_hz = 10
[[assert]]
name = "|y| below 0.5"
signal = "plant.y"
abs = true
max = 0.5
)";
  World world(parse_scenario(oscillator, "oscillator.toml"));
  const auto path = std::filesystem::temp_directory_path() / "hil_recorder_between_test.csv";
  {
    Recorder rec(world, path);
    world.advance_to(std::chrono::seconds(1));
    rec.flush();
    const auto summary = rec.summary({});
    EXPECT_FALSE(summary["assertions"][0]["passed"].get<bool>()) << summary.dump();
    EXPECT_GT(summary["assertions"][0]["extreme"].get<double>(), 0.99);
    EXPECT_NE(summary["assertions"][0]["detail"].get<std::string>().find("t = 0.00"),
              std::string::npos)
        << summary.dump();  // first above 0.5 at t = 1/120 s (sin = 0.5), between the samples 0 and
                            // 0.1 s
  }
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  const auto split = [](const std::string& l) {
    std::vector<std::string> out;
    std::stringstream ss(l);
    for (std::string f; std::getline(ss, f, ',');) out.push_back(f);
    return out;
  };
  const auto header = split(line);
  const auto column = std::find(header.begin(), header.end(), "y.y") - header.begin();
  ASSERT_LT(column, static_cast<long>(header.size())) << line;
  double trace_max = 0.0;
  int rows = 0;
  while (std::getline(in, line)) {
    trace_max = std::max(trace_max, std::abs(std::stod(split(line)[column])));
    ++rows;
  }
  EXPECT_EQ(rows, 11);
  EXPECT_LT(trace_max, 1e-3);  // the trace alone would never have seen it
  std::filesystem::remove(path);
}

TEST(RecordFileTest, ARecordAsBigAsTheBufferIsWrittenInOrderAndCounted) {
  // An MCAP chunk (≥ 64 KiB) is written from where it is, after the records buffered before it:
  // the file is every record in the order given, and each is counted once.
  const auto path = std::filesystem::temp_directory_path() /
                    ("hil-record-file-test-" + std::to_string(::getpid()) + ".bin");
  const std::string small_a(100, 'a'), big(200 * 1024, 'B'), small_c(50, 'c');
  {
    RecordFile f(path);
    f.append(small_a, 1.0);
    f.append(big, 2.0);
    EXPECT_EQ(f.records_written(), 2u);  // the big one flushed what came before it, then itself
    EXPECT_DOUBLE_EQ(f.complete_until(), 2.0);
    f.append(small_c, 3.0);
    f.flush();
    EXPECT_EQ(f.records_written(), 3u);
    EXPECT_DOUBLE_EQ(f.complete_until(), 3.0);
    EXPECT_EQ(f.records_lost(), 0u);
    EXPECT_EQ(f.error(), "");
  }
  std::ifstream in(path, std::ios::binary);
  const std::string got((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(got, small_a + big + small_c);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace hil::emulator
