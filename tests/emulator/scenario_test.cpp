// SPDX-License-Identifier: MIT
// Scenario files: the shipped ones load; bad ones fail naming file, line and key.
#include "emulator/scenario.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "emulator/world.hpp"

#include <algorithm>
#include <cmath>

namespace hil::emulator {
namespace {

std::string error_of(const std::string& text) {
  try {
    World world(parse_scenario(text, "bad.toml"));
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "no error";
}

const char* kMinimal = R"(
[plant]
type = "bench"
[[bus]]
number = 1
)";

TEST(ScenarioTest, ShippedBenchScenarioLoads) {
  const Scenario s = load_scenario(HIL_SOURCE_DIR "/scenarios/md25_bench.toml");
  EXPECT_EQ(s.name, "md25_bench");
  ASSERT_EQ(s.buses.size(), 1u);
  EXPECT_EQ(s.buses[0].profile.kind, protocol::AdapterKind::kBcm2835);
  EXPECT_EQ(s.buses[0].profile.clock_hz, 100'000u);
  ASSERT_EQ(s.devices.size(), 2u);
  EXPECT_EQ(s.devices[0].address, 0x58);
  EXPECT_EQ(s.devices[1].address, 0x68);
  World world(s);
  EXPECT_NE(world.bus(1).target_at(0x58), nullptr);
  EXPECT_NE(world.bus(1).target_at(0x68), nullptr);
  EXPECT_EQ(world.bus(1).target_at(0x0C), nullptr);
}

// The loader's product is complete before any World exists (issue #13 item 5): every device
// option's default and every plant parameter is in the resolved record, every device has its
// config, every wire its ends; a World built from it adds nothing to the record.
TEST(ScenarioResolveTest, LoadingResolvesEverythingWithoutAWorld) {
  for (const char* name :
       {"balance_robot", "double_pendulum", "maglev", "daq_bench", "imu9250_bench", "md25_bench"}) {
    SCOPED_TRACE(name);
    const Scenario s = load_scenario(std::string(HIL_SOURCE_DIR "/scenarios/") + name + ".toml");
    ASSERT_NE(s.plant, nullptr);
    for (const DeviceSpec& d : s.devices) {
      ASSERT_NE(d.config, nullptr) << d.name;
      EXPECT_FALSE(d.config->inputs.empty() && d.config->outputs.empty()) << d.name;
    }
    for (const WireSpec& w : s.wires) {
      const auto& names = w.source.plant
                              ? std::vector<std::string_view>(s.plant->output_names().begin(),
                                                              s.plant->output_names().end())
                              : s.devices[w.source.node].config->outputs;
      ASSERT_LT(w.source.port, names.size());
      EXPECT_EQ(w.from.substr(w.from.find('.') + 1), names[w.source.port]) << w.where;
    }
    const std::string before = resolved_toml(s);
    const auto record = nlohmann::json::parse(resolved_json(s));
    ASSERT_EQ(record["device"].size(), s.devices.size());
    for (std::size_t i = 0; i < s.devices.size(); ++i)  // every type has at least one option
      EXPECT_FALSE(record["device"][i]["options"].empty()) << s.devices[i].name;
    EXPECT_FALSE(record["plant"]["params"].empty());
    const World world(s);
    EXPECT_EQ(resolved_toml(world.scenario()), before);
  }
}

TEST(ScenarioResolveTest, DefaultsOfADeviceAreRecordedAtLoad) {
  const Scenario s = parse_scenario(std::string(kMinimal) + R"(
[[device]]
name = "m"
type = "md25"
)",
                                    "t.toml");
  const std::string text = resolved_toml(s);
  // md25::kOptions rows, with their defaults, before any World.
  EXPECT_NE(text.find("battery_open_circuit_v = 12.0"), std::string::npos) << text;
}

TEST(ScenarioResolveTest, AWorldRefusesAnUnresolvedScenario) {
  EXPECT_THROW(World{Scenario{}}, std::logic_error);
}

TEST(ScenarioTest, SyntaxErrorNamesFileAndLine) {
  EXPECT_EQ(error_of("name = \"x\"\n[plant\n").rfind("bad.toml:2:", 0), 0u)
      << error_of("name = \"x\"\n[plant\n");
}

TEST(ScenarioTest, UnknownKeyIsRejectedWithItsLine) {
  const std::string e = error_of(std::string(kMinimal) + "colour = 5\n");
  EXPECT_NE(e.find("bad.toml:6:"), std::string::npos) << e;
  EXPECT_NE(e.find("'bus[0].colour': unknown key"), std::string::npos) << e;
}

TEST(ScenarioTest, WrongTypeNamesTheFullKey) {
  const std::string e = error_of(std::string(kMinimal) + "adapter = 7\n");
  EXPECT_NE(e.find("bad.toml:6:"), std::string::npos) << e;
  EXPECT_NE(e.find("'bus[0].adapter'"), std::string::npos) << e;
}

TEST(ScenarioTest, VirtualTimeKeysAreReadAndBadValuesNamed) {
  const Scenario s = parse_scenario(
      std::string("[time]\nmode = \"virtual\"\nepoch_utc = \"2030-06-01T12:00:00Z\"\n"
                  "cpu_time = \"fixed\"\ncall_cost_us = 3.5\ncpu_scale = 2.0\n") +
          kMinimal,
      "t.toml");
  EXPECT_EQ(s.time_mode, "virtual");
  EXPECT_EQ(s.epoch_ns, 1'906'545'600'000'000'000ull);  // 2030-06-01T12:00:00Z
  EXPECT_EQ(s.cpu_time, "fixed");
  EXPECT_EQ(s.call_cost_ns, 3'500u);
  EXPECT_EQ(s.cpu_scale, 2.0);
  const Scenario d = parse_scenario(kMinimal, "d.toml");
  EXPECT_EQ(d.time_mode, "wall");
  EXPECT_EQ(d.epoch_ns, 1'767'225'600'000'000'000ull);  // 2026-01-01T00:00:00Z
  EXPECT_EQ(d.cpu_time, "measured");
  std::string e = error_of(std::string("[time]\nmode = \"fast\"\n") + kMinimal);
  EXPECT_NE(e.find("'time.mode'"), std::string::npos) << e;
  EXPECT_NE(e.find("\"wall\" or \"virtual\""), std::string::npos) << e;
  e = error_of(std::string("[time]\nepoch_utc = \"yesterday\"\n") + kMinimal);
  EXPECT_NE(e.find("'time.epoch_utc'"), std::string::npos) << e;
  e = error_of(std::string("[time]\ncpu_time = \"guess\"\n") + kMinimal);
  EXPECT_NE(e.find("'time.cpu_time'"), std::string::npos) << e;
  e = error_of(std::string("[time]\ncpu_scale = -1.0\n") + kMinimal);
  EXPECT_NE(e.find("'time.cpu_scale'"), std::string::npos) << e;
}

TEST(ScenarioTest, StepAssertionsNeedATimeAndTwoDifferentLevels) {
  const std::string base =
      std::string(kMinimal) + "[[assert]]\nsignal = \"plant.left_angle_rad\"\n";
  std::string e = error_of(base + "step_from = 1.0\nstep_to = 1.0\nfrom_s = 0.5\n");
  EXPECT_NE(e.find("'assert[0].step_to'"), std::string::npos) << e;
  e = error_of(base + "step_from = 0.0\nstep_to = 1.0\n");
  EXPECT_NE(e.find("'assert[0].from_s'"), std::string::npos) << e;
  const Scenario s = parse_scenario(
      base + "step_from = 0.0\nstep_to = 2.0\nfrom_s = 0.5\nmax_settle_s = 0.2\n", "s.toml");
  ASSERT_EQ(s.assertions.size(), 1u);
  EXPECT_EQ(*s.assertions[0].step_to, 2.0);
  EXPECT_EQ(s.assertions[0].max_overshoot, 0.05);
  EXPECT_EQ(s.assertions[0].settle_band, 0.02);
  EXPECT_EQ(s.assertions[0].max_settle_s, 0.2);
}

TEST(ScenarioTest, OutOfRangeDeviceOptionNamesTheKey) {
  const std::string e = error_of(std::string(kMinimal) + R"(
[[device]]
name = "md25"
type = "md25"
[device.options]
software_revision = 300
)");
  EXPECT_NE(e.find("'device[0].options.software_revision'"), std::string::npos) << e;
  EXPECT_NE(e.find("bad.toml:11:"), std::string::npos) << e;
}

TEST(ScenarioTest, DuplicateAddressIsRejected) {
  const std::string e = error_of(std::string(kMinimal) + R"(
[[device]]
name = "a"
type = "mpu9150"
[[device]]
name = "b"
type = "mpu9150"
)");
  EXPECT_NE(e.find("'device[1].address'"), std::string::npos) << e;
  EXPECT_NE(e.find("used twice"), std::string::npos) << e;
}

TEST(ScenarioTest, UnknownDeviceTypeAndPlantAreRejected) {
  EXPECT_NE(error_of(std::string(kMinimal) + "[[device]]\nname = \"x\"\ntype = \"lsm303\"\n")
                .find("unknown device type"),
            std::string::npos);
  EXPECT_NE(
      error_of("[plant]\ntype = \"rocket\"\n[[bus]]\nnumber = 1\n").find("unknown plant type"),
      std::string::npos);
}

TEST(ScenarioTest, MisspelledWireEndIsRejectedWithTheChoices) {
  const std::string e = error_of(std::string(kMinimal) + R"(
[[device]]
name = "md25"
type = "md25"
[[wire]]
from = "plant.left_angle"
to = "md25.encoder1_angle_rad"
)");
  EXPECT_NE(e.find("bad.toml:11:8:"), std::string::npos) << e;
  EXPECT_NE(e.find("no output \"left_angle\""), std::string::npos) << e;
  EXPECT_NE(e.find("left_angle_rad"), std::string::npos) << e;
}

TEST(ScenarioTest, Md25OutsideItsAddressRangeIsRejected) {
  const std::string e = error_of(std::string(kMinimal) +
                                 "[[device]]\nname = \"m\"\ntype = \"md25\"\naddress = 0x40\n");
  EXPECT_NE(e.find("0x58..0x5F"), std::string::npos) << e;
}

TEST(ScenarioTest, MissingFileIsNamed) {
  try {
    (void)load_scenario("/nonexistent/rig.toml");
    FAIL();
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/rig.toml"), std::string::npos);
  }
}

}  // namespace
}  // namespace hil::emulator

namespace hil::emulator {
namespace {

TEST(ScenarioExtendsTest, ChildOverridesRunAndKeepsTheRig) {
  const Scenario s = load_scenario(HIL_SOURCE_DIR "/scenarios/balance_robot_published_pid.toml");
  EXPECT_EQ(s.name, "balance_robot_published_pid");
  EXPECT_EQ(s.command, (std::vector<std::string>{"balance_pid", "--controller", "pid"}));
  EXPECT_EQ(s.devices.size(), 2u);
  EXPECT_EQ(s.assertions.size(), 2u);
  EXPECT_EQ(s.plant_type, "balance_robot");
}

TEST(ScenarioExtendsTest, MissingBaseIsNamed) {
  try {
    (void)parse_scenario("extends = \"nope.toml\"\n", "/tmp/child.toml");
    FAIL();
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("/tmp/child.toml:1:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("nope.toml"), std::string::npos);
  }
}

TEST(LinearStateSpaceTest, IntegratesTheGivenMatricesAndMeasuresCxPlusDuPlusOffset) {
  // ẋ = -2 x + u, y = [3 x + 0.5 u + 1]; from x = 1 with u = 0, x(t) = e^{-2t}.
  World world(parse_scenario(R"(
[plant]
type = "linear_state_space"
[plant.params]
states = ["s"]
inputs = ["u"]
outputs = ["y"]
A = [[-2]]
B = [[1]]
C = [[3]]
D = [[0.5]]
output_offset = [1]
initial_state = [1]
[[bus]]
number = 1
)",
                             "lin.toml"));
  world.advance_to(std::chrono::milliseconds(500));
  EXPECT_NEAR(world.signal("plant.y"), 3.0 * std::exp(-1.0) + 1.0, 1e-9);  // RK4 at 1 ms
  EXPECT_NEAR(world.plant_state()[0], std::exp(-1.0), 1e-10);
}

TEST(LinearStateSpaceTest, MatrixShapesAreChecked) {
  const std::string e = error_of(R"(
[plant]
type = "linear_state_space"
[plant.params]
states = ["a", "b"]
inputs = ["u"]
outputs = ["y"]
A = [[0, 1]]
B = [[0], [1]]
C = [[1, 0]]
[[bus]]
number = 1
)");
  EXPECT_NE(e.find("'plant.params.A': expected 2 rows, got 1"), std::string::npos) << e;
}

TEST(BalanceRobotScenarioTest, TheRobotFallsWithoutAControllerAndTheEventIsRecorded) {
  World world(load_scenario(HIL_SOURCE_DIR "/scenarios/balance_robot.toml"));
  world.advance_to(std::chrono::seconds(3));
  const auto it = std::find_if(world.events().begin(), world.events().end(),
                               [](const Event& e) { return e.kind == "fell"; });
  ASSERT_NE(it, world.events().end());
  const Event& fell = *it;
  EXPECT_EQ(fell.source, "plant");
  // Held until 0.3 s, then from 3° with the unstable pole at ≈ 5 rad/s: down within ~1.5 s.
  EXPECT_GT(fell.time, std::chrono::milliseconds(500));
  EXPECT_LT(fell.time, std::chrono::seconds(2));
  EXPECT_DOUBLE_EQ(std::abs(world.signal("plant.tilt_deg")), 60.0);  // resting on the floor
}

}  // namespace
}  // namespace hil::emulator
