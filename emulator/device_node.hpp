// SPDX-License-Identifier: MIT
// The World's view of a device: named physical ports, a clock, the events it can emit; and the
// one record per device type the factory, the scenario loader, `hil check` and the docs read.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "emulator/event_sink.hpp"
#include "emulator/params.hpp"
#include "emulator/scenario.hpp"

namespace hil::emulator {

class I2cBus;
class Pci6221;

/// A device with named physical ports, as the World wires it.
class DeviceNode {
 public:
  DeviceNode() = default;
  virtual ~DeviceNode() = default;
  DeviceNode(const DeviceNode&) = delete;
  DeviceNode& operator=(const DeviceNode&) = delete;
  [[nodiscard]] virtual std::span<const std::string_view> input_ports() const = 0;
  [[nodiscard]] virtual std::span<const std::string_view> output_ports() const = 0;
  virtual void set_input(std::size_t port, double value) = 0;
  /// Applies the inputs set since the last call (one coherent update per plant step).
  virtual void commit_inputs() = 0;
  [[nodiscard]] virtual double output(std::size_t port) const = 0;
  virtual void advance(SimTime now) = 0;
  /// Every event kind this device emits (under its name or "name.part"); World::emit checks.
  [[nodiscard]] virtual std::vector<std::string_view> event_kinds() const = 0;
};

/// One port of a device type as `hil types` and docs/types.md list it.
struct PortDoc {
  std::string_view name;
  bool input = true;
  std::string_view unit, doc;
};

/// A port declared in a table: an input sets a field of the node's pending inputs `In` (applied
/// together at commit_inputs()), an output reads the device's outputs `Out`.
template <class In>
struct InputPort {
  std::string_view name, unit, doc;
  void (*set)(In& pending, double value);
};
template <class Out>
struct OutputPort {
  std::string_view name, unit, doc;
  double (*get)(const Out& outputs);
};

/// Both tables as documentation rows (inputs first).
template <class In, class Out>
std::vector<PortDoc> port_docs(std::span<const InputPort<In>> in,
                               std::span<const OutputPort<Out>> out) {
  std::vector<PortDoc> docs;
  for (const auto& p : in) docs.push_back({p.name, true, p.unit, p.doc});
  for (const auto& p : out) docs.push_back({p.name, false, p.unit, p.doc});
  return docs;
}

/// A DeviceNode whose ports are its two tables: a device model supplies commit() (the inputs of
/// one plant step) and outputs(); ports are addressed by their index in the tables.
template <class In, class Out>
class PortedNode : public DeviceNode {
 public:
  PortedNode(std::span<const InputPort<In>> in, std::span<const OutputPort<Out>> out,
             In initial = {})
      : in_(in), out_(out), pending_(initial) {
    for (const auto& p : in_) in_names_.push_back(p.name);
    for (const auto& p : out_) out_names_.push_back(p.name);
  }
  [[nodiscard]] std::span<const std::string_view> input_ports() const final { return in_names_; }
  [[nodiscard]] std::span<const std::string_view> output_ports() const final { return out_names_; }
  void set_input(std::size_t port, double value) final { in_[port].set(pending_, value); }
  void commit_inputs() final { commit(pending_); }
  [[nodiscard]] double output(std::size_t port) const final { return out_[port].get(outputs()); }

 protected:
  virtual void commit(const In& inputs) = 0;
  [[nodiscard]] virtual Out outputs() const = 0;

 private:
  std::span<const InputPort<In>> in_;
  std::span<const OutputPort<Out>> out_;
  std::vector<std::string_view> in_names_, out_names_;
  In pending_;
};

/// The World's DAQ boards, in scenario order: a DAQ board's factory registers its board here, and
/// the DAQ front end addresses boards by name ("Dev1").
class DaqBoards {
 public:
  void add(Pci6221& board) { boards_.push_back(&board); }
  [[nodiscard]] const std::vector<Pci6221*>& all() const { return boards_; }

 private:
  std::vector<Pci6221*> boards_;
};

/// What a device type's factory is given: its scenario entry (options are read and checked from
/// it), its I2C bus (nullptr for devices on none), the World's event sink, a default seed and the
/// registry DAQ boards join.
struct DeviceContext {
  DeviceSpec& spec;
  I2cBus* bus;
  EventSink& events;
  std::uint64_t seed;
  DaqBoards& daq_boards;
};

/// One device type, described once beside its model (emulator/devices/*_node.cpp): the loader's
/// facts (DeviceTypeInfo: name, bus, addresses), a summary line, its factory, its option table and
/// its port table. The factory, the scenario loader, `hil check`, `hil types` and docs/types.md
/// all read this record.
struct DeviceType {
  DeviceTypeInfo info;
  std::string_view summary;
  std::unique_ptr<DeviceNode> (*make)(DeviceContext& context);
  std::vector<ParamDoc> (*options)();
  std::vector<PortDoc> (*ports)();
};
/// Every device type, in the order the docs list them (emulator/device_nodes.cpp).
std::span<const DeviceType* const> device_registry();
/// Builds, configures and attaches the device `context.spec` describes. Throws ScenarioError for
/// an unknown type or bad options (naming the key).
std::unique_ptr<DeviceNode> make_device(DeviceContext& context);

}  // namespace hil::emulator
