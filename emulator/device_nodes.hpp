// SPDX-License-Identifier: MIT
// Device models behind named ports, built from scenario entries (the one device factory).
#pragma once

#include <memory>

#include "emulator/world.hpp"

namespace hil::emulator {

/// Builds, configures and attaches the device `spec` describes; `seed` is its default noise seed.
/// Throws ScenarioError for bad options (naming the key).
/// `bus` is the device's I2C bus, nullptr for devices on none (DAQ boards, signal-chain elements).
std::unique_ptr<DeviceNode> make_device(DeviceSpec& spec, I2cBus* bus, EventSink& events, std::uint64_t seed);

/// The Sabertooth 2x20 analog-mode transfer (exposed for tests): clip `in` to 0-5 V, subtract
/// `stop_v`, zero within ±`deadband_v`.
double sabertooth_transfer(double in, double stop_v, double deadband_v);

}  // namespace hil::emulator
