// SPDX-License-Identifier: MIT
// `hil check`, `hil signals` and `hil types`: what a scenario resolves to, as text for people or
// JSON.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "emulator/world.hpp"

namespace hil::app {

/// The resolved rig: files, plant, buses, devices, wires, assertions and the run rules.
std::string describe_scenario(const emulator::World& world);

/// Every signal (name, unit, what it is) and every event kind (by source) the scenario can produce.
nlohmann::json signals_json(const emulator::World& world);
std::string signals_text(const emulator::World& world);

/// Every device and plant type (or only `only`) from the type records: options or parameters
/// with kind, default, range, unit and meaning; a device's ports. Throws std::invalid_argument
/// for an unknown `only`.
nlohmann::json types_json(const std::string& only = "");
std::string types_text(const nlohmann::json& types);
/// docs/types.md.
std::string types_markdown(const nlohmann::json& types);

}  // namespace hil::app
