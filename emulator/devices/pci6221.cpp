// SPDX-License-Identifier: MIT
#include "emulator/devices/pci6221.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace hil::emulator {
namespace {

std::int64_t floor_div(std::int64_t a, std::int64_t b) {
  std::int64_t q = a / b;
  if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
  return q;
}
/// Quadrature levels of a state counter: 00 → 10 → 11 → 01 → 00 going forward (A leads B).
bool level_a(std::int64_t q) {
  const std::int64_t k = ((q % 4) + 4) % 4;
  return k == 1 || k == 2;
}
bool level_b(std::int64_t q) {
  const std::int64_t k = ((q % 4) + 4) % 4;
  return k == 2 || k == 3;
}
bool phase_matches(IndexPhase p, bool a, bool b) {
  switch (p) {
    case IndexPhase::kAHighBHigh:
      return a && b;
    case IndexPhase::kAHighBLow:
      return a && !b;
    case IndexPhase::kALowBHigh:
      return !a && b;
    case IndexPhase::kALowBLow:
      return !a && !b;
  }
  return false;
}

}  // namespace

Pci6221::Pci6221(Pci6221Options options, EventSink& events, std::string name)
    : options_(std::move(options)), events_(events), name_(std::move(name)) {
  for (const EncoderSpec& e : options_.encoders) {
    if (!(e.cycles_per_unit > 0.0))
      throw std::invalid_argument("an encoder needs cycles per unit > 0");
    if (e.a_pfi >= kPfiLines || e.b_pfi >= kPfiLines || e.z_pfi >= kPfiLines)
      throw std::invalid_argument("encoder PFI lines are 0..15");
    encoders_.push_back(Encoder{e, 0, false});
  }
  reset();
}

void Pci6221::reset() {
  for (Counter& c : counters_) c = Counter{};
  acquisitions_.clear();
  ao_code_.fill(0);
  dio_out_ = 0;
  dio_output_mask_ = 0;
}

std::int64_t Pci6221::decoded(CounterMode mode, std::int64_t q) {
  switch (mode) {
    case CounterMode::kX4:
      return q;
    case CounterMode::kX2:
      return floor_div(q + 3, 4) + floor_div(q + 1, 4);  // A rising and falling
    case CounterMode::kX1:
      return floor_div(q + 3, 4);  // A rising (B low)
    default:
      return 0;
  }
}

const Pci6221::Encoder* Pci6221::encoder_on(std::uint8_t pfi) const {
  for (const Encoder& e : encoders_)
    if (e.spec.a_pfi == pfi || e.spec.b_pfi == pfi || e.spec.z_pfi == pfi) return &e;
  return nullptr;
}

bool Pci6221::pfi_level(std::uint8_t pfi) const {
  const Encoder* e = encoder_on(pfi);
  if (e == nullptr) return false;
  if (pfi == e->spec.a_pfi) return level_a(e->quarter);
  if (pfi == e->spec.b_pfi) return level_b(e->quarter);
  if (e->spec.index_every <= 0) return false;
  // Z is high for one A cycle once every `index_every` cycles, starting at position 0.
  const std::int64_t cycle = floor_div(e->quarter, 4);
  return ((cycle % e->spec.index_every) + e->spec.index_every) % e->spec.index_every == 0;
}

void Pci6221::set_encoder_position(std::size_t index, double position) {
  Encoder& e = encoders_.at(index);
  const double scaled = std::floor(position * e.spec.cycles_per_unit * 4.0);
  const std::int64_t target = std::isfinite(scaled)
                                  ? static_cast<std::int64_t>(std::clamp(scaled, -4e18, 4e18))
                                  : e.quarter;
  if (!e.initialised) {
    e.quarter = target;
    e.initialised = true;
    return;
  }
  // Every quadrature state on the way, so counters see each edge (and a Z pulse passed over).
  // A jump of more than 2^20 edges in one step is taken at once (no Z reload inside it).
  constexpr std::int64_t kMaxWalk = 1 << 20;
  if (std::llabs(target - e.quarter) > kMaxWalk) {
    on_quadrature_step(index, e.quarter, target);
    e.quarter = target;
    return;
  }
  while (e.quarter != target) {
    const std::int64_t next = e.quarter + (target > e.quarter ? 1 : -1);
    const std::int64_t before = e.quarter;
    e.quarter = next;
    on_quadrature_step(index, before, next);
  }
}

void Pci6221::on_quadrature_step(std::size_t index, std::int64_t before, std::int64_t after) {
  const Encoder& e = encoders_[index];
  const bool a0 = level_a(before), b0 = level_b(before), a1 = level_a(after), b1 = level_b(after);
  for (std::size_t ci = 0; ci < counters_.size(); ++ci) {
    Counter& c = counters_[ci];
    if (!c.armed) continue;
    const CounterConfig& k = c.config;
    const bool a_here = k.a_pfi == e.spec.a_pfi, b_here = k.b_pfi == e.spec.b_pfi;
    // The encoder's A and B wired to the counter's B and A: the counter sees the rotation
    // mirrored (B leads A), the quadrature state -q of the encoder's q.
    const bool swapped = k.a_pfi == e.spec.b_pfi && k.b_pfi == e.spec.a_pfi;
    std::int64_t delta = 0;
    switch (k.mode) {
      case CounterMode::kX1:
      case CounterMode::kX2:
      case CounterMode::kX4:
        if (a_here && b_here) delta = decoded(k.mode, after) - decoded(k.mode, before);
        if (swapped) delta = decoded(k.mode, -after) - decoded(k.mode, -before);
        break;
      case CounterMode::kTwoPulse:  // A rising counts up, B rising counts down
        if ((a_here && !a0 && a1) || (swapped && !b0 && b1)) ++delta;
        if ((b_here && !b0 && b1) || (swapped && !a0 && a1)) --delta;
        break;
      case CounterMode::kCountEdges: {
        if (k.a_pfi != e.spec.a_pfi) break;  // the Source terminal carries this encoder's A
        const bool edge = k.falling_edge ? (a0 && !a1) : (!a0 && a1);
        if (!edge) break;
        bool down = k.direction == CountDirection::kDown;
        if (k.direction == CountDirection::kExternal)
          down = !(k.b_pfi == e.spec.b_pfi ? b1 : pfi_level(k.b_pfi));
        delta = down ? -1 : 1;
        break;
      }
    }
    // A fault at the counter's input: the edge missed (0) or counted twice (2).
    if (delta != 0 && counter_gate_[ci]) {
      const int copies = counter_gate_[ci]();
      if (copies == 0) continue;
      delta *= copies;
    }
    c.count =
        static_cast<std::uint32_t>(c.count + static_cast<std::uint32_t>(delta));  // 32-bit wrap
    // Z reload: while Z is high and A/B are in the chosen phase the counter holds z_value (we
    // move one quadrature state at a time, so this is the state entered now).
    if (k.z_enable && k.mode != CounterMode::kCountEdges && k.z_pfi == e.spec.z_pfi && a_here &&
        b_here && pfi_level(k.z_pfi) && phase_matches(k.z_phase, a1, b1))
      c.count = k.z_value;
  }
}

void Pci6221::arm_counter(int counter, const CounterConfig& config) {
  Counter& c = counters_.at(static_cast<std::size_t>(counter));
  c.armed = true;
  c.config = config;
  c.count = config.initial;
  if (protocol::daq::is_quadrature(config.mode)) {
    for (const Encoder& e : encoders_) {
      if (!e.spec.zero_at_signal_zero) continue;
      const bool straight = e.spec.a_pfi == config.a_pfi && e.spec.b_pfi == config.b_pfi;
      const bool swapped = e.spec.a_pfi == config.b_pfi && e.spec.b_pfi == config.a_pfi;
      if (!straight && !swapped) continue;
      const std::int64_t q = swapped ? -e.quarter : e.quarter;
      c.count = static_cast<std::uint32_t>(
          c.count + static_cast<std::uint32_t>(decoded(config.mode, q) - decoded(config.mode, 0)));
    }
  }
}

void Pci6221::disarm_counter(int counter) {
  counters_.at(static_cast<std::size_t>(counter)).armed = false;
}

std::uint32_t Pci6221::counter_value(int counter) const {
  return counters_.at(static_cast<std::size_t>(counter)).count;
}

std::int32_t Pci6221::ai_code(const DaqChannel& ch) const {
  double v = ai_pin(ch.index);
  if (ch.terminal == AiTerminal::kDiff) v -= ai_pin(static_cast<std::size_t>(ch.index) + 8);
  if (std::isinf(v)) return v > 0 ? 32767 : -32768;
  return protocol::pci6221::code_for(v, kAiRangesV.at(ch.range));
}

void Pci6221::write_ao_code(int channel, std::int32_t code) {
  ao_code_.at(static_cast<std::size_t>(channel)) = std::clamp(code, -32768, 32767);
}

double Pci6221::ao_output(int channel) const {
  const auto i = static_cast<std::size_t>(channel);
  const double v = static_cast<double>(ao_code_.at(i)) * ao_lsb();
  return ao_fault_[i] ? ao_fault_[i](v) : v;
}

bool Pci6221::dio_output(int line) const {
  const auto bit = static_cast<std::uint8_t>(1u << line);
  return (dio_output_mask_ & bit) != 0 && (dio_out_ & bit) != 0;
}

std::uint8_t Pci6221::read_dio() const {
  std::uint8_t v = 0;
  for (int i = 0; i < kDioLines; ++i) {
    const auto bit = static_cast<std::uint8_t>(1u << i);
    const bool level = (dio_output_mask_ & bit) != 0 ? (dio_out_ & bit) != 0
                                                     : dio_in_[static_cast<std::size_t>(i)];
    if (level) v |= bit;
  }
  return v;
}

std::int32_t Pci6221::check(const DaqChannel& ch) const {
  switch (ch.kind) {
    case DaqChannel::Kind::kAi:
      if (ch.index >= (ch.terminal == AiTerminal::kDiff ? 8 : kAiChannels))
        return daq_status::kPhysicalChanDoesNotExist;
      if (ch.range >= kAiRangesV.size()) return daq_status::kInvalidAttributeValue;
      return daq_status::kOk;
    case DaqChannel::Kind::kAo:
      return ch.index < kAoChannels ? daq_status::kOk : daq_status::kPhysicalChanDoesNotExist;
    case DaqChannel::Kind::kCounter:
      return ch.index < kCounters ? daq_status::kOk : daq_status::kPhysicalChanDoesNotExist;
    case DaqChannel::Kind::kDio:
      return ch.index == 0 ? daq_status::kOk : daq_status::kPhysicalChanDoesNotExist;
  }
  return daq_status::kPhysicalChanDoesNotExist;
}

std::uint32_t Pci6221::sample(const DaqChannel& ch) const {
  switch (ch.kind) {
    case DaqChannel::Kind::kAi:
      return static_cast<std::uint32_t>(ai_code(ch));
    case DaqChannel::Kind::kAo:
      return static_cast<std::uint32_t>(ao_code_.at(ch.index));
    case DaqChannel::Kind::kCounter:
      return counter_value(ch.index);
    case DaqChannel::Kind::kDio:
      return read_dio();
  }
  return 0;
}

std::uint8_t Pci6221::resources_of(const std::vector<DaqChannel>& channels) {
  std::uint8_t r = 0;
  for (const DaqChannel& c : channels) {
    switch (c.kind) {
      case DaqChannel::Kind::kAi:
        r |= 1;
        break;
      case DaqChannel::Kind::kAo:
        r |= 2;
        break;
      case DaqChannel::Kind::kCounter:
        r |= static_cast<std::uint8_t>(4 << (c.index & 1));
        break;
      case DaqChannel::Kind::kDio:
        r |= 16;
        break;
    }
  }
  return r;
}

std::int32_t Pci6221::can_start(const std::vector<DaqChannel>& channels, std::uint64_t total,
                                std::uint64_t buffer) const {
  const std::uint8_t wanted = resources_of(channels);
  for (const auto& [id, a] : acquisitions_)
    if ((a.resources & wanted) != 0) return daq_status::kResourceReserved;
  const std::uint64_t scans = std::max<std::uint64_t>(buffer, total == 0 ? 1 : total);
  if (scans > kMaxBufferBytes / 4 / std::max<std::size_t>(channels.size(), 1))
    return daq_status::kMemoryFull;
  return daq_status::kOk;
}

void Pci6221::stop_acquisitions_of(std::uint64_t owner) {
  std::erase_if(acquisitions_, [&](const auto& entry) { return entry.second.owner == owner; });
}

std::uint32_t Pci6221::start_acquisition(std::vector<DaqChannel> channels, SimTime start,
                                         SimTime period, std::uint64_t total, std::uint64_t buffer,
                                         std::uint64_t owner) {
  if (period <= SimTime{0}) throw std::invalid_argument("sample clock period must be > 0");
  const std::uint32_t id = next_acquisition_++;
  Acquisition a;
  a.resources = resources_of(channels);
  a.owner = owner;
  a.channels = std::move(channels);
  a.period = period;
  a.next = start + period;
  a.at = jittered(a.next, period);
  a.total = total;
  a.buffer = std::max<std::uint64_t>(buffer, total == 0 ? 1 : total);
  acquisitions_.emplace(id, std::move(a));
  return id;
}

void Pci6221::stop_acquisition(std::uint32_t id) { acquisitions_.erase(id); }

Pci6221::Fetch Pci6221::fetch(std::uint32_t id, std::uint64_t max_scans) {
  Fetch f;
  const auto it = acquisitions_.find(id);
  if (it == acquisitions_.end()) {
    f.status = daq_status::kInvalidTask;
    return f;
  }
  Acquisition& a = it->second;
  f.acquired = a.taken;
  if (a.overwritten) {
    f.status = daq_status::kSamplesNoLongerAvailable;
    a.overwritten = false;
    return f;
  }
  const std::size_t width = a.channels.size();
  const std::uint64_t scans = std::min<std::uint64_t>(max_scans, a.data.size() / width);
  f.values.assign(a.data.begin(), a.data.begin() + static_cast<std::ptrdiff_t>(scans * width));
  a.data.erase(a.data.begin(), a.data.begin() + static_cast<std::ptrdiff_t>(scans * width));
  f.done = a.total != 0 && a.taken >= a.total && a.data.empty();
  return f;
}

SimTime Pci6221::next_edge() const {
  SimTime next = SimTime::max();
  for (const auto& [id, a] : acquisitions_)
    if (a.total == 0 || a.taken < a.total) next = std::min(next, a.at);
  return next;
}

SimTime Pci6221::jittered(SimTime nominal, SimTime period) {
  if (!clock_jitter_) return nominal;
  // At most half a period either way: the edges keep their order and their scans their slots.
  const SimTime half = period / 2 - SimTime(1);
  return nominal + std::clamp(clock_jitter_(edges_++, nominal, half), -half, half);
}

void Pci6221::advance(SimTime now) {
  for (auto& [id, a] : acquisitions_) {
    while (a.at <= now && (a.total == 0 || a.taken < a.total)) {
      converting_at_ = a.at;  // the scan's instant on the sample clock (a jittered edge's)
      for (const DaqChannel& ch : a.channels) a.data.push_back(sample(ch));
      ++a.taken;
      a.next += a.period;
      a.at = a.total == 0 || a.taken < a.total ? jittered(a.next, a.period) : a.next;
      if (a.data.size() > a.buffer * a.channels.size()) {
        // Continuous acquisition not read fast enough: the oldest scan is overwritten.
        a.data.erase(a.data.begin(),
                     a.data.begin() + static_cast<std::ptrdiff_t>(a.channels.size()));
        if (!a.overwritten)
          events_.emit(name_, "daq_overwrite",
                       fmt::format("acquisition {} overwrote unread samples", id));
        a.overwritten = true;
      }
    }
  }
  converting_at_ = now;  // single-point reads from here on convert now
}

}  // namespace hil::emulator
