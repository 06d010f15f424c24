// SPDX-License-Identifier: MIT
// Every scenario error names FILE:LINE:COL, the full key and, where one exists, the nearest valid
// name; nothing invalid is accepted. One table of broken scenarios, each with its exact message
// start, and the `extends` merge rules (append, merge by name, remove, replace).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "emulator/scenario.hpp"
#include "emulator/world.hpp"

namespace hil::emulator {
namespace {

namespace fs = std::filesystem;

/// A bench rig (bus 1, an MD25 and an MPU-9150, one wire) to break one line at a time. Line
/// numbers below count from its first line.
const char* kRig = R"([plant]
type = "bench"
[[bus]]
number = 1
[[device]]
name = "md25"
type = "md25"
[[device]]
name = "imu"
type = "mpu9150"
[[wire]]
from = "plant.left_angle_rad"
to = "md25.encoder1_angle_rad"
)";  // 13 lines

/// A temporary folder of scenario files.
class Files {
 public:
  Files() {
    char templ[] = "/tmp/hil-scenario-test-XXXXXX";
    dir_ = ::mkdtemp(templ);
  }
  ~Files() { fs::remove_all(dir_); }
  Files(const Files&) = delete;
  Files& operator=(const Files&) = delete;
  std::string write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }
  [[nodiscard]] std::string path(const std::string& name) const { return (dir_ / name).string(); }

 private:
  fs::path dir_;
};

/// The error of loading `main` (and building its World, as `hil check` does), or "ok".
std::string error_of(const std::string& main) {
  try {
    World world(load_scenario(main));
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "ok";
}

struct Broken {
  const char* what;
  std::map<std::string, std::string> files;  ///< name → text; "s.toml" is loaded
  const char* starts;    ///< FILE:LINE:COL: key '...'  (FILE relative to the folder)
  const char* contains;  ///< and this, further on
};

const std::string rig = kRig;

const Broken kBroken[] = {
    {"syntax error", {{"s.toml", "name = \"x\"\n[plant\n"}}, "s.toml:2:7:", "Error while parsing"},
    {"a key given twice",
     {{"s.toml", rig + "[run]\nseed = 1\nseed = 2\n"}},
     "s.toml:16:",
     "cannot redefine"},
    {"misspelled top-level table",
     {{"s.toml", rig + "[[devices]]\nname = \"x\"\n"}},
     "s.toml:14:1: key 'devices'",
     "did you mean \"device\"?"},
    {"misspelled [time] key",
     {{"s.toml", "[time]\nstepms = 1.0\n" + rig}},
     "s.toml:2:10: key 'time.stepms'",
     "did you mean \"step_ms\"?"},
    {"wrong type",
     {{"s.toml", "[time]\nstep_ms = \"1\"\n" + rig}},
     "s.toml:2:11: key 'time.step_ms'",
     "expected a number"},
    {"out of range",
     {{"s.toml", "[time]\nstep_ms = 0\n" + rig}},
     "s.toml:2:11: key 'time.step_ms'",
     "outside 0.01..100"},
    {"unknown time mode",
     {{"s.toml", "[time]\nmode = \"fast\"\n" + rig}},
     "s.toml:2:8: key 'time.mode'",
     "\"wall\" or \"virtual\""},
    {"epoch in year 9999",
     {{"s.toml", "[time]\nepoch_utc = \"9999-01-01T00:00:00Z\"\n" + rig}},
     "s.toml:2:13: key 'time.epoch_utc'",
     "1970-01-01 .. 2199-12-31"},
    {"epoch not a time",
     {{"s.toml", "[time]\nepoch_utc = \"yesterday\"\n" + rig}},
     "s.toml:2:13: key 'time.epoch_utc'",
     "expected a UTC time"},
    {"epoch on February 30",
     {{"s.toml", "[time]\nepoch_utc = \"2026-02-30T00:00:00Z\"\n" + rig}},
     "s.toml:2:13: key 'time.epoch_utc'",
     "not a date and time"},
    {"epoch at second 61",
     {{"s.toml", "[time]\nepoch_utc = \"2026-01-01T23:59:61Z\"\n" + rig}},
     "s.toml:2:13: key 'time.epoch_utc'",
     ""},
    {"a name that climbs out of runs/",
     {{"s.toml", "name = \"../../etc/x\"\n" + rig}},
     "s.toml:1:8: key 'name'",
     "it names the run directory"},
    {"a name with a newline",
     {{"s.toml", "name = \"a\\nb\"\n" + rig}},
     "s.toml:1:8: key 'name'",
     "\"a\\x0ab\""},
    {"an assertion window after the run's end",
     {{"s.toml", rig + "[run]\nduration_s = 5\n[[assert]]\nname = \"late\"\nsignal = "
                       "\"plant.left_angle_rad\"\nmax = 1\nfrom_s = 5\n"}},
     "s.toml:16:1: key 'from_s'",
     "at or after the end of the run (duration_s = 5 s)"},
    {"no [plant]",
     {{"s.toml", "[[bus]]\nnumber = 1\n"}},
     "s.toml:1:1: key 'plant'",
     "'type' is required"},
    {"misspelled plant type",
     {{"s.toml", "[plant]\ntype = \"balance_robo\"\n"}},
     "s.toml:2:8: key 'plant.type'",
     "did you mean \"balance_robot\"?"},
    {"misspelled plant parameter",
     {{"s.toml", "[plant]\ntype = \"balance_robot\"\n[plant.params]\ninitial_tilt_dg = 3.0\n"}},
     "s.toml:4:19: key 'plant.params.initial_tilt_dg'",
     "did you mean \"initial_tilt_deg\"?"},
    {"NaN plant parameter",
     {{"s.toml", "[plant]\ntype = \"balance_robot\"\n[plant.params]\ngravity_mps2 = nan\n"}},
     "s.toml:4:16: key 'plant.params.gravity_mps2'",
     "not a finite number"},
    {"infinite entry of imu_mount_m",
     {{"s.toml",
       "[plant]\ntype = \"balance_robot\"\n[plant.params]\nimu_mount_m = [0.0, inf, 0.1]\n"}},
     "s.toml:4:15: key 'plant.params.imu_mount_m'",
     "entry 1 is inf"},
    {"NaN in a state-space matrix",
     {{"s.toml",
       "[plant]\ntype = \"linear_state_space\"\n[plant.params]\nstates = [\"a\"]\ninputs = "
       "[\"u\"]\noutputs = [\"y\"]\n"
       "A = [[nan]]\nB = [[1]]\nC = [[1]]\n"}},
     "s.toml:7:5: key 'plant.params.A'",
     "entry [0][0] is nan"},
    {"non-physical plant parameter (validate)",
     {{"s.toml",
       "[plant]\ntype = \"maglev\"\n[plant.params]\nmin_gap_m = 0.02\nmax_gap_m = 0.01\n"}},
     "s.toml:3:1:",
     "plant \"maglev\""},
    {"bus declared twice",
     {{"s.toml", rig + "[[bus]]\nnumber = 1\n"}},
     "s.toml:15:10: key 'bus[1].number'",
     "declared twice"},
    {"misspelled adapter",
     {{"s.toml", "[plant]\ntype = \"bench\"\n[[bus]]\nnumber = 1\nadapter = \"bcm2836\"\n"}},
     "s.toml:5:11: key 'bus[0].adapter'",
     "did you mean \"bcm2835\"?"},
    {"device without a name",
     {{"s.toml", rig + "[[device]]\ntype = \"md25\"\naddress = 0x59\n"}},
     "s.toml:14:1: key 'device[2].name'",
     "needs a name"},
    {"device name used twice",
     {{"s.toml", rig + "[[device]]\nname = \"md25\"\ntype = \"md25\"\naddress = 0x59\n"}},
     "s.toml:15:8: key 'device[2].name'",
     "used twice"},
    {"misspelled device type",
     {{"s.toml", rig + "[[device]]\nname = \"x\"\ntype = \"mpu9105\"\naddress = 0x69\n"}},
     "s.toml:16:8: key 'device[2].type'",
     "did you mean \"mpu9150\"?"},
    {"device on an undeclared bus",
     {{"s.toml", rig + "[[device]]\nname = \"x\"\ntype = \"md25\"\nbus = 3\n"}},
     "s.toml:17:7: key 'device[2].bus'",
     "bus 3 is not declared"},
    {"MD25 at an address it cannot have",
     {{"s.toml", rig + "[[device]]\nname = \"m2\"\ntype = \"md25\"\naddress = 0x40\n"}},
     "s.toml:17:11: key 'device[2].address'",
     "0x58..0x5F"},
    {"MPU-9150 at 0x70",
     {{"s.toml", rig + "[[device]]\nname = \"m2\"\ntype = \"mpu9150\"\naddress = 0x70\n"}},
     "s.toml:17:11: key 'device[2].address'",
     "0x68 or 0x69"},
    {"a DAQ board with an address",
     {{"s.toml", rig + "[[device]]\nname = \"Dev1\"\ntype = \"pci6221\"\naddress = 0x20\n"}},
     "s.toml:17:11: key 'device[2].address'",
     "has no I2C address"},
    {"misspelled device option",
     {{"s.toml", rig + "[device.options]\nregulation_kq = 1.0\n"}},
     "s.toml:15:17: key 'device[1].options.regulation_kq'",
     "unknown key"},
    {"device option out of range",
     {{"s.toml",
       "[plant]\ntype = \"bench\"\n[[bus]]\nnumber = 1\n[[device]]\nname = \"m\"\ntype = \"md25\"\n"
       "[device.options]\nsoftware_revision = 300\n"}},
     "s.toml:9:21: key 'device[0].options.software_revision'",
     "outside 0..255"},
    {"wire end without a dot",
     {{"s.toml", rig + "[[wire]]\nfrom = \"plant\"\nto = \"md25.encoder2_angle_rad\"\n"}},
     "s.toml:15:8: key 'from'",
     "must be \"plant.SIGNAL\""},
    {"wire from a misspelled device",
     {{"s.toml",
       rig + "[[wire]]\nfrom = \"md52.motor1_voltage_v\"\nto = \"plant.left_voltage_v\"\n"}},
     "s.toml:15:8: key 'from'",
     "did you mean \"md25\"?"},
    {"wire into a misspelled plant input",
     {{"s.toml",
       rig + "[[wire]]\nfrom = \"md25.motor1_voltage_v\"\nto = \"plant.left_voltage\"\n"}},
     "s.toml:16:6: key 'to'",
     "did you mean \"left_voltage_v\"?"},
    {"two wires into one input",
     {{"s.toml",
       rig + "[[wire]]\nfrom = \"plant.right_angle_rad\"\nto = \"md25.encoder1_angle_rad\"\n"}},
     "s.toml:16:6: key 'wire[1].to'",
     "already has a wire (at s.toml:11:1)"},
    {"assertion on a misspelled signal",
     {{"s.toml", rig + "[[assert]]\nsignal = \"plant.left_angle_rd\"\nmax = 1\n"}},
     "s.toml:15:10: key 'signal'",
     "did you mean \"plant.left_angle_rad\"?"},
    {"assertion on an event the rig cannot emit",
     {{"s.toml", rig + "[[assert]]\nno_event = \"fell\"\n"}},
     "s.toml:15:12: key 'no_event'",
     "could never fail"},
    {"assertion on a misspelled event",
     {{"s.toml", "[plant]\ntype = \"balance_robot\"\n[[assert]]\nno_event = \"falls\"\n"}},
     "s.toml:4:12: key 'no_event'",
     "did you mean \"fell\"?"},
    {"assertion with neither signal nor event",
     {{"s.toml", rig + "[[assert]]\nname = \"empty\"\nmax = 1\n"}},
     "s.toml:14:1: key 'assert[0].signal'",
     "either a 'signal' or a 'no_event'"},
    {"assertion with min above max",
     {{"s.toml", rig + "[[assert]]\nsignal = \"plant.left_angle_rad\"\nmin = 2\nmax = 1\n"}},
     "s.toml:16:7: key 'assert[0].min'",
     "above max"},
    {"assertion name used twice",
     {{"s.toml", rig + "[[assert]]\nname = \"a\"\nsignal = \"plant.left_angle_rad\"\nmax = "
                       "1\n[[assert]]\nname = \"a\"\n"
                       "signal = \"plant.left_angle_rad\"\nmin = 0\n"}},
     "s.toml:19:8: key 'assert[1].name'",
     "used twice"},
    {"unknown [run] ends",
     {{"s.toml", rig + "[run]\nends = \"by_itsself\"\n"}},
     "s.toml:15:8: key 'run.ends'",
     "did you mean \"by_itself\"?"},
    {"expect_exit out of range",
     {{"s.toml", rig + "[run]\nexpect_exit = 300\n"}},
     "s.toml:15:15: key 'run.expect_exit'",
     "outside 0..255"},
    {"duration of zero",
     {{"s.toml", rig + "[run]\nduration_s = 0\n"}},
     "s.toml:15:14: key 'run.duration_s'",
     "outside 0.001..1000000"},
    {"infinite trace rate",
     {{"s.toml", rig + "[trace]\nrate_hz = inf\n"}},
     "s.toml:15:11: key 'trace.rate_hz'",
     "not a finite number"},
    {"extends a device file",
     {{"s.toml", "extends = \"/dev/zero\"\n"}},
     "s.toml:1:11: key 'extends'",
     "/dev/zero is not a regular file"},
    {"extends a missing file",
     {{"s.toml", "extends = \"nope.toml\"\n"}},
     "s.toml:1:11: key 'extends'",
     "cannot open"},
    {"extends itself",
     {{"s.toml", "extends = \"s.toml\"\n"}},
     "s.toml:1:11: key 'extends'",
     "extends itself"},
    {"extends a base that extends it",
     {{"s.toml", "extends = \"b.toml\"\n"}, {"b.toml", "extends = \"s.toml\"\n"}},
     "b.toml:1:11: key 'extends'",
     "extends itself"},
    {"misspelled key in the child of an extends",
     {{"s.toml", "extends = \"b.toml\"\n[plant.params]\nimu_rol_deg = 1\n"}, {"b.toml", rig}},
     "s.toml:3:15: key 'plant.params.imu_rol_deg'",
     "did you mean \"imu_roll_deg\"?"},
    {"bad key in the base of an extends",
     {{"s.toml", "extends = \"b.toml\"\nname = \"child\"\n"},
      {"b.toml", rig + "[run]\nduraton_s = 1\n"}},
     "b.toml:15:13: key 'run.duraton_s'",
     "did you mean \"duration_s\"?"},
    {"remove in a scenario that extends nothing",
     {{"s.toml", rig + "[[device]]\nname = \"imu\"\nremove = true\n"}},
     "s.toml:16:10: key 'device[2].remove'",
     "only a scenario that extends another"},
    {"remove of an entry the base does not have",
     {{"s.toml", "extends = \"b.toml\"\n[[device]]\nname = \"gyro\"\nremove = true\n"},
      {"b.toml", rig}},
     "s.toml:2:1: remove = true",
     "no [[device]] with name = \"gyro\""},
    {"remove with other keys",
     {{"s.toml",
       "extends = \"b.toml\"\n[[device]]\nname = \"imu\"\nremove = true\ntype = \"md25\"\n"},
      {"b.toml", rig}},
     "s.toml:2:1:",
     "has only its 'name'"},
    // toml++ 3.3 reaches undefined behaviour on some of these (fuzz/campaign_fuzz.cpp found
    // U+00A7): they are refused before it parses.
    {"a non-ASCII character where a key starts",
     {{"s.toml", "# comment \u00b0 and \"\u00e9\" are fine\n\u00a7 = 1\n" + rig}},
     "s.toml:2:1: a non-ASCII character (U+00A7) outside a string or a comment",
     ""},
    {"a non-ASCII character after a multi-line string",
     {{"s.toml", "description = \"\"\"\n\u00e9 \\\"\"\" still in\"\"\"\" x = \uFE50\n" + rig}},
     "s.toml:2:25: a non-ASCII character (U+FE50)",
     ""},
    {"a removed device still wired",
     {{"s.toml", "extends = \"b.toml\"\n[[device]]\nname = \"md25\"\nremove = true\n"},
      {"b.toml", rig}},
     "b.toml:13:6: key 'to'",
     "no device named \"md25\""},
};

void PrintTo(const Broken& b, std::ostream* os) { *os << b.what; }

class BrokenScenarioTest : public ::testing::TestWithParam<Broken> {};

TEST_P(BrokenScenarioTest, IsRejectedWithItsLocation) {
  const Broken& b = GetParam();
  Files files;
  for (const auto& [name, text] : b.files) files.write(name, text);
  const std::string folder = fs::path(files.path("s.toml")).parent_path().string() + "/";
  std::string e = error_of(files.path("s.toml"));
  // Messages name files as given; make them relative to the folder for the table.
  for (std::size_t at = e.find(folder); at != std::string::npos; at = e.find(folder))
    e.erase(at, folder.size());
  EXPECT_EQ(e.rfind(b.starts, 0), 0u)
      << b.what << ":\n  got:      " << e << "\n  expected: " << b.starts << "…";
  EXPECT_NE(e.find(b.contains), std::string::npos)
      << b.what << ":\n  got: " << e << "\n  lacks: " << b.contains;
}

INSTANTIATE_TEST_SUITE_P(Table, BrokenScenarioTest, ::testing::ValuesIn(kBroken),
                         [](const ::testing::TestParamInfo<Broken>& info) {
                           std::string n = info.param.what;
                           for (char& c : n)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return n;
                         });

TEST(BrokenScenarioTableTest, HoldsAtLeastThirtyCases) { EXPECT_GE(std::size(kBroken), 30u); }

// --- extends ---------------------------------------------------------------------------------

const char* kBase = R"(name = "base"
[plant]
type = "balance_robot"
[plant.params]
initial_tilt_deg = 3.0
hold_s = 0.3
[[bus]]
number = 1
[[device]]
name = "md25"
type = "md25"
[device.options]
battery_open_circuit_v = 12.6
regulation_kp = 0.5
[[device]]
name = "imu"
type = "mpu9150"
[[wire]]
from = "md25.motor1_voltage_v"
to = "plant.left_voltage_v"
[[wire]]
from = "md25.motor2_voltage_v"
to = "plant.right_voltage_v"
[[assert]]
name = "never falls"
no_event = "fell"
[[assert]]
name = "upright"
signal = "plant.tilt_deg"
abs = true
max = 5.0
from_s = 2.0
)";

TEST(ScenarioExtendsTest, ChildAssertionsAppendToTheBase) {
  Files f;
  f.write("base.toml", kBase);
  const Scenario s =
      load_scenario(f.write("child.toml",
                            "extends = \"base.toml\"\n[[assert]]\nname = \"stays near\"\n"
                            "signal = \"plant.x_m\"\nabs = true\nmax = 1.0\n"));
  ASSERT_EQ(s.assertions.size(), 3u);
  EXPECT_EQ(s.assertions[0].name, "never falls");
  EXPECT_EQ(s.assertions[1].name, "upright");
  EXPECT_EQ(s.assertions[2].name, "stays near");
  EXPECT_EQ(s.devices.size(), 2u);
  EXPECT_EQ(s.wires.size(), 2u);
  EXPECT_EQ(s.files.size(), 2u);
}

TEST(ScenarioExtendsTest, AnEntryWithTheSameNameMergesKeyByKey) {
  Files f;
  f.write("base.toml", kBase);
  const Scenario s = load_scenario(
      f.write("child.toml",
              "extends = \"base.toml\"\n[[device]]\nname = \"md25\"\naddress = "
              "0x59\n[device.options]\nregulation_kp = 0.8\n"
              "[[device]]\nname = \"imu2\"\ntype = \"mpu9150\"\naddress = 0x69\n"
              "[[wire]]\nfrom = \"md25.motor1_voltage_v\"\nto = \"plant.right_voltage_v\"\n"
              "[[assert]]\nname = \"upright\"\nmax = 2.0\n"));
  ASSERT_EQ(s.devices.size(), 3u);
  EXPECT_EQ(s.devices[0].name, "md25");
  EXPECT_EQ(s.devices[0].type, "md25");   // kept from the base
  EXPECT_EQ(s.devices[0].address, 0x59);  // changed by the child
  World w(s);                             // reads the options
  const std::string resolved = resolved_toml(w.scenario());
  EXPECT_NE(resolved.find("regulation_kp = 0.8"), std::string::npos) << resolved;
  EXPECT_NE(resolved.find("battery_open_circuit_v = 12.6"), std::string::npos) << resolved;
  EXPECT_EQ(s.devices[2].name, "imu2");  // a new name adds a device
  ASSERT_EQ(s.wires.size(), 2u);         // same `to`: the base's wire changed its source
  EXPECT_EQ(s.wires[1].to, "plant.right_voltage_v");
  EXPECT_EQ(s.wires[1].from, "md25.motor1_voltage_v");
  ASSERT_EQ(s.assertions.size(), 2u);
  EXPECT_EQ(*s.assertions[1].max, 2.0);
  EXPECT_EQ(s.assertions[1].from_s, 2.0);  // the rest of the base's assertion stays
}

TEST(ScenarioExtendsTest, RemoveDropsAndReplaceReplacesABaseEntry) {
  Files f;
  f.write("base.toml", kBase);
  const Scenario s = load_scenario(
      f.write("child.toml",
              "extends = \"base.toml\"\n[[assert]]\nname = \"never falls\"\nremove = true\n"
              "[[assert]]\nname = \"upright\"\nreplace = true\nsignal = \"plant.x_m\"\nmin = -1.0\n"
              "[[wire]]\nto = \"plant.right_voltage_v\"\nremove = true\n"
              "[[device]]\nname = \"imu\"\nreplace = true\ntype = \"mpu9150\"\naddress = 0x69\n"));
  ASSERT_EQ(s.assertions.size(), 1u);
  EXPECT_EQ(s.assertions[0].name, "upright");
  EXPECT_EQ(s.assertions[0].signal, "plant.x_m");
  EXPECT_FALSE(s.assertions[0].max);  // replaced whole: the base's max is gone
  EXPECT_EQ(s.assertions[0].from_s, 0.0);
  ASSERT_EQ(s.wires.size(), 1u);
  EXPECT_EQ(s.wires[0].to, "plant.left_voltage_v");
  EXPECT_EQ(s.devices[1].address, 0x69);
}

TEST(ScenarioExtendsTest, AChildMayRemoveEveryAssertionOfItsBase) {
  Files f;
  f.write("base.toml", kBase);
  const Scenario s = load_scenario(
      f.write("child.toml",
              "extends = \"base.toml\"\n[[assert]]\nname = \"never falls\"\nremove = true\n"
              "[[assert]]\nname = \"upright\"\nremove = true\n"));
  EXPECT_TRUE(s.assertions.empty());
}

TEST(ScenarioTest, ADefaultNameFromTheFileNameIsMadeSafe) {
  Files f;
  const Scenario s = load_scenario(f.write("my rig (v2).toml", kRig));
  EXPECT_EQ(s.name, "my_rig__v2_");
}

TEST(ScenarioExtendsTest, ErrorsInheritedFromTheBaseKeepTheirFileAndLine) {
  Files f;
  f.write("base.toml", kBase);
  const std::string e = error_of(f.write("child.toml",
                                         "extends = \"base.toml\"\n[[device]]\nname = \"md25\"\n"
                                         "[device.options]\nregulaton_kp = 0.8\n"));
  EXPECT_EQ(e.rfind(f.path("child.toml") + ":5:16: key 'device[0].options.regulaton_kp'", 0), 0u)
      << e;
  EXPECT_NE(e.find("did you mean \"regulation_kp\"?"), std::string::npos) << e;
}

TEST(ScenarioExtendsTest, TheShippedPublishedPidScenarioKeepsEveryBaseAssertion) {
  const Scenario s = load_scenario(HIL_SOURCE_DIR "/scenarios/balance_robot_published_pid.toml");
  ASSERT_EQ(s.assertions.size(), 2u);
  EXPECT_EQ(s.assertions[0].no_event, "fell");
}

}  // namespace
}  // namespace hil::emulator
