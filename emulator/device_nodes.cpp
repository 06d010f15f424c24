// SPDX-License-Identifier: MIT
// The one factory map of device types: each type's record is defined beside its model in
// emulator/devices/*_node.cpp; this file lists them.
#include <algorithm>
#include <array>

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

const DeviceType& device_type_of(const DeviceSpec& spec) {
  const auto type = std::find_if(kRegistry.begin(), kRegistry.end(),
                                 [&](const DeviceType* t) { return t->info.name == spec.type; });
  if (type == kRegistry.end())
    throw ScenarioError(
        fmt::format("{}: device \"{}\": unknown type \"{}\"", spec.where, spec.name, spec.type));
  return **type;
}

}  // namespace hil::emulator
