// SPDX-License-Identifier: MIT
// Resolving a parsed scenario without building a World: the plant from its parameters, each
// device's options into its config, each wire's ends, each assertion's signal and event kind.
#include "emulator/scenario_resolve.hpp"

#include <algorithm>
#include <optional>
#include <set>
#include <span>

#include <fmt/format.h>

#include "emulator/controller_model.hpp"
#include "emulator/device_node.hpp"
#include "emulator/faults.hpp"
#include "emulator/plant_model.hpp"

namespace hil::emulator {
namespace {

std::optional<std::size_t> index_in(std::span<const std::string_view> names, std::string_view n) {
  const auto it = std::find(names.begin(), names.end(), n);
  if (it == names.end()) return std::nullopt;
  return static_cast<std::size_t>(it - names.begin());
}

/// One end of a wire: the plant's outputs (a source) or inputs (a sink), or a device's output or
/// input ports.
WireSpec::End resolve_end(const Scenario& s, const WireSpec& w, bool source) {
  const std::string& end = source ? w.from : w.to;
  const std::string& at = source ? w.from_where : w.to_where;
  const char* key = source ? "from" : "to";
  const auto dot = end.find('.');
  if (dot == std::string::npos || dot == 0 || dot + 1 == end.size())
    throw ScenarioError(fmt::format(
        "{}: key '{}': wire end \"{}\" must be \"plant.SIGNAL\" or \"DEVICE.PORT\"", at, key, end));
  const std::string obj = end.substr(0, dot), sig = end.substr(dot + 1);
  const char* dir = source ? "output" : "input";
  auto choices = [&](std::span<const std::string_view> names) {
    std::vector<std::string> v(names.begin(), names.end());
    return fmt::format("\"{}\"{} ({}s: {})", sig, did_you_mean(sig, v), dir,
                       v.empty() ? "none" : name_list(v));
  };
  if (obj == "plant") {
    const auto names = source ? s.plant->output_names() : s.plant->input_names();
    const auto i = index_in(names, sig);
    if (!i)
      throw ScenarioError(fmt::format("{}: key '{}': plant '{}' has no {} {}", at, key,
                                      s.plant_type, dir, choices(names)));
    return {true, 0, *i};
  }
  const auto d = std::find_if(s.devices.begin(), s.devices.end(),
                              [&](const DeviceSpec& x) { return x.name == obj; });
  if (d == s.devices.end()) {
    std::vector<std::string> names, objects{"plant"};
    for (const DeviceSpec& x : s.devices) names.push_back(x.name);
    objects.insert(objects.end(), names.begin(), names.end());
    throw ScenarioError(fmt::format("{}: key '{}': no device named \"{}\"{} (devices: {})", at, key,
                                    obj, did_you_mean(obj, objects),
                                    names.empty() ? "none" : name_list(names)));
  }
  const auto& ports = source ? d->config->outputs : d->config->inputs;
  const auto i = index_in(ports, sig);
  if (!i)
    throw ScenarioError(fmt::format("{}: key '{}': device \"{}\" has no {} port {}", at, key, obj,
                                    dir, choices(ports)));
  return {false, static_cast<std::size_t>(d - s.devices.begin()), *i};
}

void check_assertions(const Scenario& s) {
  const std::vector<std::string> signals = signal_names(s);
  const std::vector<std::string> kinds = event_kinds(s);
  for (const AssertionSpec& a : s.assertions) {
    if (!a.signal.empty() && std::find(signals.begin(), signals.end(), a.signal) == signals.end()) {
      const auto dot = a.signal.find('.');
      const std::string obj = dot == std::string::npos ? a.signal : a.signal.substr(0, dot);
      std::vector<std::string> of_obj;  // the same object's signals first: the likely intent
      for (const auto& n : signals)
        if (n.starts_with(obj + ".")) of_obj.push_back(n);
      throw ScenarioError(fmt::format(
          "{}: key 'signal': no signal \"{}\" in this scenario{}; {}: {}", a.signal_where, a.signal,
          did_you_mean(a.signal, signals), of_obj.empty() ? "signals" : "signals of " + obj,
          name_list(of_obj.empty() ? signals : of_obj)));
    }
    if (a.no_event.empty() && a.from_s >= s.duration_s)
      throw ScenarioError(fmt::format(
          "{}: key 'from_s': the window of \"{}\" starts at {} s, at or after the end of the "
          "run (duration_s = {} s): it would never be evaluated",
          a.where, a.name, a.from_s, s.duration_s));
    if (!a.no_event.empty() && std::find(kinds.begin(), kinds.end(), a.no_event) == kinds.end())
      throw ScenarioError(fmt::format(
          "{}: key 'no_event': nothing in this scenario can emit a \"{}\" event{}, so the "
          "assertion could never fail; event kinds here: {}",
          a.event_where, a.no_event, did_you_mean(a.no_event, kinds),
          kinds.empty() ? "none" : name_list(kinds)));
  }
}

}  // namespace

void resolve_scenario(Scenario& s) {
  s.plant = make_plant(s.plant_type, s.plant_params);
  for (std::size_t i = 0; i < s.devices.size(); ++i) {
    DeviceSpec& d = s.devices[i];
    const DeviceType& type = device_type_of(d);
    // Each device's default seed is derived from the scenario's: same scenario, same noise (a
    // 64-bit pattern; the resolved scenario writes it as a signed integer, which reads back the
    // same).
    const std::uint64_t seed = s.seed * 0x9E3779B97F4A7C15ull + i + 1;
    try {
      d.config = std::make_shared<const DeviceConfig>(type.configure(d.options, seed));
    } catch (const ScenarioError&) {
      throw;
    } catch (const std::invalid_argument& e) {
      throw ScenarioError(fmt::format("{}: device \"{}\": {}", d.where, d.name, e.what()));
    }
  }
  for (WireSpec& w : s.wires) {
    w.source = resolve_end(s, w, true);
    w.sink = resolve_end(s, w, false);
    if (w.source.plant && w.sink.plant)
      throw ScenarioError(
          fmt::format("{}: a wire from the plant to the plant does nothing", w.where));
  }
  check_fault_targets(s);
  check_assertions(s);
  if (s.controller_model) check_controller_model(s);
}

std::vector<std::string> signal_names(const Scenario& s) {
  std::vector<std::string> out;
  auto add = [&](std::string name) {
    if (std::find(out.begin(), out.end(), name) == out.end()) out.push_back(std::move(name));
  };
  for (auto n : s.plant->output_names()) add("plant." + std::string(n));
  for (auto n : s.plant->input_names()) add("plant." + std::string(n));
  for (auto n : s.plant->state_names()) add("plant." + std::string(n));
  for (const DeviceSpec& d : s.devices)
    for (auto p : d.config->outputs) add(d.name + "." + std::string(p));
  return out;
}

std::vector<EventSource> event_sources(const Scenario& s) {
  std::vector<EventSource> out;
  const auto pk = s.plant->event_kinds();
  out.push_back({"plant", "plant " + s.plant_type, {pk.begin(), pk.end()}});
  for (const DeviceSpec& d : s.devices)
    out.push_back({d.name, fmt::format("device {} ({})", d.name, d.type), d.config->event_kinds});
  std::vector<std::uint8_t> buses;
  for (const BusSpec& b : s.buses) buses.push_back(b.number);
  std::sort(buses.begin(), buses.end());
  for (const std::uint8_t number : buses)
    out.push_back({fmt::format("i2c-{}", number),
                   fmt::format("I2C bus {}", number),
                   {kBusEventKinds.begin(), kBusEventKinds.end()}});
  out.push_back({"bridge",
                 "the bridge in the controller",
                 {kBridgeEventKinds.begin(), kBridgeEventKinds.end()}});
  out.push_back(
      {"engine", "the engine (hil serve)", {kEngineEventKinds.begin(), kEngineEventKinds.end()}});
  return out;
}

std::vector<std::string> event_kinds(const Scenario& s) {
  std::set<std::string> kinds;
  for (const EventSource& e : event_sources(s))
    for (auto k : e.kinds) kinds.emplace(k);
  return {kinds.begin(), kinds.end()};
}

}  // namespace hil::emulator
