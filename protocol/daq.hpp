// SPDX-License-Identifier: MIT
// The DAQ vocabulary both ends of the DAQ path share: what a channel is, how an AI channel is
// wired, how a counter counts, and the NI-DAQmx status codes the emulated board answers with
// (docs/references/devices.md §3.1, §3.5). Each enumerator's value is its byte on the wire
// (protocol/WIRE.md "DaqRequest"). The decoder passes any byte through, so a value read from the
// wire may be none of the enumerators: valid() says whether it is one, before anyone uses it.
#pragma once

#include <cstdint>
#include <string_view>

namespace hil::protocol::daq {

/// What a channel of a DAQ request is.
enum class ChannelKind : std::uint8_t { kAi = 1, kAo = 2, kCounter = 3, kDio = 4 };
/// How an AI channel is referenced: single-ended to AI GND, to AI SENSE, or differential.
enum class AiTerminal : std::uint8_t { kRse = 0, kNrse = 1, kDiff = 2 };
/// How a counter decodes its inputs: quadrature X1/X2/X4, two-pulse, or edge counting.
enum class CounterMode : std::uint8_t { kX1 = 1, kX2 = 2, kX4 = 4, kTwoPulse = 5, kCountEdges = 6 };
/// The A/B state in which a Z pulse reloads the counter.
enum class IndexPhase : std::uint8_t {
  kAHighBHigh = 0,
  kAHighBLow = 1,
  kALowBHigh = 2,
  kALowBLow = 3
};
/// Edge counting: count up, down, or as the B (aux) input says (high = up).
enum class CountDirection : std::uint8_t { kUp = 0, kDown = 1, kExternal = 2 };

constexpr bool valid(ChannelKind k) { return k >= ChannelKind::kAi && k <= ChannelKind::kDio; }
constexpr bool valid(AiTerminal t) { return t <= AiTerminal::kDiff; }
constexpr bool valid(CounterMode m) {
  switch (m) {
    case CounterMode::kX1:
    case CounterMode::kX2:
    case CounterMode::kX4:
    case CounterMode::kTwoPulse:
    case CounterMode::kCountEdges:
      return true;
  }
  return false;
}
constexpr bool valid(IndexPhase p) { return p <= IndexPhase::kALowBLow; }
constexpr bool valid(CountDirection d) { return d <= CountDirection::kExternal; }

/// X1, X2 or X4: the modes that decode an A/B quadrature pair (and may reload at the index).
constexpr bool is_quadrature(CounterMode m) {
  return m == CounterMode::kX1 || m == CounterMode::kX2 || m == CounterMode::kX4;
}

/// The physical channel prefix of a kind ("ai" as in Dev1/ai0); "?" for a byte that is no kind.
constexpr std::string_view prefix(ChannelKind k) {
  switch (k) {
    case ChannelKind::kAi:
      return "ai";
    case ChannelKind::kAo:
      return "ao";
    case ChannelKind::kCounter:
      return "ctr";
    case ChannelKind::kDio:
      return "port";
  }
  return "?";
}

/// The NI-DAQmx status codes the board and the DAQ service answer with (DaqReply::status; the
/// DAQmx library's NIDAQmx.h names the same numbers DAQmxError…).
namespace status {
inline constexpr std::int32_t kOk = 0;
inline constexpr std::int32_t kInvalidAttributeValue = -200077;
inline constexpr std::int32_t kInvalidTask = -200088;
inline constexpr std::int32_t kPhysicalChanDoesNotExist = -200170;
inline constexpr std::int32_t kInvalidDeviceId = -200220;
inline constexpr std::int32_t kSamplesNoLongerAvailable = -200279;
inline constexpr std::int32_t kResourceReserved = -50103;
inline constexpr std::int32_t kMemoryFull =
    -50352;  ///< "The requested memory could not be allocated."
}  // namespace status

}  // namespace hil::protocol::daq
