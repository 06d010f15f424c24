// SPDX-License-Identifier: MIT
#include "emulator/world.hpp"

#include <algorithm>
#include <cmath>
#include <tuple>

#include <fmt/format.h>

#include "emulator/device_nodes.hpp"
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
    const std::uint64_t seed = scenario_.seed * 0x9E3779B97F4A7C15ull + nodes_.size() + 1;
    I2cBus* bus = d.on_i2c ? buses_.at(d.bus).get() : nullptr;
    nodes_.push_back(make_device(d, bus, *this, seed));
    if (Pci6221* board = nodes_.back()->daq_board()) boards_.push_back(board);
    node_names_.push_back(d.name);
  }

  auto find = [](std::span<const std::string_view> names, std::string_view n) -> std::optional<std::size_t> {
    const auto it = std::find(names.begin(), names.end(), n);
    if (it == names.end()) return std::nullopt;
    return static_cast<std::size_t>(it - names.begin());
  };
  auto list = [](std::span<const std::string_view> names) {
    std::string s;
    for (auto n : names) s += (s.empty() ? "" : ", ") + std::string(n);
    return s;
  };
  for (const WireSpec& w : scenario_.wires) {
    Wire wire;
    auto split = [&](const std::string& end) {
      const auto dot = end.find('.');
      if (dot == std::string::npos)
        throw ScenarioError(fmt::format("{}: wire end \"{}\" must be \"plant.SIGNAL\" or \"DEVICE.PORT\"", w.where, end));
      return std::pair{end.substr(0, dot), end.substr(dot + 1)};
    };
    const auto [from_obj, from_sig] = split(w.from);
    const auto [to_obj, to_sig] = split(w.to);
    // One end of a wire: the plant's outputs (sources) or inputs (sinks), or a device's
    // output or input ports. Returns {is_plant, node, port}.
    auto resolve = [&](const std::string& obj, const std::string& sig, bool source) {
      const char* dir = source ? "output" : "input";
      if (obj == "plant") {
        const auto names = source ? plant_->output_names() : plant_->input_names();
        const auto i = find(names, sig);
        if (!i) throw ScenarioError(fmt::format("{}: plant '{}' has no {} \"{}\" ({}s: {})", w.where,
                                                scenario_.plant_type, dir, sig, dir, list(names)));
        return std::tuple{true, std::size_t{0}, *i};
      }
      const auto n = std::find(node_names_.begin(), node_names_.end(), obj);
      if (n == node_names_.end()) throw ScenarioError(fmt::format("{}: no device named \"{}\"", w.where, obj));
      const auto node = static_cast<std::size_t>(n - node_names_.begin());
      const auto names = source ? nodes_[node]->output_ports() : nodes_[node]->input_ports();
      const auto i = find(names, sig);
      if (!i) throw ScenarioError(fmt::format("{}: device \"{}\" has no {} port \"{}\" ({}s: {})", w.where, obj,
                                              dir, sig, dir, list(names)));
      return std::tuple{false, node, *i};
    };
    std::tie(wire.from_plant, wire.from_node, wire.from_port) = resolve(from_obj, from_sig, true);
    std::tie(wire.to_plant, wire.to_node, wire.to_port) = resolve(to_obj, to_sig, false);
    if (wire.from_plant == wire.to_plant && wire.from_plant)
      throw ScenarioError(fmt::format("{}: a wire from the plant to the plant does nothing", w.where));
    wires_.push_back(wire);
  }
  scatter_outputs();
  for (auto& n : nodes_) n->advance(now_);
}

World::~World() = default;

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
  for (Pci6221* b : boards_)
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
    if (auto i = index_of(plant_->output_names())) return SignalRef{SignalRef::Kind::kPlantOutput, 0, *i};
    if (auto i = index_of(plant_->input_names())) return SignalRef{SignalRef::Kind::kPlantInput, 0, *i};
    if (auto i = index_of(plant_->state_names())) return SignalRef{SignalRef::Kind::kPlantState, 0, *i};
    return std::nullopt;
  }
  for (std::size_t n = 0; n < nodes_.size(); ++n) {
    if (node_names_[n] != obj) continue;
    if (auto i = index_of(nodes_[n]->output_ports())) return SignalRef{SignalRef::Kind::kDeviceOutput, n, *i};
  }
  return std::nullopt;
}

double World::read(const SignalRef& ref) const {
  switch (ref.kind) {
    case SignalRef::Kind::kPlantOutput: return y_[ref.index];
    case SignalRef::Kind::kPlantInput: return u_[ref.index];
    case SignalRef::Kind::kPlantState: return x_[ref.index];
    case SignalRef::Kind::kDeviceOutput: return nodes_[ref.node]->output(ref.index);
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
      out.push_back({node_names_[n] + "." + std::string(ports[i]), {SignalRef::Kind::kDeviceOutput, n, i}});
  }
  return out;
}

std::span<const std::string_view> World::plant_state_names() const { return plant_->state_names(); }

void World::emit(std::string_view source, std::string_view kind, std::string detail) {
  events_.push_back(Event{now_, std::string(source), std::string(kind), std::move(detail)});
  if (event_listener_) event_listener_(events_.back());
}

}  // namespace hil::emulator
