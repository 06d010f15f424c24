// SPDX-License-Identifier: MIT
// The fault log (faults.jsonl): one line per applied effect, and reading a log back for
// `hil run --replay-faults` (docs/faults.md "Replay"), checked against the scenario before the run.
#include <string.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <string_view>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "emulator/faults.hpp"
#include "emulator/scenario.hpp"

namespace hil::emulator {

std::string fault_record_line(const FaultRecord& r) {
  nlohmann::json j{{"t", static_cast<double>(r.time.count()) / 1e9},
                   {"seq", r.seq},
                   {"fault", r.fault->name},
                   {"target", r.fault->target},
                   {"kind", r.fault->kind_name},
                   {"effect", r.effect}};
  if (r.value) j["value"] = *r.value;
  if (!r.bits.empty()) j["bits"] = r.bits;
  return j.dump();
}

FaultReplay read_fault_replay(const std::filesystem::path& path, const Scenario& scenario) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(fmt::format("{}: cannot read: {}", path.string(), strerror(errno)));
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw ScenarioError(fmt::format("{}: read error", path.string()));
  return parse_fault_replay(text, path.string(), scenario);
}

FaultReplay parse_fault_replay(std::string_view all, const std::string& file,
                               const Scenario& scenario) {
  if (scenario.faults.empty())
    throw ScenarioError(
        fmt::format("{}: a log of faults to replay, but scenario \"{}\" declares "
                    "no [[fault]]",
                    file, scenario.name));
  FaultReplay r;
  r.file = file;
  r.per_fault.resize(scenario.faults.size());
  std::size_t line = 0;
  for (std::size_t at = 0; at < all.size();) {
    const std::size_t nl = std::min(all.find('\n', at), all.size());
    const std::string_view text = all.substr(at, nl - at);
    at = nl + 1;
    ++line;
    if (text.find_first_not_of(" \t\r") == std::string_view::npos) continue;
    auto fail = [&](const std::string& why) {
      throw ScenarioError(fmt::format("{}:{}: {}", r.file, line, why));
    };
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
      fail(fmt::format("not a JSON line of faults.jsonl: {}", e.what()));
    }
    if (!j.is_object()) fail("expected a JSON object (a line of a run's faults.jsonl)");
    auto field = [&](const char* key, auto check, const char* what) -> const nlohmann::json& {
      if (!j.contains(key) || !check(j[key])) fail(fmt::format("key '{}': expected {}", key, what));
      return j[key];
    };
    const auto is_string = [](const nlohmann::json& v) { return v.is_string(); };
    const std::string name = field("fault", is_string, "the fault's name");
    const auto it = std::find_if(scenario.faults.begin(), scenario.faults.end(),
                                 [&](const FaultSpec& f) { return f.name == name; });
    if (it == scenario.faults.end()) {
      std::vector<std::string> names;
      for (const FaultSpec& f : scenario.faults) names.push_back(f.name);
      fail(fmt::format("key 'fault': the scenario declares no fault \"{}\"{}; its faults: {}", name,
                       did_you_mean(name, names), names.empty() ? "none" : name_list(names)));
    }
    for (const auto& [key, declared] :
         {std::pair<const char*, const std::string*>{"target", &it->target},
          {"kind", &it->kind_name}})
      if (j.contains(key) && (!j[key].is_string() || j[key] != *declared))
        fail(fmt::format(
            "key '{}': fault \"{}\" has {} \"{}\" in the log but \"{}\" in the "
            "scenario ({}): the log is of another scenario",
            key, name, key, j[key].is_string() ? j[key].get<std::string>() : j[key].dump(),
            *declared, it->where));
    ReplayEntry e;
    e.line = line;
    e.t = field(
              "t", [](const nlohmann::json& v) { return v.is_number() && v.get<double>() >= 0; },
              "the engine time in s")
              .get<double>();
    e.seq = field(
                "seq", [](const nlohmann::json& v) { return v.is_number_unsigned(); },
                "a transfer or plant step number")
                .get<std::uint64_t>();
    e.effect = field("effect", is_string, "the effect's text").get<std::string>();
    if (j.contains("value")) {
      if (!j["value"].is_number() || !std::isfinite(j["value"].get<double>()))
        fail("key 'value': expected a finite number");
      e.value = j["value"].get<double>();
    }
    // A delay the scenario could not have drawn (a delay is 0..60000 ms) is not replayed.
    // A varying transport delay's line holds only what its law reaches back to: a longer one
    // could not be delivered as logged.
    if (it->kind == FaultKind::kTransportDelay && e.effect == "delay" && e.value &&
        *e.value > longest_delay_ms(*it) + 1e-9)
      fail(
          fmt::format("key 'value': a delay of {} ms is longer than fault \"{}\"'s law gives "
                      "(at most {} ms)",
                      *e.value, it->name, longest_delay_ms(*it)));
    if ((draws_delay(it->kind) ||
         (it->kind == FaultKind::kTransportDelay && e.effect == "delay")) &&
        (!e.value || *e.value < 0.0 || *e.value > 60'000.0))
      fail("key 'value': a delay's value is its length, 0..60000 ms");
    if (j.contains("bits")) {
      if (!j["bits"].is_array()) fail("key 'bits': expected an array of bit numbers");
      for (const auto& b : j["bits"]) {
        if (!b.is_number_unsigned() || b.get<std::uint64_t>() > UINT32_MAX)
          fail("key 'bits': expected an array of bit numbers");
        e.bits.push_back(b.get<std::uint32_t>());
      }
    }
    r.per_fault[static_cast<std::size_t>(it - scenario.faults.begin())].push_back(std::move(e));
    ++r.lines;
  }
  return r;
}

}  // namespace hil::emulator
