// SPDX-License-Identifier: MIT
#include "emulator/world.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <set>
#include <tuple>

#include <fmt/format.h>

#include "emulator/devices/pci6221.hpp"

namespace hil::emulator {

World::World(const Scenario& scenario) : scenario_(scenario) {
  step_ = SimTime(static_cast<std::int64_t>(std::llround(scenario_.step_s * 1e9)));
  for (const BusSpec& b : scenario_.buses) buses_[b.number] = std::make_unique<I2cBus>(b.profile);

  plant_ = make_plant(scenario_.plant_type, scenario_.plant_params);
  x_ = plant_->initial_state();
  u_.assign(plant_->input_names().size(), 0.0);
  y_.assign(plant_->output_names().size(), 0.0);

  for (DeviceSpec d : scenario_.devices) {
    // Each device's default seed is derived from the scenario's: same scenario, same noise.
    // (a 64-bit pattern; the resolved scenario writes it as a signed integer, which reads back the
    // same)
    const std::uint64_t seed = scenario_.seed * 0x9E3779B97F4A7C15ull + nodes_.size() + 1;
    I2cBus* bus = d.on_i2c ? buses_.at(d.bus).get() : nullptr;
    DeviceContext context{d, bus, *this, seed, boards_};
    nodes_.push_back(make_device(context));
    node_names_.push_back(d.name);
  }

  auto find = [](std::span<const std::string_view> names,
                 std::string_view n) -> std::optional<std::size_t> {
    const auto it = std::find(names.begin(), names.end(), n);
    if (it == names.end()) return std::nullopt;
    return static_cast<std::size_t>(it - names.begin());
  };
  for (const WireSpec& w : scenario_.wires) {
    Wire wire;
    auto split = [&](const std::string& end, const std::string& at, const char* key) {
      const auto dot = end.find('.');
      if (dot == std::string::npos || dot == 0 || dot + 1 == end.size())
        throw ScenarioError(
            fmt::format("{}: key '{}': wire end \"{}\" must be \"plant.SIGNAL\" or \"DEVICE.PORT\"",
                        at, key, end));
      return std::pair{end.substr(0, dot), end.substr(dot + 1)};
    };
    // One end of a wire: the plant's outputs (sources) or inputs (sinks), or a device's
    // output or input ports. Returns {is_plant, node, port}.
    auto resolve_end = [&](const std::string& end, bool source) {
      const std::string& at = source ? w.from_where : w.to_where;
      const char* key = source ? "from" : "to";
      const auto parts = split(end, at, key);
      const std::string& obj = parts.first;
      const std::string& sig = parts.second;
      const char* dir = source ? "output" : "input";
      auto choices = [&](std::span<const std::string_view> names) {
        std::vector<std::string> v(names.begin(), names.end());
        return fmt::format("\"{}\"{} ({}s: {})", sig, did_you_mean(sig, v), dir,
                           v.empty() ? "none" : name_list(v));
      };
      if (obj == "plant") {
        const auto names = source ? plant_->output_names() : plant_->input_names();
        const auto i = find(names, sig);
        if (!i)
          throw ScenarioError(fmt::format("{}: key '{}': plant '{}' has no {} {}", at, key,
                                          scenario_.plant_type, dir, choices(names)));
        return std::tuple{true, std::size_t{0}, *i};
      }
      const auto n = std::find(node_names_.begin(), node_names_.end(), obj);
      if (n == node_names_.end()) {
        std::vector<std::string> objects{"plant"};
        objects.insert(objects.end(), node_names_.begin(), node_names_.end());
        throw ScenarioError(fmt::format("{}: key '{}': no device named \"{}\"{} (devices: {})", at,
                                        key, obj, did_you_mean(obj, objects),
                                        node_names_.empty() ? "none" : name_list(node_names_)));
      }
      const auto node = static_cast<std::size_t>(n - node_names_.begin());
      const auto names = source ? nodes_[node]->output_ports() : nodes_[node]->input_ports();
      const auto i = find(names, sig);
      if (!i)
        throw ScenarioError(fmt::format("{}: key '{}': device \"{}\" has no {} port {}", at, key,
                                        obj, dir, choices(names)));
      return std::tuple{false, node, *i};
    };
    std::tie(wire.from_plant, wire.from_node, wire.from_port) = resolve_end(w.from, true);
    std::tie(wire.to_plant, wire.to_node, wire.to_port) = resolve_end(w.to, false);
    if (wire.from_plant == wire.to_plant && wire.from_plant)
      throw ScenarioError(
          fmt::format("{}: a wire from the plant to the plant does nothing", w.where));
    wires_.push_back(wire);
  }
  check_assertions();
  scatter_outputs();
  for (auto& n : nodes_) n->advance(now_);
}

World::~World() = default;

void World::check_assertions() const {
  const std::vector<std::string> signals = signal_names();
  const std::vector<std::string> kinds = event_kinds();
  for (const AssertionSpec& a : scenario_.assertions) {
    if (!a.signal.empty() && !resolve(a.signal)) {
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
    if (a.no_event.empty() && a.from_s >= scenario_.duration_s)
      throw ScenarioError(fmt::format(
          "{}: key 'from_s': the window of \"{}\" starts at {} s, at or after the end of the "
          "run (duration_s = {} s): it would never be evaluated",
          a.where, a.name, a.from_s, scenario_.duration_s));
    if (!a.no_event.empty() && std::find(kinds.begin(), kinds.end(), a.no_event) == kinds.end())
      throw ScenarioError(fmt::format(
          "{}: key 'no_event': nothing in this scenario can emit a \"{}\" event{}, so the "
          "assertion could never fail; event kinds here: {}",
          a.event_where, a.no_event, did_you_mean(a.no_event, kinds),
          kinds.empty() ? "none" : name_list(kinds)));
  }
}

std::vector<std::string> World::signal_names() const {
  std::vector<std::string> out;
  auto add = [&](std::string name) {
    if (std::find(out.begin(), out.end(), name) == out.end()) out.push_back(std::move(name));
  };
  for (auto n : plant_->output_names()) add("plant." + std::string(n));
  for (auto n : plant_->input_names()) add("plant." + std::string(n));
  for (auto n : plant_->state_names()) add("plant." + std::string(n));
  for (std::size_t i = 0; i < nodes_.size(); ++i)
    for (auto p : nodes_[i]->output_ports()) add(node_names_[i] + "." + std::string(p));
  return out;
}

std::vector<World::EventSource> World::event_sources() const {
  std::vector<EventSource> out;
  const auto pk = plant_->event_kinds();
  out.push_back({"plant", "plant " + scenario_.plant_type, {pk.begin(), pk.end()}});
  for (std::size_t i = 0; i < nodes_.size(); ++i)
    out.push_back({node_names_[i],
                   fmt::format("device {} ({})", node_names_[i], scenario_.devices[i].type),
                   nodes_[i]->event_kinds()});
  for (const auto& [number, bus] : buses_)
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

std::vector<std::string> World::event_kinds() const {
  std::set<std::string> kinds;
  for (const EventSource& e : event_sources())
    for (auto k : e.kinds) kinds.emplace(k);
  return {kinds.begin(), kinds.end()};
}

std::string unit_of(std::string_view signal) {
  // Longest suffix first ("_mps2" before "_s"); the project's unit-suffix convention
  // (docs/style.md).
  static constexpr std::pair<std::string_view, std::string_view> kSuffixes[] = {
      {"_mps2", "m/s^2"}, {"_radps", "rad/s"}, {"_dps", "deg/s"}, {"_mps", "m/s"}, {"_deg", "deg"},
      {"_rad", "rad"},    {"_ut", "uT"},       {"_m", "m"},       {"_v", "V"},     {"_a", "A"},
      {"_c", "degC"},     {"_s", "s"},         {"_n", "N"},       {"_hz", "Hz"}};
  const auto dot = signal.rfind('.');
  const std::string_view name = dot == std::string_view::npos ? signal : signal.substr(dot + 1);
  for (const auto& [suffix, unit] : kSuffixes)
    if (name.size() > suffix.size() && name.ends_with(suffix)) return std::string(unit);
  // Names that are a unit or a channel of volts.
  if (name == "v" || name == "volts" || name.starts_with("ao") || name.starts_with("port0_line"))
    return "V";
  if (name == "fallen") return "flag";
  return "";
}

void World::scatter_outputs() {
  plant_->measure(x_, u_, y_);
  for (const Wire& w : wires_) {
    if (w.to_plant) continue;
    const double v = w.from_plant ? y_[w.from_port] : nodes_[w.from_node]->output(w.from_port);
    nodes_[w.to_node]->set_input(w.to_port, v);
  }
  for (auto& n : nodes_) n->commit_inputs();
}

void World::step_plant(double h) {
  for (const Wire& w : wires_) {
    if (!w.to_plant) continue;
    u_[w.to_port] = w.from_plant ? y_[w.from_port] : nodes_[w.from_node]->output(w.from_port);
  }
  plant_->step(x_, u_, h);
  for (auto& e : plant_->constrain(x_)) {
    now_ = plant_time_ + step_;  // stamp with the end of the step that hit the constraint
    emit("plant", e.kind, std::move(e.detail));
  }
}

void World::advance_to(SimTime t) {
  if (t <= now_) return;
  const double h = scenario_.step_s;
  while (plant_time_ + step_ <= t) {
    step_plant(h);
    plant_time_ += step_;
    now_ = plant_time_;
    scatter_outputs();
    for (auto& n : nodes_) n->advance(now_);
    if (step_listener_) step_listener_(now_);
  }
  now_ = t;
  for (auto& n : nodes_) n->advance(now_);
}

TransferResult World::transfer(std::uint8_t bus, std::span<protocol::I2cMessage> messages) {
  return buses_.at(bus)->transfer(messages);
}

Pci6221* World::daq_board(std::string_view name) const {
  for (Pci6221* b : boards_.all())
    if (b->name() == name) return b;
  return nullptr;
}

std::vector<protocol::wire::BusInfo> World::bus_info() const {
  std::vector<protocol::wire::BusInfo> out;
  for (const BusSpec& b : scenario_.buses) out.push_back({b.number, b.profile, b.name});
  return out;
}

double World::signal(const std::string& name) const {
  const auto ref = resolve(name);
  if (!ref) throw std::invalid_argument(fmt::format("no signal named \"{}\"", name));
  return read(*ref);
}

std::optional<World::SignalRef> World::resolve(const std::string& name) const {
  const auto dot = name.find('.');
  if (dot == std::string::npos) return std::nullopt;
  const std::string obj = name.substr(0, dot), sig = name.substr(dot + 1);
  auto index_of = [&](std::span<const std::string_view> names) -> std::optional<std::size_t> {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == sig) return i;
    return std::nullopt;
  };
  if (obj == "plant") {
    if (auto i = index_of(plant_->output_names()))
      return SignalRef{SignalRef::Kind::kPlantOutput, 0, *i};
    if (auto i = index_of(plant_->input_names()))
      return SignalRef{SignalRef::Kind::kPlantInput, 0, *i};
    if (auto i = index_of(plant_->state_names()))
      return SignalRef{SignalRef::Kind::kPlantState, 0, *i};
    return std::nullopt;
  }
  for (std::size_t n = 0; n < nodes_.size(); ++n) {
    if (node_names_[n] != obj) continue;
    if (auto i = index_of(nodes_[n]->output_ports()))
      return SignalRef{SignalRef::Kind::kDeviceOutput, n, *i};
  }
  return std::nullopt;
}

double World::read(const SignalRef& ref) const {
  switch (ref.kind) {
    case SignalRef::Kind::kPlantOutput:
      return y_[ref.index];
    case SignalRef::Kind::kPlantInput:
      return u_[ref.index];
    case SignalRef::Kind::kPlantState:
      return x_[ref.index];
    case SignalRef::Kind::kDeviceOutput:
      return nodes_[ref.node]->output(ref.index);
  }
  return 0.0;
}

std::vector<std::pair<std::string, World::SignalRef>> World::all_signals() const {
  std::vector<std::pair<std::string, SignalRef>> out;
  const auto states = plant_->state_names();
  for (std::size_t i = 0; i < states.size(); ++i)
    out.push_back({"x." + std::string(states[i]), {SignalRef::Kind::kPlantState, 0, i}});
  const auto inputs = plant_->input_names();
  for (std::size_t i = 0; i < inputs.size(); ++i)
    out.push_back({"u." + std::string(inputs[i]), {SignalRef::Kind::kPlantInput, 0, i}});
  const auto outputs = plant_->output_names();
  for (std::size_t i = 0; i < outputs.size(); ++i)
    out.push_back({"y." + std::string(outputs[i]), {SignalRef::Kind::kPlantOutput, 0, i}});
  for (std::size_t n = 0; n < nodes_.size(); ++n) {
    const auto ports = nodes_[n]->output_ports();
    for (std::size_t i = 0; i < ports.size(); ++i)
      out.push_back(
          {node_names_[n] + "." + std::string(ports[i]), {SignalRef::Kind::kDeviceOutput, n, i}});
  }
  return out;
}

std::span<const std::string_view> World::plant_state_names() const { return plant_->state_names(); }

void World::emit(std::string_view source, std::string_view kind, std::string detail) {
#ifndef NDEBUG
  // Every kind must be declared by its source, or an assertion on it could not be checked at load.
  bool declared = false;
  const std::string_view owner = source.substr(0, source.find('.'));
  for (const EventSource& e : event_sources())
    if (e.source == owner)
      declared = std::find(e.kinds.begin(), e.kinds.end(), kind) != e.kinds.end();
  assert(declared && "an event kind its source does not declare");
#endif
  events_.push_back(Event{now_, std::string(source), std::string(kind), std::move(detail)});
  if (event_listener_) event_listener_(events_.back());
}

}  // namespace hil::emulator
