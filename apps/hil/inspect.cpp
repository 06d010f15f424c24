// SPDX-License-Identifier: MIT
#include "apps/hil/inspect.hpp"

#include <fmt/format.h>

#include "emulator/controller_model.hpp"

namespace hil::app {

namespace {

std::string ends_text(const emulator::Scenario& s) {
  if (s.ends == emulator::RunEnds::kByItself)
    return fmt::format("the controller must exit by itself within {} s with status {}",
                       s.duration_s, s.expect_exit);
  return fmt::format(
      "the controller runs for {} s, is then stopped (SIGINT) and must exit with status {} or by "
      "that signal",
      s.duration_s, s.expect_exit);
}

std::string assertion_text(const emulator::AssertionSpec& a) {
  if (!a.no_event.empty()) return fmt::format("no \"{}\" event", a.no_event);
  std::string window = fmt::format("{} <= t", a.from_s);
  if (a.to_s < 1e300) window += fmt::format(" <= {}", a.to_s);
  if (a.step_to)
    return fmt::format("{} steps {} -> {} at {} s: overshoot <= {} %, within {} % from {} s after",
                       a.signal, *a.step_from, *a.step_to, a.from_s, a.max_overshoot * 100.0,
                       a.settle_band * 100.0,
                       a.max_settle_s < 1e300 ? fmt::format("{}", a.max_settle_s)
                                              : std::string("the end of the window"));
  const std::string v = a.abs ? "|" + a.signal + "|" : a.signal;
  if (a.min && a.max) return fmt::format("{} <= {} <= {} for {}", *a.min, v, *a.max, window);
  if (a.max) return fmt::format("{} <= {} for {}", v, *a.max, window);
  return fmt::format("{} >= {} for {}", v, *a.min, window);
}

/// "plant output", "plant input", "plant state", "device output".
std::string kind_text(emulator::World::SignalRef::Kind k) {
  using K = emulator::World::SignalRef::Kind;
  switch (k) {
    case K::kPlantOutput:
      return "plant output";
    case K::kPlantInput:
      return "plant input";
    case K::kPlantState:
      return "plant state";
    case K::kDeviceOutput:
      return "device output";
  }
  return "";
}

}  // namespace

std::string describe_scenario(const emulator::World& world) {
  const emulator::Scenario& s = world.scenario();
  std::string out = fmt::format("{}: ok — {}\n", s.path.string(), s.name);
  for (std::size_t i = 1; i < s.files.size(); ++i)
    out += fmt::format("  extends {}\n", s.files[i].string());
  out += fmt::format("  plant: {} ({})\n", s.plant_type, s.plant_where);
  out += fmt::format("  time: {}, step {} ms, bus timing {}\n", s.time_mode, s.step_s * 1e3,
                     s.bus_timing ? "on" : "off");
  out += fmt::format("  run: {}; seed {}\n", ends_text(s), s.seed);
  if (!s.command.empty()) {
    std::string cmd;
    for (const auto& a : s.command) cmd += (cmd.empty() ? "" : " ") + a;
    out += fmt::format("  command: {}\n", cmd);
  }
  out += fmt::format("  buses ({}):\n", s.buses.size());
  for (const auto& b : s.buses)
    out += fmt::format("    i2c-{}  {} at {} Hz\n", b.number,
                       b.profile.kind == protocol::AdapterKind::kBcm2835 ? "bcm2835" : "generic",
                       b.profile.clock_hz);
  out += fmt::format("  devices ({}):\n", s.devices.size());
  for (const auto& d : s.devices) {
    const std::string at =
        d.on_i2c ? fmt::format("bus {} address 0x{:02x}", d.bus, d.address) : "no bus";
    out += fmt::format("    {:<14} {:<20} {:<24} {}\n", d.name, d.type, at, d.where);
  }
  out += fmt::format("  wires ({}):\n", s.wires.size());
  for (const auto& w : s.wires) out += fmt::format("    {} -> {}   {}\n", w.from, w.to, w.where);
  out += fmt::format("  assertions ({}):\n", s.assertions.size());
  for (const auto& a : s.assertions)
    out += fmt::format("    \"{}\": {}   {}\n", a.name, assertion_text(a), a.where);
  if (!s.faults.empty()) {
    out += fmt::format("  faults ({}, seed {}):\n", s.faults.size(), s.fault_seed);
    for (const auto& f : s.faults) {
      std::string window = f.for_s < 1e299 ? fmt::format("[{}, {}) s", f.from_s, f.from_s + f.for_s)
                                           : fmt::format("from {} s", f.from_s);
      if (!f.after_event.empty()) window += fmt::format(" after the first \"{}\"", f.after_event);
      const std::string pick =
          f.at_transfer != 0 ? fmt::format(", transfer {}", f.at_transfer)
          : f.every_n != 0   ? fmt::format(", every {}", f.every_n)
          : f.probability    ? fmt::format(", p = {}", *f.probability)
          : f.burst
              ? fmt::format(", bursts (enter {}, leave {}, in {}, outside {})", f.burst->enter,
                            f.burst->leave, f.burst->in_burst, f.burst->outside)
              : "";
      out += fmt::format("    \"{}\": {} on {}, {}{}{}   {}\n", f.name, f.kind_name, f.target,
                         window, pick, f.optional ? ", optional" : "", f.where);
    }
  }
  if (s.controller_model)
    out += fmt::format(
        "  controller model (for hil margin delay's prediction; runs ignore it):\n"
        "    {}   {}\n",
        emulator::describe_controller_model(*s.controller_model), s.controller_model->where);
  return out;
}

nlohmann::json signals_json(const emulator::World& world) {
  nlohmann::json signals = nlohmann::json::array();
  for (const std::string& name : world.signal_names()) {
    const auto ref = world.resolve(name);
    signals.push_back(
        {{"name", name}, {"unit", emulator::unit_of(name)}, {"kind", kind_text(ref->kind)}});
  }
  nlohmann::json events = nlohmann::json::array();
  for (const auto& e : world.event_sources()) {
    std::vector<std::string> kinds(e.kinds.begin(), e.kinds.end());
    events.push_back({{"source", e.source}, {"what", e.what}, {"kinds", kinds}});
  }
  return {{"scenario", world.scenario().name}, {"signals", signals}, {"events", events}};
}

std::string signals_text(const emulator::World& world) {
  const nlohmann::json j = signals_json(world);
  std::string out = fmt::format(
      "{}: {} signals (assertions name them; trace.csv has them as x./u./y./DEVICE. columns)\n",
      j["scenario"].get<std::string>(), j["signals"].size());
  for (const auto& s : j["signals"])
    out += fmt::format("  {:<32} {:<7} {}\n", s["name"].get<std::string>(),
                       s["unit"].get<std::string>().empty() ? "-" : s["unit"].get<std::string>(),
                       s["kind"].get<std::string>());
  out += "event kinds (no_event = \"KIND\"):\n";
  for (const auto& e : j["events"]) {
    std::string kinds;
    for (const auto& k : e["kinds"]) kinds += (kinds.empty() ? "" : ", ") + k.get<std::string>();
    out += fmt::format("  {:<14} {:<28} {}\n", e["source"].get<std::string>(),
                       e["what"].get<std::string>(), kinds.empty() ? "(none)" : kinds);
  }
  return out;
}

}  // namespace hil::app

namespace hil::app {

namespace {

nlohmann::json param_rows(const std::vector<emulator::ParamDoc>& docs) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& d : docs)
    rows.push_back({{"key", d.key},
                    {"kind", d.kind},
                    {"default", d.default_value},
                    {"range", d.range},
                    {"unit", d.unit},
                    {"doc", d.doc}});
  return rows;
}

std::string cell(const nlohmann::json& v) {
  std::string s = v.get<std::string>();
  for (std::size_t i = 0; (i = s.find('|', i)) != std::string::npos; i += 2) s.replace(i, 1, "\\|");
  return s;
}

}  // namespace

nlohmann::json types_json(const std::string& only) {
  nlohmann::json devices = nlohmann::json::array(), plants = nlohmann::json::array();
  std::vector<std::string> names;
  for (const emulator::DeviceType* t : emulator::device_registry()) {
    names.emplace_back(t->info.name);
    if (!only.empty() && only != t->info.name) continue;
    nlohmann::json ports = nlohmann::json::array();
    for (const emulator::PortDoc& p : t->ports())
      ports.push_back({{"name", p.name},
                       {"direction", p.input ? "input" : "output"},
                       {"unit", p.unit},
                       {"doc", p.doc}});
    nlohmann::json d{{"type", t->info.name},
                     {"summary", t->summary},
                     {"bus", t->info.on_i2c ? "i2c" : "none"},
                     {"options", param_rows(t->options())},
                     {"ports", ports}};
    if (t->info.on_i2c) {
      d["default_address"] = fmt::format("0x{:02X}", t->info.default_address);
      d["addresses"] = t->info.address_rule;
    }
    devices.push_back(d);
  }
  for (const emulator::PlantType* t : emulator::plant_registry()) {
    names.emplace_back(t->name);
    if (!only.empty() && only != t->name) continue;
    plants.push_back(
        {{"type", t->name}, {"summary", t->summary}, {"params", param_rows(t->params())}});
  }
  if (devices.empty() && plants.empty())
    throw std::invalid_argument(fmt::format("no device or plant type \"{}\"{}; the types are {}",
                                            only, emulator::did_you_mean(only, names),
                                            emulator::name_list(names)));
  return {{"devices", devices}, {"plants", plants}};
}

std::string types_text(const nlohmann::json& j) {
  std::string out;
  auto rows = [&](const nlohmann::json& params) {
    for (const auto& p : params) {
      std::string unit = p["unit"].get<std::string>();
      out += fmt::format("    {:<34} {} (default {}{}{}{}) {}\n", p["key"].get<std::string>(),
                         p["kind"].get<std::string>(), p["default"].get<std::string>(),
                         p["range"].get<std::string>().empty() ? "" : ", ",
                         p["range"].get<std::string>(), unit.empty() ? "" : " " + unit,
                         p["doc"].get<std::string>());
    }
  };
  for (const auto& d : j["devices"]) {
    out += fmt::format("device {}: {}\n", d["type"].get<std::string>(),
                       d["summary"].get<std::string>());
    if (d.contains("addresses"))
      out += fmt::format("  I2C, default address {}, {}\n", d["default_address"].get<std::string>(),
                         d["addresses"].get<std::string>());
    out += "  options ([device.options]):\n";
    if (d["options"].empty()) out += "    (none)\n";
    rows(d["options"]);
    out += "  ports:\n";
    for (const auto& p : d["ports"])
      out += fmt::format("    {:<6} {:<28} {:<9} {}\n", p["direction"].get<std::string>(),
                         p["name"].get<std::string>(), p["unit"].get<std::string>(),
                         p["doc"].get<std::string>());
  }
  for (const auto& p : j["plants"]) {
    out += fmt::format("plant {}: {}\n  parameters ([plant.params]):\n",
                       p["type"].get<std::string>(), p["summary"].get<std::string>());
    rows(p["params"]);
  }
  return out;
}

std::string types_markdown(const nlohmann::json& j) {
  std::string out =
      "# Device and plant types\n\n"
      "Generated by `hil types --markdown` from the records the factories, the scenario loader "
      "and `hil check` read (`emulator/devices/*_node.cpp`, `emulator/plant_models.cpp`, the "
      "parameter tables in `plants/*.hpp`); `tests/integration/test_docs.py` fails when this file "
      "and the code disagree. What each model does and where its facts come from: "
      "[`models.md`](models.md).\n";
  auto table = [&](const nlohmann::json& params) {
    out += "| key | kind | default | range | unit | meaning |\n|---|---|---|---|---|---|\n";
    for (const auto& p : params)
      out += fmt::format("| `{}` | {} | {} | {} | {} | {} |\n", cell(p["key"]), cell(p["kind"]),
                         cell(p["default"]), cell(p["range"]), cell(p["unit"]), cell(p["doc"]));
  };
  for (const auto& d : j["devices"]) {
    out += fmt::format("\n## Device `{}`\n\n{}", d["type"].get<std::string>(),
                       d["summary"].get<std::string>());
    if (d.contains("addresses"))
      out += fmt::format("; I2C, default address {}, {}", d["default_address"].get<std::string>(),
                         d["addresses"].get<std::string>());
    out += ".\n\nOptions (`[device.options]`):\n\n";
    if (d["options"].empty())
      out += "(none)\n";
    else
      table(d["options"]);
    out += "\nPorts:\n\n| port | direction | unit | meaning |\n|---|---|---|---|\n";
    for (const auto& p : d["ports"])
      out += fmt::format("| `{}` | {} | {} | {} |\n", cell(p["name"]), cell(p["direction"]),
                         cell(p["unit"]), cell(p["doc"]));
  }
  for (const auto& p : j["plants"]) {
    out += fmt::format("\n## Plant `{}`\n\n{}.\n\nParameters (`[plant.params]`):\n\n",
                       p["type"].get<std::string>(), p["summary"].get<std::string>());
    table(p["params"]);
  }
  return out;
}

}  // namespace hil::app
