// SPDX-License-Identifier: MIT
// What a resolved scenario names, before any World exists: its signals and who can emit which
// events. The resolver checks wires and assertions against these lists; the World and `hil
// signals` show the same lists.
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "emulator/scenario.hpp"

namespace hil::emulator {

/// Every signal name an assertion or a trace may name, in the order World::resolve tries them:
/// plant outputs, inputs, states ("plant.tilt_deg"), then each device's outputs
/// ("md25.battery_v"). `scenario` must be resolved.
std::vector<std::string> signal_names(const Scenario& scenario);

/// Who can emit events in a rig and which kinds: "plant", each device, each I2C bus ("i2c-1":
/// failed transfers), the bridge, the engine.
struct EventSource {
  std::string source;
  std::string what;  ///< "plant balance_robot", "device md25 (md25)", "I2C bus 1"
  std::vector<std::string_view> kinds;
};
/// The event sources of a resolved scenario.
std::vector<EventSource> event_sources(const Scenario& scenario);
/// Every kind any source can emit (sorted, unique).
std::vector<std::string> event_kinds(const Scenario& scenario);

/// Event kinds of an I2C bus (source "i2c-N"): a transfer that failed on the wire.
inline constexpr std::array<std::string_view, 2> kBusEventKinds{"i2c_nack", "i2c_error"};
/// Event kinds of the bridge in the controller's process (source "bridge", wire Note): an
/// NI-DAQmx error the library returned, a call virtual time refused.
/// client_start, client_exit: `hil exec` reports the program it runs and how it ended (detail: a
/// JSON object with pid, program, and for the end exit_code or signal). no_such_bus: the program
/// opened a /dev/i2c-N the rig does not declare; no_such_board: a /dev/comediN; comedi_unsupported:
/// a comedi feature the emulation refused (EOPNOTSUPP; docs/comedi.md).
inline constexpr std::array<std::string_view, 7> kBridgeEventKinds{
    "daqmx_error", "refused",       "client_start",      "client_exit",
    "no_such_bus", "no_such_board", "comedi_unsupported"};
/// Event kinds of the engine itself (source "engine"): a virtual-clock owner that went silent.
inline constexpr std::array<std::string_view, 1> kEngineEventKinds{"clock_released"};

}  // namespace hil::emulator
