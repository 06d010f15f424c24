// SPDX-License-Identifier: MIT
// The PCI-6221 as a scenario device type: its analog inputs, encoders and DIO lines wired to the
// plant, its options (an encoder per counter), its factory. It registers its board with the
// World's DAQ boards, where the DAQ front end finds it by name.
#include <numbers>

#include <fmt/format.h>

#include "emulator/device_node.hpp"
#include "emulator/devices/pci6221.hpp"

namespace hil::emulator {
namespace {

/// TTL input threshold (V_IH) for the DIO lines [D].
constexpr double kHighV = 2.0;

constexpr std::array<Param<Pci6221Options>, 1> kBoardOptions{{
    {"serial_number", &Pci6221Options::serial_number, 0, 0xFFFFFFFF, "",
     "what DAQmxGetDevSerialNum reports"},
}};

/// An encoder on counter N, given by `ctrN_pulses_per_rev` (a plant signal in rad) or
/// `ctrN_pulses_per_m` (in m), on the counter's default PFI terminals.
struct CounterEncoder {
  double pulses_per_rev = 0.0, pulses_per_m = 0.0;
  std::int64_t index_every_pulses = 0;
  bool zero_at_signal_zero = true;
};
enum EncoderRow : std::size_t { kPerRev, kPerM, kIndexEvery, kZeroAtZero };
constexpr std::array<Param<CounterEncoder>, 4> kEncoderOptions{{
    {"pulses_per_rev", &CounterEncoder::pulses_per_rev, 1, 1e7, "",
     "an encoder on counter N: A pulses per revolution of a signal in rad"},
    {"pulses_per_m", &CounterEncoder::pulses_per_m, 1, 1e9, "1/m",
     "or: A pulses per metre of a signal in m (not both)"},
    {"index_every_pulses", &CounterEncoder::index_every_pulses, 0, 1e9, "",
     "A pulses between Z pulses (default: one revolution with pulses_per_rev, none with "
     "pulses_per_m; 0: no Z)"},
    {"zero_at_signal_zero", &CounterEncoder::zero_at_signal_zero, 0, 0, "",
     "a counter armed reads as if zeroed with the signal at 0"},
}};

/// Ports a PCI-6221 can have; `ctrN_encoder` exists only on a counter given an encoder.
constexpr std::array<PortDoc, 7> kPortDocs{{
    {"ai0 .. ai15", true, "V", "analog input volts (ai8..ai15 are the DIFF pairs' negative side)"},
    {"ctr0_encoder", true, "rad or m", "the position counter 0's encoder follows"},
    {"ctr1_encoder", true, "rad or m", "the position counter 1's encoder follows"},
    {"port0_line0 .. port0_line7", true, "V", "DIO line level while an input (>= 2.0 V high)"},
    {"ao0", false, "V", "analog output volts"},
    {"ao1", false, "V", "analog output volts"},
    {"port0_line0 .. port0_line7", false, "V", "0 or 5 V while a DO task drives the line"},
}};

constexpr std::array<std::string_view, 16> kAi{"ai0",  "ai1",  "ai2",  "ai3", "ai4",  "ai5",
                                               "ai6",  "ai7",  "ai8",  "ai9", "ai10", "ai11",
                                               "ai12", "ai13", "ai14", "ai15"};
constexpr std::array<std::string_view, 2> kEncoders{"ctr0_encoder", "ctr1_encoder"};
constexpr std::array<std::string_view, 10> kOutputs{
    "ao0",         "ao1",         "port0_line0", "port0_line1", "port0_line2",
    "port0_line3", "port0_line4", "port0_line5", "port0_line6", "port0_line7"};

/// What a board's options resolve to: the board's options with its encoders, and which encoder
/// (in board order) each counter has (-1: none).
struct BoardSettings {
  Pci6221Options board;
  std::array<int, 2> encoder_of_counter{-1, -1};
};

/// What a board's input port feeds.
enum class InputKind : std::uint8_t { kAi, kEncoder, kLine };

/// Only counters the scenario gives an encoder have a `ctrN_encoder` input, so a wire to another
/// is an error; the inputs are therefore a list built from the settings, not a fixed table.
/// `add(name, kind, index)` is called for each input in port order; index is the AI channel, the
/// encoder (board order) or the DIO line.
template <class Add>
void for_each_input(const BoardSettings& s, Add add) {
  for (int i = 0; i < Pci6221::kAiChannels; ++i)
    add(kAi[static_cast<std::size_t>(i)], InputKind::kAi, i);
  for (std::size_t c = 0; c < 2; ++c)
    if (s.encoder_of_counter[c] >= 0)
      add(kEncoders[c], InputKind::kEncoder, s.encoder_of_counter[c]);
  for (int l = 0; l < Pci6221::kDioLines; ++l)
    add(kOutputs[2 + static_cast<std::size_t>(l)], InputKind::kLine, l);
}

class Pci6221Node final : public DeviceNode {
 public:
  Pci6221Node(const BoardSettings& s, EventSink& events, const std::string& name)
      : board_(s.board, events, name) {
    for_each_input(s, [this](std::string_view n, InputKind kind, int index) {
      input_names_.push_back(n);
      inputs_.push_back(Input{kind, index});
    });
  }
  Pci6221& board() { return board_; }
  std::span<const std::string_view> input_ports() const override { return input_names_; }
  std::span<const std::string_view> output_ports() const override { return kOutputs; }
  void set_input(std::size_t port, double v) override { inputs_[port].pending = v; }
  void commit_inputs() override {
    for (const Input& in : inputs_) {
      switch (in.kind) {
        case InputKind::kAi:
          board_.set_ai_input(in.index, in.pending);
          break;
        case InputKind::kEncoder:
          board_.set_encoder_position(static_cast<std::size_t>(in.index), in.pending);
          break;
        case InputKind::kLine:
          board_.set_dio_input(in.index, in.pending >= kHighV);
          break;
      }
    }
  }
  double output(std::size_t port) const override {
    if (port < 2) return board_.ao_output(static_cast<int>(port));
    return board_.dio_output(static_cast<int>(port - 2)) ? 5.0 : 0.0;
  }
  void advance(SimTime now) override { board_.advance(now); }
  SimTime next_deadline(SimTime) const override { return board_.next_edge(); }

 private:
  struct Input {
    InputKind kind;
    int index;  // AI channel, encoder (board order), DIO line
    double pending = 0.0;
  };
  Pci6221 board_;
  std::vector<std::string_view> input_names_;
  std::vector<Input> inputs_;
};

DeviceConfig configure(Options& o, std::uint64_t) {
  BoardSettings s;
  Pci6221Options& b = s.board;
  read_params<Pci6221Options>(o, kBoardOptions, b);
  for (int ctr = 0; ctr < 2; ++ctr) {
    const std::string k = fmt::format("ctr{}_", ctr);
    const bool per_rev = o.has(k + "pulses_per_rev"), per_m = o.has(k + "pulses_per_m");
    if (per_rev && per_m)
      o.fail(k + "pulses_per_m",
             fmt::format("give {0}pulses_per_rev or {0}pulses_per_m, not both", k));
    if (!per_rev && !per_m) {
      for (const char* other : {"index_every_pulses", "zero_at_signal_zero"})
        if (o.has(k + other))
          o.fail(k + other, fmt::format("counter {} has no encoder: give {}pulses_per_rev or "
                                        "{}pulses_per_m first",
                                        ctr, k, k));
      continue;
    }
    CounterEncoder ce;
    read_param(o, kEncoderOptions[per_rev ? kPerRev : kPerM], ce, k);
    EncoderSpec e;
    const auto& pfi = Pci6221::kDefaultCounterPfi[static_cast<std::size_t>(ctr)];
    e.a_pfi = pfi[0];
    e.b_pfi = pfi[1];
    e.z_pfi = pfi[2];
    if (per_rev) {
      e.cycles_per_unit = ce.pulses_per_rev / (2.0 * std::numbers::pi);
      ce.index_every_pulses = std::llround(ce.pulses_per_rev);
    } else {
      e.cycles_per_unit = ce.pulses_per_m;
    }
    read_param(o, kEncoderOptions[kIndexEvery], ce, k);
    read_param(o, kEncoderOptions[kZeroAtZero], ce, k);
    e.index_every = ce.index_every_pulses;
    e.zero_at_signal_zero = ce.zero_at_signal_zero;
    s.encoder_of_counter[static_cast<std::size_t>(ctr)] = static_cast<int>(b.encoders.size());
    b.encoders.push_back(e);
  }
  o.finish();
  DeviceConfig c{{},
                 {kOutputs.begin(), kOutputs.end()},
                 {Pci6221::kEventKinds.begin(), Pci6221::kEventKinds.end()},
                 {}};
  for_each_input(s, [&](std::string_view n, InputKind, int) { c.inputs.push_back(n); });
  c.settings = s;
  c.fault_kinds = {"clock_jitter"};  // a buffered acquisition's sample-clock edges can move
  return c;
}

std::unique_ptr<DeviceNode> make(const DeviceConfig& config, DeviceContext& c) {
  auto node =
      std::make_unique<Pci6221Node>(settings_of<BoardSettings>(config), c.events, c.spec.name);
  c.daq_boards.add(node->board());
  return node;
}

std::vector<ParamDoc> options() {
  std::vector<ParamDoc> docs = describe_params<Pci6221Options>(kBoardOptions, Pci6221Options{});
  for (ParamDoc& d : describe_params<CounterEncoder>(kEncoderOptions, CounterEncoder{}, "ctrN_")) {
    if (d.key.ends_with("pulses_per_rev") || d.key.ends_with("pulses_per_m"))
      d.default_value = "none";  // absent: the counter has no encoder
    docs.push_back(std::move(d));
  }
  return docs;
}

}  // namespace

extern constinit const DeviceType kPci6221Device{
    {"pci6221", false, 0, 0, 0, ""},
    "NI PCI-6221 multifunction DAQ board",
    &configure,
    &make,
    &options,
    [] { return std::vector<PortDoc>(kPortDocs.begin(), kPortDocs.end()); },
};

}  // namespace hil::emulator
