// SPDX-License-Identifier: MIT
// Every device and plant type's record (emulator/device_node.hpp, emulator/plant_model.hpp) is
// what its factory does: every documented option or parameter is read, with the documented
// default (the resolved scenario records each value read); a value outside the documented range
// is refused naming its key; nothing undocumented is read; and docs rows are complete.
#include <set>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "emulator/world.hpp"
#include "plants/maglev.hpp"

namespace hil::emulator {
namespace {

/// A bench rig with one device of `type` and `options` lines in its [device.options].
std::string device_scenario(std::string_view type, const std::string& options) {
  return "[plant]\ntype = \"bench\"\n[[bus]]\nnumber = 1\n[[device]]\nname = \"d\"\ntype = \"" +
         std::string(type) + "\"\n[device.options]\n" + options;
}

std::string plant_scenario(std::string_view type, const std::string& params) {
  return "[plant]\ntype = \"" + std::string(type) + "\"\n[plant.params]\n" + params;
}

/// The value the resolved scenario recorded, as the docs print defaults.
std::string as_doc(const nlohmann::json& v) {
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_array()) {
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i)
      s += (i ? ", " : "") + format_param_number(v[i].get<double>());
    return s + "]";
  }
  return format_param_number(v.get<double>());
}

nlohmann::json resolved(const Scenario& s) { return nlohmann::json::parse(resolved_json(s)); }

std::string error_of(const std::string& text) {
  try {
    World w(parse_scenario(text, "t.toml"));
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

/// A value just outside a row's range (or of the wrong kind for flags), in TOML.
std::string outside(const ParamDoc& d) {
  if (d.kind == "boolean") return "3";
  const double max = std::stod(d.range.substr(d.range.find("..") + 2));
  const std::string v = format_param_number(max * 2 + 1);
  const std::string scalar = d.kind == "integer" || d.kind == "3 integers"
                                 ? std::to_string(static_cast<long long>(max * 2 + 1))
                                 : (v.find_first_of(".e") == std::string::npos ? v + ".0" : v);
  return d.kind.starts_with("3 ") ? "[" + scalar + ", 0, 0]" : scalar;
}

/// The option rows a device reads on its own; the PCI-6221's per-counter rows (ctrN_) are read
/// only for a counter given an encoder, one of pulses_per_rev and pulses_per_m.
std::vector<ParamDoc> rows_read_by_default(const DeviceType& t, std::string& setup) {
  std::vector<ParamDoc> rows;
  for (ParamDoc d : t.options()) {
    if (d.key.starts_with("ctrN_")) {
      if (d.key == "ctrN_pulses_per_m") continue;
      d.key.replace(0, 5, "ctr0_");
      if (d.key == "ctr0_pulses_per_rev") {
        setup = "ctr0_pulses_per_rev = 1000\n";
        d.default_value = "1000";
      }
      if (d.key == "ctr0_index_every_pulses") d.default_value = "1000";  // one revolution
    }
    rows.push_back(d);
  }
  return rows;
}

TEST(TypeRecordsTest, EveryDeviceOptionIsReadWithTheDocumentedDefault) {
  for (const DeviceType* t : device_registry()) {
    SCOPED_TRACE(std::string(t->info.name));
    std::string setup;
    const auto rows = rows_read_by_default(*t, setup);
    const Scenario s = parse_scenario(device_scenario(t->info.name, setup), "t.toml");
    const World w(s);
    const nlohmann::json options = resolved(s)["device"][0]["options"];
    std::set<std::string> documented;
    for (const ParamDoc& d : rows) {
      documented.insert(d.key);
      ASSERT_TRUE(options.contains(d.key)) << d.key << " is documented but not read";
      if (d.default_value != "the run's") {
        EXPECT_EQ(as_doc(options[d.key]), d.default_value) << d.key;
      }
      EXPECT_FALSE(d.doc.empty()) << d.key;
    }
    for (const auto& [key, value] : options.items())
      EXPECT_TRUE(documented.contains(key)) << key << " is read but not documented";
  }
}

TEST(TypeRecordsTest, EveryDeviceOptionRefusesAValueOutsideItsRangeNamingTheKey) {
  for (const DeviceType* t : device_registry()) {
    std::string setup;
    for (const ParamDoc& d : rows_read_by_default(*t, setup)) {
      if (d.default_value == "the run's") continue;  // a seed takes any 64-bit value
      SCOPED_TRACE(std::string(t->info.name) + "." + d.key);
      std::string text = device_scenario(t->info.name, setup);
      if (d.key == "ctr0_pulses_per_rev") text = device_scenario(t->info.name, "");
      const std::string e = error_of(text + d.key + " = " + outside(d) + "\n");
      EXPECT_NE(e.find("'device[0].options." + d.key + "'"), std::string::npos) << e;
    }
  }
}

TEST(TypeRecordsTest, ACounterOptionWithoutItsEncoderSaysWhatIsMissing) {
  const std::string e = error_of(device_scenario("pci6221", "ctr1_index_every_pulses = 10\n"));
  EXPECT_NE(e.find("'device[0].options.ctr1_index_every_pulses'"), std::string::npos) << e;
  EXPECT_NE(e.find("give ctr1_pulses_per_rev or ctr1_pulses_per_m first"), std::string::npos) << e;
}

TEST(TypeRecordsTest, EveryDeviceTypeDocumentsItsPorts) {
  for (const DeviceType* t : device_registry()) {
    SCOPED_TRACE(std::string(t->info.name));
    const auto ports = t->ports();
    EXPECT_FALSE(ports.empty());
    for (const PortDoc& p : ports) {
      EXPECT_FALSE(p.unit.empty()) << p.name;
      EXPECT_FALSE(p.doc.empty()) << p.name;
    }
  }
}

TEST(TypeRecordsTest, EveryPlantParameterIsReadWithTheDocumentedDefault) {
  for (const PlantType* p : plant_registry()) {
    const PlantType& t = *p;
    if (t.name == "linear_state_space") continue;  // its matrices are required, no defaults
    SCOPED_TRACE(std::string(t.name));
    const Scenario s = parse_scenario(plant_scenario(t.name, ""), "t.toml");
    const World w(s);
    const nlohmann::json params = resolved(s)["plant"]["params"];
    std::set<std::string> documented;
    for (const ParamDoc& d : t.params()) {
      documented.insert(d.key);
      const auto dot = d.key.find('.');  // bench: motor.resistance_ohm
      const nlohmann::json& at = dot == std::string::npos ? params : params[d.key.substr(0, dot)];
      const std::string key = dot == std::string::npos ? d.key : d.key.substr(dot + 1);
      ASSERT_TRUE(at.contains(key)) << d.key << " is documented but not read";
      EXPECT_EQ(as_doc(at[key]), d.default_value) << d.key;
      EXPECT_FALSE(d.unit.empty()) << d.key;
      EXPECT_FALSE(d.doc.empty()) << d.key;
    }
    for (const auto& [key, value] : params.items()) {
      if (!value.is_object()) {
        EXPECT_TRUE(documented.contains(key)) << key << " is undocumented";
      }
    }
  }
}

TEST(TypeRecordsTest, EveryPlantParameterRefusesAValueOutsideItsRangeNamingTheKey) {
  for (const PlantType* p : plant_registry()) {
    const PlantType& t = *p;
    if (t.name == "linear_state_space") continue;
    for (const ParamDoc& d : t.params()) {
      SCOPED_TRACE(std::string(t.name) + "." + d.key);
      const auto dot = d.key.find('.');
      const std::string text = dot == std::string::npos
                                   ? plant_scenario(t.name, d.key + " = " + outside(d) + "\n")
                                   : plant_scenario(t.name, "") + "[plant.params." +
                                         d.key.substr(0, dot) + "]\n" + d.key.substr(dot + 1) +
                                         " = " + outside(d) + "\n";
      const std::string e = error_of(text);
      EXPECT_NE(e.find("'plant.params." + d.key + "'"), std::string::npos) << e;
    }
  }
}

TEST(TypeRecordsTest, APlantsOwnValidationUsesTheSameTable) {
  // The table that reads the scenario also validates a Params built in code.
  plants::MaglevParams p;
  p.coil_inductance_h = 2e3;  // beyond the table's 1e3 H
  try {
    plants::Maglev m(p);
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'coil_inductance_h' = 2000 is outside 1e-09..1000 H"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace hil::emulator
