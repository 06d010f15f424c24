// SPDX-License-Identifier: MIT
#include "emulator/world.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "emulator/devices/pci6221.hpp"

namespace hil::emulator {

World::World(const Scenario& scenario, std::optional<FaultReplay> replay)
    : scenario_(scenario), plant_(scenario.plant) {
  if (!plant_)
    throw std::logic_error("World: the scenario is not resolved (load_scenario resolves it)");
  step_ = SimTime(static_cast<std::int64_t>(std::llround(scenario_.step_s * 1e9)));
  for (const BusSpec& b : scenario_.buses) buses_[b.number] = std::make_unique<I2cBus>(b.profile);

  x_ = plant_->initial_state();
  u_.assign(plant_->input_names().size(), 0.0);
  y_.assign(plant_->output_names().size(), 0.0);

  for (const DeviceSpec& d : scenario_.devices) {
    I2cBus* bus = d.on_i2c ? buses_.at(d.bus).get() : nullptr;
    DeviceContext context{d, bus, *this, boards_};
    nodes_.push_back(device_type_of(d).make(*d.config, context));
    // The wires were resolved against the config's port lists: the node must have the same.
    const auto& n = *nodes_.back();
    if (!std::ranges::equal(n.input_ports(), d.config->inputs) ||
        !std::ranges::equal(n.output_ports(), d.config->outputs))
      throw std::logic_error(
          fmt::format("device \"{}\" ({}): its ports differ from its config's", d.name, d.type));
    node_names_.push_back(d.name);
  }
  if (!scenario_.faults.empty())
    faults_ = std::make_unique<FaultInjector>(scenario_, std::move(replay));
  if (faults_) {
    // Device faults: the device asks at each of its samples (checked at resolve: it has a clock).
    for (std::size_t g = 0; g < faults_->fault_devices().size(); ++g) {
      const std::string& name = faults_->fault_devices()[g];
      if (const auto counter = parse_daq_target(name)) {
        // A counter's input: asked at each edge that would change it (its n-th such edge).
        daq_board(counter->board)
            ->set_counter_gate(counter->index, [this, g, n = std::uint64_t{0}]() mutable {
              return faults_->sample_copies(g, now_, n++);
            });
        continue;
      }
      if (Pci6221* board = daq_board(name)) {
        // A board's own sample clock: each edge of a buffered acquisition asks how far it moves.
        board->set_clock_jitter([this, g](std::uint64_t n, SimTime nominal, SimTime most) {
          return faults_->edge_jitter(g, nominal, n, most);
        });
        continue;
      }
      const auto at = std::find(node_names_.begin(), node_names_.end(), name);
      nodes_[static_cast<std::size_t>(at - node_names_.begin())]->set_sample_gate(
          [this, g](SimTime t, std::uint64_t n) { return faults_->sample_copies(g, t, n) != 0; });
    }
    // AI pins and AO outputs: their faults act where the board converts, at the World's time.
    for (const auto& [target, chain] : faults_->daq_chains()) {
      Pci6221* board = daq_board(target.board);
      if (target.type == DaqTarget::Type::kAi)
        board->set_ai_fault(target.index, [this, chain = chain](double v, SimTime at) {
          return faults_->touches(chain, at) ? faults_->signal(chain, at, v) : v;
        });
      else
        board->set_ao_fault(target.index, [this, chain = chain](double v) {
          return faults_->touches(chain, now_) ? faults_->signal(chain, now_, v) : v;
        });
    }
  }
  for (std::size_t i = 0; i < scenario_.wires.size(); ++i) {
    const WireSpec& w = scenario_.wires[i];
    wires_.push_back(Wire{w.source, w.sink, faults_ ? faults_->chain_of_wire(i) : -1});
  }
  order_nodes();
  for (auto& n : nodes_) n->begin_step();
  scatter_outputs(false);
  for (auto& n : nodes_) n->advance(now_);
}

void World::order_nodes() {
  // Upstream devices first (a sensor before the DAQ board it feeds), so one scatter carries a
  // value through a whole chain of devices at one instant. A cycle of devices keeps scenario
  // order where it closes (that device sees its upstream's value of the instant before).
  const std::size_t n = nodes_.size();
  std::vector<int> state(n, 0);  // 0 unvisited, 1 on the path, 2 placed
  std::vector<std::size_t> order;
  std::function<void(std::size_t)> visit = [&](std::size_t i) {
    if (state[i] != 0) return;
    state[i] = 1;
    for (const Wire& w : wires_)
      if (!w.to.plant && w.to.node == i && !w.from.plant) visit(w.from.node);
    state[i] = 2;
    order.push_back(i);
  };
  for (std::size_t i = 0; i < n; ++i) visit(i);
  for (const std::size_t i : order) {
    std::vector<std::size_t> in;
    for (std::size_t k = 0; k < wires_.size(); ++k)
      if (!wires_[k].to.plant && wires_[k].to.node == i) in.push_back(k);
    order_.push_back(NodeInputs{i, std::move(in)});
  }
}

World::~World() = default;

std::vector<std::string> World::signal_names() const { return emulator::signal_names(scenario_); }

std::vector<World::EventSource> World::event_sources() const {
  return emulator::event_sources(scenario_);
}

std::vector<std::string> World::event_kinds() const { return emulator::event_kinds(scenario_); }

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

void World::scatter_outputs(bool devices_only) {
  if (!devices_only) plant_->measure(x_, u_, y_);
  for (const NodeInputs& node : order_) {
    bool fed = !devices_only;
    for (const std::size_t k : node.wires) {
      const Wire& w = wires_[k];
      if (devices_only && w.from.plant) continue;
      const double v = w.from.plant ? y_[w.from.port] : nodes_[w.from.node]->output(w.from.port);
      nodes_[node.node]->set_input(w.to.port, carry(w, v));
      fed = true;
    }
    if (fed) nodes_[node.node]->commit_inputs();
  }
}

void World::step_plant(SimTime span) {
  for (const Wire& w : wires_) {
    if (!w.to.plant) continue;
    u_[w.to.port] =
        carry(w, w.from.plant ? y_[w.from.port] : nodes_[w.from.node]->output(w.from.port));
  }
  // A whole step has exactly the scenario's h (as the plant's reference models integrate).
  plant_->step(x_, u_,
               span == step_ ? scenario_.step_s : std::chrono::duration<double>(span).count());
  for (auto& e : plant_->constrain(x_)) {
    now_ = plant_time_ + span;  // stamp with the end of the step that hit the constraint
    emit("plant", e.kind, std::move(e.detail));
  }
}

void World::advance_to(SimTime t) {
  if (t <= now_) return;
  // What the controller did at now_ (an AO write, a DIO level) reaches the devices it drives
  // and, through them, the plant from now_ on.
  scatter_outputs(true);
  // The plant lives on a grid of whole steps (the trace's rows) and is integrated exactly to
  // each instant between them something samples it: a device's clock edge, and t itself (the
  // controller's request: an on-demand read sees the plant at its instant, a write acts from it).
  while (plant_time_ < t) {
    const SimTime grid = (plant_time_ / step_ + 1) * step_;
    SimTime next = std::min(grid, t);
    for (const auto& n : nodes_)
      if (const SimTime d = n->next_deadline(plant_time_); d > plant_time_)
        next = std::min(next, d);
    if (faults_)
      if (const SimTime d = faults_->next_deadline(plant_time_); d > plant_time_)
        next = std::min(next, d);
    const bool whole = next == grid;
    step_plant(next - plant_time_);
    ++integrations_;
    plant_time_ = next;
    now_ = plant_time_;
    if (whole)
      for (auto& n : nodes_) n->begin_step();
    scatter_outputs(false);
    for (auto& n : nodes_) n->advance(now_);
    if (whole && step_listener_) step_listener_(now_);
  }
  now_ = t;
}

TransferResult World::transfer(std::uint8_t bus, std::span<protocol::I2cMessage> messages) {
  ++transfers_;
  I2cBus& b = *buses_.at(bus);
  if (faults_ && faults_->touches_bus(bus, now_))
    return faults_->transfer(b, bus, messages, now_, transfers_);
  return b.transfer(messages);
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
  if (faults_) faults_->on_event(kind, now_);  // faults waiting for it (after_event)
  events_.push_back(Event{now_, std::string(source), std::string(kind), std::move(detail)});
  if (event_listener_) event_listener_(events_.back());
}

}  // namespace hil::emulator
