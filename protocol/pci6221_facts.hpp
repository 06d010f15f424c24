// SPDX-License-Identifier: MIT
// PCI-6221 facts both ends of the DAQ path use (docs/references/devices.md §3.1): the AI range
// table in the order of the wire's range index, the converter resolution, the default counter
// terminals. The board model (emulator) and the NI-DAQmx front end (bridge) share these, so a code
// means the same volts on both sides.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>

namespace hil::protocol::pci6221 {

/// ±V of the AI ranges by wire range index (comedi range_ni_M_ai_622x order: gain codes 0, 1, 4,
/// 5).
inline constexpr std::array<double, 4> kAiRangesV{10.0, 5.0, 1.0, 0.2};
inline constexpr double kAoRangeV = 10.0;  ///< AO is ±10 V only
inline constexpr int kAiChannels = 16, kAoChannels = 2, kCounters = 2, kDioLines = 8,
                     kPfiLines = 16;
/// Default counter terminals {A/Source, B/Aux, Z/Gate} of ctr0 and ctr1 ([R] M Series manual).
inline constexpr std::array<std::array<std::uint8_t, 3>, 2> kDefaultCounterPfi{
    {{8, 10, 9}, {3, 11, 4}}};
inline constexpr std::uint32_t kPciDeviceId = 0x70AF;
inline constexpr const char* kProductType = "PCI-6221";

/// Volts per code of a 16-bit converter on ±range: 2·range / 65536.
constexpr double lsb(double range_v) { return 2.0 * range_v / 65536.0; }

/// Nearest code of a 16-bit two's-complement converter on ±range, saturating at full scale.
inline std::int32_t code_for(double volts, double range_v) {
  const double code = std::round(volts / lsb(range_v));
  if (std::isnan(code)) return 0;
  return static_cast<std::int32_t>(std::clamp(code, -32768.0, 32767.0));
}

/// Smallest AI range covering [min, max]; std::nullopt beyond ±10 V.
inline std::optional<std::uint8_t> ai_range_for(double min_v, double max_v) {
  const double need = std::max(std::abs(min_v), std::abs(max_v));
  for (int r = static_cast<int>(kAiRangesV.size()) - 1; r >= 0; --r)
    if (need <= kAiRangesV[static_cast<std::size_t>(r)] + 1e-12)
      return static_cast<std::uint8_t>(r);
  return std::nullopt;
}

}  // namespace hil::protocol::pci6221
