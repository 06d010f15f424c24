// SPDX-License-Identifier: MIT
// libFuzzer target: whatever text a user gives as a campaign plan, the plan reader accepts it or
// rejects it with a ScenarioError; an accepted plan's first, middle and last runs expand, and
// their --sets (any keys and values the plan holds) applied to the shipped robot scenario are
// accepted or rejected with a ScenarioError. Nothing else escapes and nothing crashes.
#include <cstdint>
#include <fstream>
#include <iterator>
#include <string>

#include "apps/hil/campaign_plan.hpp"
#include "emulator/scenario.hpp"

namespace {
const std::string& robot() {
  static const std::string text = [] {
    std::ifstream in(HIL_SOURCE_DIR "/scenarios/balance_robot.toml");
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }();
  return text;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace hil;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const app::Plan plan = app::parse_plan(text, "fuzz/plan.toml", false);
    const std::size_t n = plan.size();
    if (n == 0) __builtin_trap();  // a plan has at least one run
    for (const std::size_t i : {std::size_t{0}, n / 2, n - 1}) {
      const app::PlannedRun r = app::plan_run(plan, i);
      if (r.index != i || r.case_index >= plan.cases.size()) __builtin_trap();
      try {
        (void)emulator::parse_scenario(robot(), "balance_robot.toml", r.sets);
      } catch (const emulator::ScenarioError&) {
      }
    }
  } catch (const emulator::ScenarioError&) {
    // a located error: what a user gets
  }
  return 0;
}
