// SPDX-License-Identifier: MIT
// The one factory map of device types: each type's record is defined beside its model in
// emulator/devices/*_node.cpp; this file lists them and builds from them.
#include <algorithm>
#include <array>
#include <stdexcept>

#include <fmt/format.h>

#include "emulator/device_node.hpp"

namespace hil::emulator {

// Defined beside each model (emulator/devices/*_node.cpp).
extern const DeviceType kMd25Device, kMpu9150Device, kMpu9250Device, kPci6221Device,
    kSabertoothDevice, kOpticalGapSensorDevice, kCoilAmplifierDevice;

namespace {

/// Every device type, in the order the docs list them.
constexpr std::array<const DeviceType*, 7> kRegistry{
    &kMd25Device,       &kMpu9150Device,          &kMpu9250Device,       &kPci6221Device,
    &kSabertoothDevice, &kOpticalGapSensorDevice, &kCoilAmplifierDevice,
};

}  // namespace

std::span<const DeviceType* const> device_registry() { return kRegistry; }

std::span<const DeviceTypeInfo> device_types() {
  static const auto kInfos = [] {
    std::array<DeviceTypeInfo, kRegistry.size()> infos{};
    for (std::size_t i = 0; i < kRegistry.size(); ++i) infos[i] = kRegistry[i]->info;
    return infos;
  }();
  return kInfos;
}

std::unique_ptr<DeviceNode> make_device(DeviceContext& context) {
  const DeviceSpec& spec = context.spec;
  const auto type = std::find_if(kRegistry.begin(), kRegistry.end(),
                                 [&](const DeviceType* t) { return t->info.name == spec.type; });
  if (type == kRegistry.end())
    throw ScenarioError(
        fmt::format("{}: device \"{}\": unknown type \"{}\"", spec.where, spec.name, spec.type));
  if ((*type)->info.on_i2c && context.bus == nullptr)
    throw ScenarioError(
        fmt::format("{}: device \"{}\": a {} needs an I2C bus", spec.where, spec.name, spec.type));
  try {
    return (*type)->make(context);
  } catch (const ScenarioError&) {
    throw;
  } catch (const std::invalid_argument& e) {
    throw ScenarioError(fmt::format("{}: device \"{}\": {}", spec.where, spec.name, e.what()));
  }
}

}  // namespace hil::emulator
