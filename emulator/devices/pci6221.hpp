// SPDX-License-Identifier: MIT
// National Instruments PCI-6221 (M Series) as the driver sees it: 16 AI channels (RSE/NRSE or 8
// differential pairs) through a 16-bit ADC on ±10/±5/±1/±0.2 V, 2 AO channels through a 16-bit
// DAC on ±10 V, 2 × 32-bit counters (quadrature X1/X2/X4, two-pulse, edge counting, Z index
// reload) fed from PFI lines, 8 port-0 DIO lines, and sample clocks for buffered acquisition.
// Facts: docs/references/devices.md §3.1 ([C] comedi ni_pcimio board entry; PFI defaults [R] NI
// user manual). Physical quantities at the edge (volts, encoder positions), raw codes inside.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "emulator/event_sink.hpp"
#include "protocol/daq.hpp"
#include "protocol/pci6221_facts.hpp"

namespace hil::emulator {

/// The DAQ vocabulary (protocol/daq.hpp): the NI-DAQmx status codes the board produces
/// (docs/references/devices.md §3.5), AI terminal configurations, counter modes, index phases,
/// edge-count directions.
namespace daq_status = protocol::daq::status;
using protocol::daq::AiTerminal;
using protocol::daq::CountDirection;
using protocol::daq::CounterMode;
using protocol::daq::IndexPhase;

struct CounterConfig {
  CounterMode mode = CounterMode::kX4;
  std::uint8_t a_pfi = 8, b_pfi = 10, z_pfi = 9;  ///< ctr0 defaults; ctr1: 3, 11, 4
  bool z_enable = false;
  IndexPhase z_phase = IndexPhase::kAHighBHigh;
  std::uint32_t z_value = 0;                       ///< count loaded at the index
  std::uint32_t initial = 0;                       ///< count when armed
  CountDirection direction = CountDirection::kUp;  ///< edge counting (kExternal: B high = up)
  bool falling_edge = false;  ///< edge counting: count falling instead of rising edges
};

/// An encoder wired to three PFI lines of a board (the scenario places it on a counter's
/// default terminals). Its position is in the units of the plant signal it follows.
struct EncoderSpec {
  double cycles_per_unit =
      0.0;  ///< A-channel cycles per unit of position (pulses/rev ÷ 2π for rad)
  std::int64_t index_every = 0;  ///< A cycles between Z pulses (0: no Z channel)
  std::uint8_t a_pfi = 8, b_pfi = 10, z_pfi = 9;
  /// true: a counter armed now reads as if it had been zeroed with the signal at 0 (the rig was
  /// set up upright, at the cart's centre); false: it counts from where the encoder is at arming.
  bool zero_at_signal_zero = true;
};

struct Pci6221Options {
  std::uint32_t serial_number = 0x01A2B3C4;
  std::vector<EncoderSpec> encoders;
};

/// One channel of a sample (on demand or at a sample-clock edge).
struct DaqChannel {
  using Kind = protocol::daq::ChannelKind;
  Kind kind = Kind::kAi;
  std::uint8_t index = 0;
  AiTerminal terminal = AiTerminal::kRse;
  std::uint8_t range = 0;  ///< AI: index into Pci6221::kAiRangesV
};

class Pci6221 final {
 public:
  /// Every event kind emitted under the board's name: the board's own, and those of the DAQ
  /// service for requests to it (a reset, a request refused with a DAQmx error).
  static constexpr std::array<std::string_view, 3> kEventKinds{"daq_overwrite", "daq_reset",
                                                               "daq_error"};
  static constexpr int kAiChannels = protocol::pci6221::kAiChannels,
                       kAoChannels = protocol::pci6221::kAoChannels,
                       kCounters = protocol::pci6221::kCounters,
                       kDioLines = protocol::pci6221::kDioLines,
                       kPfiLines = protocol::pci6221::kPfiLines;
  static constexpr auto kAiRangesV = protocol::pci6221::kAiRangesV;
  static constexpr double kAoRangeV = protocol::pci6221::kAoRangeV;
  static constexpr std::uint32_t kAiFifoSamples = 4095;  ///< comedi board entry
  static constexpr auto kDefaultCounterPfi = protocol::pci6221::kDefaultCounterPfi;
  static constexpr const char* kProductType = protocol::pci6221::kProductType;

  explicit Pci6221(Pci6221Options options = {}, EventSink& events = NullEventSink::instance(),
                   std::string name = "Dev1");
  [[nodiscard]] const std::string& name() const { return name_; }
  [[nodiscard]] std::uint32_t serial_number() const { return options_.serial_number; }

  // --- the physical side -------------------------------------------------------------------
  void set_ai_input(int channel, double volts) {
    ai_in_.at(static_cast<std::size_t>(channel)) = volts;
  }
  /// Moves encoder `e` (scenario order) to `position`; counters follow every quadrature edge.
  void set_encoder_position(std::size_t e, double position);
  void set_dio_input(int line, bool level) { dio_in_.at(static_cast<std::size_t>(line)) = level; }
  [[nodiscard]] double ao_output(int channel) const;  ///< V, after the DAC
  [[nodiscard]] bool dio_output(int line) const;      ///< driven level (false when an input)

  // --- faults (docs/faults.md "Kinds on a DAQ channel") --------------------------------------
  /// The volts AI pin `channel` converts, given its input and the conversion's instant (every
  /// conversion asks: a single-point read at the board's time, a scan at its sample clock's).
  void set_ai_fault(int channel, std::function<double(double, SimTime)> fault) {
    ai_fault_.at(static_cast<std::size_t>(channel)) = std::move(fault);
  }
  /// The volts AO `channel` drives, given the DAC's (an output stage that sticks or clips).
  void set_ao_fault(int channel, std::function<double(double)> fault) {
    ao_fault_.at(static_cast<std::size_t>(channel)) = std::move(fault);
  }
  /// Asked for each sample-clock edge of a buffered acquisition (the board's edge count from 0,
  /// its nominal instant, and the most it may move either way): how far it moves (clock jitter).
  void set_clock_jitter(std::function<SimTime(std::uint64_t, SimTime, SimTime)> jitter) {
    clock_jitter_ = std::move(jitter);
  }
  /// Asked at each quadrature edge that would change counter `counter`: how many times the
  /// counter sees it (0: a missed count, 2: a spurious one).
  void set_counter_gate(int counter, std::function<int()> copies) {
    counter_gate_.at(static_cast<std::size_t>(counter)) = std::move(copies);
  }

  // --- the driver side (raw codes) ---------------------------------------------------------
  /// Two's-complement ADC code of an AI channel on a range, saturating at full scale.
  /// Diff pairs channel i (0..7) with i + 8.
  [[nodiscard]] std::int32_t ai_code(const DaqChannel& channel) const;
  /// Volts per code of an AI range: 2·range / 65536.
  [[nodiscard]] static double ai_lsb(std::uint8_t range) {
    return protocol::pci6221::lsb(kAiRangesV.at(range));
  }
  [[nodiscard]] static double ao_lsb() { return protocol::pci6221::lsb(kAoRangeV); }
  /// Smallest AI range covering [min, max]; std::nullopt if none does (beyond ±10 V).
  [[nodiscard]] static std::optional<std::uint8_t> ai_range_for(double min_v, double max_v) {
    return protocol::pci6221::ai_range_for(min_v, max_v);
  }
  void write_ao_code(int channel, std::int32_t code);
  [[nodiscard]] static std::int32_t ao_code_for(double volts) {
    return protocol::pci6221::code_for(volts, kAoRangeV);
  }

  /// Arms a counter with a configuration; the count starts at config.initial.
  void arm_counter(int counter, const CounterConfig& config);
  void disarm_counter(int counter);
  [[nodiscard]] std::uint32_t counter_value(int counter) const;
  [[nodiscard]] bool counter_armed(int counter) const {
    return counters_.at(static_cast<std::size_t>(counter)).armed;
  }

  void set_dio_direction(std::uint8_t output_mask) { dio_output_mask_ = output_mask; }
  void write_dio(std::uint8_t levels) { dio_out_ = levels; }
  [[nodiscard]] std::uint8_t read_dio() const;

  /// Value of one channel now (on-demand read): AI code, AO code (readback), counter, DIO port.
  [[nodiscard]] std::uint32_t sample(const DaqChannel& channel) const;
  [[nodiscard]] std::int32_t check(
      const DaqChannel& channel) const;  ///< daq_status of a channel spec

  // --- sample clocks -----------------------------------------------------------------------
  /// The most a clocked acquisition may buffer (scans × channels × 4 bytes): 32 MiB.
  static constexpr std::uint64_t kMaxBufferBytes = 32u << 20;
  /// kOk, or kResourceReserved if a running acquisition already uses one of the channels'
  /// subsystems (the AI converter, the AO, a counter, the DIO port: NI reserves each for one
  /// timed task), or kMemoryFull for a buffer beyond kMaxBufferBytes.
  [[nodiscard]] std::int32_t can_start(const std::vector<DaqChannel>& channels, std::uint64_t total,
                                       std::uint64_t buffer) const;
  /// Starts a clocked acquisition: channels sampled at start + k·period for k = 1, 2, …
  /// (`total` samples, 0 = continuous into a ring of `buffer` samples per channel). `owner`:
  /// who started it (a connection), for stop_acquisitions_of. Check can_start() first.
  std::uint32_t start_acquisition(std::vector<DaqChannel> channels, SimTime start, SimTime period,
                                  std::uint64_t total, std::uint64_t buffer,
                                  std::uint64_t owner = 0);
  /// Stops every acquisition `owner` started (its connection closed).
  void stop_acquisitions_of(std::uint64_t owner);
  [[nodiscard]] std::size_t acquisitions() const { return acquisitions_.size(); }
  struct Fetch {
    std::int32_t status = daq_status::kOk;
    std::vector<std::uint32_t> values;  ///< interleaved by scan
    std::uint64_t acquired = 0;         ///< scans taken since start
    bool done = false;                  ///< finite acquisition complete and drained
  };
  /// Takes up to `max_scans` scans from the acquisition's buffer.
  Fetch fetch(std::uint32_t id, std::uint64_t max_scans);
  void stop_acquisition(std::uint32_t id);
  /// Samples every clock edge up to `now`.
  void advance(SimTime now);
  /// The next sample-clock edge of a running acquisition, or SimTime::max() if none runs.
  [[nodiscard]] SimTime next_edge() const;
  /// DAQmxResetDevice: disarms counters, stops acquisitions, AO to 0 V, DIO to inputs.
  void reset();

 private:
  struct Counter {
    bool armed = false;
    CounterConfig config;
    std::uint32_t count = 0;
  };
  struct Encoder {
    EncoderSpec spec;
    std::int64_t quarter = 0;  ///< quadrature state counter (4 per A cycle)
    bool initialised = false;
  };
  /// The subsystems a channel list uses, one bit each (AI, AO, ctr0, ctr1, DIO port).
  [[nodiscard]] static std::uint8_t resources_of(const std::vector<DaqChannel>& channels);
  struct Acquisition {
    std::vector<DaqChannel> channels;
    std::uint8_t resources = 0;
    std::uint64_t owner = 0;
    SimTime next, period;
    SimTime at;  ///< when the next scan converts: `next`, moved by the clock's jitter
    std::uint64_t total = 0, taken = 0, buffer = 0;
    std::deque<std::uint32_t> data;
    bool overwritten = false;
  };
  /// Levels of a PFI line from the encoders attached to it (false if none).
  [[nodiscard]] bool pfi_level(std::uint8_t pfi) const;
  void on_quadrature_step(std::size_t encoder, std::int64_t before, std::int64_t after);
  /// Counts a counter in `mode` shows for a quadrature position (X1/X2/X4 of the A/B edges).
  [[nodiscard]] static std::int64_t decoded(CounterMode mode, std::int64_t quarter);
  [[nodiscard]] const Encoder* encoder_on(std::uint8_t pfi) const;

  Pci6221Options options_;
  EventSink& events_;
  std::string name_;
  std::array<double, kAiChannels> ai_in_{};
  std::array<std::function<double(double, SimTime)>, kAiChannels> ai_fault_;
  SimTime converting_at_{0};  ///< the instant of the conversion being made (for AI faults)
  std::array<std::function<double(double)>, kAoChannels> ao_fault_;
  std::array<std::function<int()>, kCounters> counter_gate_;
  std::function<SimTime(std::uint64_t, SimTime, SimTime)> clock_jitter_;
  std::uint64_t edges_ = 0;  ///< sample-clock edges drawn for (the jitter's sequence number)
  /// The instant edge `nominal` converts at, its jitter drawn (once per edge).
  SimTime jittered(SimTime nominal, SimTime period);
  /// An AI pin's volts as the ADC converts them (its fault applied).
  [[nodiscard]] double ai_pin(std::size_t i) const {
    return ai_fault_[i] ? ai_fault_[i](ai_in_[i], converting_at_) : ai_in_[i];
  }
  std::array<std::int32_t, kAoChannels> ao_code_{};
  std::array<bool, kDioLines> dio_in_{};
  std::uint8_t dio_out_ = 0, dio_output_mask_ = 0;
  std::array<Counter, kCounters> counters_{};
  std::vector<Encoder> encoders_;
  std::map<std::uint32_t, Acquisition> acquisitions_;
  std::uint32_t next_acquisition_ = 1;
};

}  // namespace hil::emulator
