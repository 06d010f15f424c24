// SPDX-License-Identifier: MIT
// `hil check` and `hil signals`: what a scenario resolves to, as text for people or JSON.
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

}  // namespace hil::app
