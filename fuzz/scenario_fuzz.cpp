// SPDX-License-Identifier: MIT
// libFuzzer target: whatever text a user gives as a scenario file, the loader (TOML, extends
// merge rules, every key's checks) and the World built from it (as `hil check` does) accept it
// or reject it with a ScenarioError; nothing else escapes and nothing crashes. Files an
// `extends` names are read relative to the working directory (read-only).
#include <cstdint>
#include <string>

#include "emulator/scenario.hpp"
#include "emulator/world.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace hil;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const emulator::Scenario s = emulator::parse_scenario(text, "fuzz.toml");
    const emulator::World world(s);
    (void)emulator::resolved_toml(world.scenario());
  } catch (const emulator::ScenarioError&) {
    // a located error: what a user gets
  }
  return 0;
}
