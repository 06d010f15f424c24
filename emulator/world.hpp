// SPDX-License-Identifier: MIT
// The World: plant + devices + buses + wiring + clock + event log. The only place where plants
// and devices meet. Single-threaded: the server calls it from one strand.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "emulator/device_node.hpp"
#include "emulator/event_sink.hpp"
#include "emulator/faults.hpp"
#include "emulator/i2c_bus.hpp"
#include "emulator/plant_model.hpp"
#include "emulator/scenario.hpp"
#include "emulator/scenario_resolve.hpp"
#include "protocol/emulator_wire.hpp"

namespace hil::emulator {

class Pci6221;

/// One recorded event, stamped with engine time.
struct Event {
  SimTime time{0};
  std::string source;
  std::string kind;
  std::string detail;
};

class World final : public EventSink {
 public:
  /// Builds buses and devices from a resolved scenario (load_scenario resolves; options, wires
  /// and assertions were checked there). Throws std::logic_error for a scenario not resolved.
  /// `replay`: the faults take their random decisions from this log (FaultInjector).
  explicit World(const Scenario& scenario, std::optional<FaultReplay> replay = {});
  ~World() override;

  /// Integrates the plant and runs device timers up to `t` (never backwards).
  void advance_to(SimTime t);
  [[nodiscard]] SimTime now() const { return now_; }
  /// How many times the plant was integrated (whole steps and the parts of steps cut at an
  /// instant something samples it): a measure of the cost of exact sampling.
  [[nodiscard]] std::uint64_t integrations() const { return integrations_; }

  /// The loop faults at one bridge call (I2C or DAQ) at the current time (docs/faults.md):
  /// `after_wait` if it is the first since the controller waited. Counts the call.
  CallDelay bridge_call(bool after_wait) {
    ++calls_;
    return faults_ && faults_->has_loop_faults() ? faults_->bridge_call(now_, calls_, after_wait)
                                                 : CallDelay{};
  }
  /// One I2C transaction on bus `bus` at the current time. `bus` must exist (has_bus()).
  TransferResult transfer(std::uint8_t bus, std::span<protocol::I2cMessage> messages);
  [[nodiscard]] bool has_bus(std::uint8_t bus) const { return buses_.contains(bus); }
  [[nodiscard]] I2cBus& bus(std::uint8_t number) { return *buses_.at(number); }
  [[nodiscard]] std::vector<protocol::wire::BusInfo> bus_info() const;
  [[nodiscard]] const Scenario& scenario() const { return scenario_; }
  /// DAQ boards in scenario order ("Dev1", "Dev2", …); daq_board() is nullptr for an unknown name.
  [[nodiscard]] const std::vector<Pci6221*>& daq_boards() const { return boards_.all(); }
  [[nodiscard]] Pci6221* daq_board(std::string_view name) const;

  /// Current value of a plant signal or device port by name ("plant.left_rate_radps");
  /// throws std::invalid_argument for an unknown name.
  [[nodiscard]] double signal(const std::string& name) const;
  /// A resolved signal for fast repeated reads.
  struct SignalRef {
    enum class Kind : std::uint8_t { kPlantOutput, kPlantInput, kPlantState, kDeviceOutput } kind;
    std::size_t node = 0, index = 0;
  };
  /// "plant.NAME" (outputs, then inputs, then states) or "DEVICE.PORT"; std::nullopt if unknown.
  [[nodiscard]] std::optional<SignalRef> resolve(const std::string& name) const;
  [[nodiscard]] double read(const SignalRef& ref) const;
  /// Every signal a trace may carry, in a stable order: plant states, inputs, outputs, device
  /// outputs.
  [[nodiscard]] std::vector<std::pair<std::string, SignalRef>> all_signals() const;
  /// Every name resolve() accepts, in the order it tries them ("plant.tilt_deg", "md25.battery_v").
  [[nodiscard]] std::vector<std::string> signal_names() const;
  /// Who can emit events in this World and which kinds (emulator/scenario_resolve.hpp).
  using EventSource = emulator::EventSource;
  [[nodiscard]] std::vector<EventSource> event_sources() const;
  /// Every kind any source can emit (sorted, unique).
  [[nodiscard]] std::vector<std::string> event_kinds() const;
  /// Called after every plant step with the new time (the recorder samples here).
  void on_step(std::function<void(SimTime)> fn) { step_listener_ = std::move(fn); }
  [[nodiscard]] const std::vector<double>& plant_state() const { return x_; }
  [[nodiscard]] std::span<const std::string_view> plant_state_names() const;

  void emit(std::string_view source, std::string_view kind, std::string detail) override;
  [[nodiscard]] const std::vector<Event>& events() const { return events_; }
  /// Called for every event as it happens (the server logs them).
  void on_event(std::function<void(const Event&)> fn) { event_listener_ = std::move(fn); }
  /// The scenario's faults (docs/faults.md); nullptr if it declares none.
  [[nodiscard]] FaultInjector* faults() { return faults_.get(); }
  [[nodiscard]] const FaultInjector* faults() const { return faults_.get(); }

 private:
  /// A resolved wire (WireSpec's ends), kept compact for the per-step scatter.
  struct Wire {
    WireSpec::End from, to;
    int faults = -1;  ///< the fault injector's chain for this wire, -1 if none
  };
  /// The value a wire carries at `now`, its signal faults applied.
  double carry(const Wire& w, double value) {
    return w.faults < 0 || !faults_->touches(w.faults, now_)
               ? value
               : faults_->signal(w.faults, now_, value);
  }
  /// Integrates the plant over `span` from plant_time_ (a whole step, or the part of one up to an
  /// instant something samples it).
  void step_plant(SimTime span);
  /// Carries every wire into a device, in upstream-first order, and commits each device's inputs
  /// (devices_only: only the wires from devices, to the devices they feed).
  void scatter_outputs(bool devices_only);
  void order_nodes();
  struct NodeInputs {
    std::size_t node;
    std::vector<std::size_t> wires;  ///< indices into wires_ ending at the node
  };
  std::vector<NodeInputs> order_;  ///< the devices, each after the devices feeding it

  Scenario scenario_;
  std::map<std::uint8_t, std::unique_ptr<I2cBus>> buses_;
  std::shared_ptr<const PlantModel> plant_;
  std::vector<std::unique_ptr<DeviceNode>> nodes_;
  std::vector<std::string> node_names_;
  DaqBoards boards_;
  std::vector<Wire> wires_;
  std::unique_ptr<FaultInjector> faults_;
  std::uint64_t transfers_ = 0;  ///< I2C transfers so far (a fault record's sequence number)
  std::uint64_t calls_ = 0;      ///< bridge calls so far (a loop fault record's sequence number)
  std::uint64_t integrations_ = 0;
  std::vector<double> x_, u_, y_;
  SimTime now_{0};
  SimTime plant_time_{0};
  SimTime step_{std::chrono::milliseconds(1)};
  std::vector<Event> events_;
  std::function<void(const Event&)> event_listener_;
  std::function<void(SimTime)> step_listener_;
};

/// The unit of a signal, from its name's unit suffix (docs/style.md: "tilt_deg", "rate_radps"); ""
/// if the name carries none (a linear_state_space signal named by the user).
std::string unit_of(std::string_view signal);

}  // namespace hil::emulator
