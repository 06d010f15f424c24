// SPDX-License-Identifier: MIT
#include "emulator/faults.hpp"

#include <string.h>

#include <algorithm>
#include <charconv>
#include <climits>
#include <cmath>

#include <fmt/format.h>

#include "emulator/device_node.hpp"
#include "emulator/plant_model.hpp"
#include "emulator/random.hpp"
#include "emulator/scenario_resolve.hpp"
#include "protocol/pci6221_facts.hpp"

namespace hil::emulator {

using protocol::I2cMessage;
using protocol::I2cStatus;

namespace {

std::optional<unsigned> parse_number(std::string_view t, unsigned max) {
  unsigned v = 0;
  int base = 10;
  if (t.starts_with("0x") || t.starts_with("0X")) {
    t.remove_prefix(2);
    base = 16;
  }
  if (t.empty()) return std::nullopt;
  const auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), v, base);
  if (ec != std::errc() || end != t.data() + t.size() || v > max) return std::nullopt;
  return v;
}

/// A uniform draw in [0, 1) from the raw 53 bits (toolchain-independent, like random.hpp).
double uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

/// The stream of fault `name`: FNV-1a of the name mixed with the seed (SplitMix64's finaliser),
/// so adding or renaming one fault never changes another's draws.
std::uint64_t stream_seed(std::uint64_t seed, std::string_view name) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (const char c : name) h = (h ^ static_cast<unsigned char>(c)) * 0x100000001b3ull;
  std::uint64_t z = seed ^ h;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

std::int64_t to_ns(double s) {
  return s >= 9.2e9 ? INT64_MAX : static_cast<std::int64_t>(std::llround(s * 1e9));
}

/// The index of the first message of `messages` the target addresses, if any does.
std::optional<std::size_t> first_message(const BusTarget& t, std::span<const I2cMessage> messages) {
  for (std::size_t i = 0; i < messages.size(); ++i)
    if (!t.address || messages[i].address == *t.address) return i;
  return std::nullopt;
}

/// Whether the transfer is one the target names: on its address, and for a register range, the
/// first message to it a write whose first byte (the register pointer) is in the range.
bool matches(const BusTarget& t, std::span<const I2cMessage> messages) {
  const auto i = first_message(t, messages);
  if (!i) return false;
  if (!t.registers) return true;
  const I2cMessage& m = messages[*i];
  return !m.is_read() && !m.data.empty() && m.data[0] >= t.registers->first &&
         m.data[0] <= t.registers->second;
}

/// What a request was, for the stale fault's memory: address, written bytes and read lengths.
std::string request_key(std::span<const I2cMessage> messages) {
  std::string k;
  for (const I2cMessage& m : messages) {
    k += static_cast<char>(m.address);
    k += m.is_read() ? 'r' : 'w';
    if (m.is_read())
      k += std::to_string(m.data.size());
    else
      k.append(m.data.begin(), m.data.end());
    k += ';';
  }
  return k;
}

std::string errno_name(int e) {
  const char* n = ::strerrorname_np(e);
  return n != nullptr ? n : std::to_string(e);
}

}  // namespace

std::optional<BusTarget> parse_bus_target(std::string_view text) {
  if (!text.starts_with("i2c-")) return std::nullopt;
  text.remove_prefix(4);
  std::vector<std::string_view> parts;
  for (std::size_t at = 0;;) {
    const auto slash = text.find('/', at);
    parts.push_back(text.substr(at, slash == std::string_view::npos ? slash : slash - at));
    if (slash == std::string_view::npos) break;
    at = slash + 1;
  }
  if (parts.size() > 3) return std::nullopt;
  BusTarget t;
  // The bus in decimal as /dev/i2c-N names it (no leading zeros), address and registers in hex.
  const auto bus = parse_number(parts[0], 127);
  if (!bus || parts[0].starts_with("0x") || (parts[0].size() > 1 && parts[0][0] == '0'))
    return std::nullopt;
  for (std::size_t i = 1; i < parts.size(); ++i)
    if (!parts[i].starts_with("0x")) return std::nullopt;
  t.bus = static_cast<std::uint8_t>(*bus);
  if (parts.size() > 1) {
    const auto a = parse_number(parts[1], 0x7F);
    if (!a) return std::nullopt;
    t.address = static_cast<std::uint8_t>(*a);
  }
  if (parts.size() > 2) {
    const auto dots = parts[2].find("..");
    const auto lo = parse_number(parts[2].substr(0, dots), 0xFF);
    const auto hi =
        dots == std::string_view::npos ? lo : parse_number(parts[2].substr(dots + 2), 0xFF);
    if (!lo || !hi || *hi < *lo) return std::nullopt;
    t.registers = {static_cast<std::uint8_t>(*lo), static_cast<std::uint8_t>(*hi)};
  }
  return t;
}

std::vector<std::size_t> fault_wires(const Scenario& s, const FaultSpec& f) {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < s.wires.size(); ++i)
    if (s.wires[i].from == f.target || s.wires[i].to == f.target) out.push_back(i);
  return out;
}

void check_fault_targets(const Scenario& s) {
  const std::vector<std::string> kinds = event_kinds(s);
  for (const FaultSpec& f : s.faults) {
    if (!f.after_event.empty() &&
        std::find(kinds.begin(), kinds.end(), f.after_event) == kinds.end())
      throw ScenarioError(
          fmt::format("{}: key 'after_event': fault \"{}\": nothing in this scenario can emit a "
                      "\"{}\" event{}, "
                      "so its window would never open; events here: {}",
                      f.where, f.name, f.after_event, did_you_mean(f.after_event, kinds),
                      kinds.empty() ? "none" : name_list(kinds)));
    auto fail = [&](const std::string& why) {
      throw ScenarioError(
          fmt::format("{}: key 'target': fault \"{}\": {}", f.target_where, f.name, why));
    };
    if (f.target_class == FaultTarget::kDaq) {
      const DaqTarget t = *parse_daq_target(f.target);  // checked when read
      std::vector<std::string> boards;
      for (const DeviceSpec& x : s.devices)
        if (x.type == "pci6221") boards.push_back(x.name);
      if (std::find(boards.begin(), boards.end(), t.board) == boards.end())
        fail(fmt::format("no DAQ board is named \"{}\"{}; boards: {}", t.board,
                         did_you_mean(t.board, boards),
                         boards.empty() ? "none" : name_list(boards)));
      const int count = t.type == DaqTarget::Type::kAi   ? protocol::pci6221::kAiChannels
                        : t.type == DaqTarget::Type::kAo ? protocol::pci6221::kAoChannels
                                                         : protocol::pci6221::kCounters;
      if (t.index >= count)
        fail(fmt::format("\"{}\": a PCI-6221 has {} {} (0..{})", f.target, count,
                         t.type == DaqTarget::Type::kAi   ? "AI channels"
                         : t.type == DaqTarget::Type::kAo ? "AO channels"
                                                          : "counters",
                         count - 1));
      // An AO output acts only through its wires; unwired, a fault there acts on nothing (and
      // the trace, which records every output, must not count as its use).
      if (t.type == DaqTarget::Type::kAo) {
        const std::string port = fmt::format("{}.ao{}", t.board, t.index);
        if (std::none_of(s.wires.begin(), s.wires.end(),
                         [&](const WireSpec& w) { return w.from == port; }))
          fail(fmt::format("nothing is wired to {}, so a fault on it would act on nothing", port));
      }
    } else if (f.target_class == FaultTarget::kController) {
      continue;  // every run has the controller loop: nothing more to check
    } else if (f.target_class == FaultTarget::kDevice) {
      std::vector<std::string> names, able;
      const DeviceSpec* d = nullptr;
      for (const DeviceSpec& x : s.devices) {
        names.push_back(x.name);
        const bool has =
            x.config && std::find(x.config->fault_kinds.begin(), x.config->fault_kinds.end(),
                                  f.kind_name) != x.config->fault_kinds.end();
        if (has) able.push_back(x.name);
        if (x.name == f.target) d = &x;
      }
      if (d == nullptr)
        fail(fmt::format("no device is named \"{}\"{}; devices: {}", f.target,
                         did_you_mean(f.target, names), names.empty() ? "none" : name_list(names)));
      if (std::find(able.begin(), able.end(), d->name) == able.end())
        fail(fmt::format(
            "device \"{}\" ({}) has no {}: {} acts on a device with a sample clock; "
            "here: {}",
            d->name, d->type, f.kind_name, f.kind_name, able.empty() ? "none" : name_list(able)));
    } else if (f.on_bus) {
      const auto t = parse_bus_target(f.target);
      if (!t)
        fail(
            fmt::format("\"{}\": expected \"i2c-N\", \"i2c-N/0xAA\", \"i2c-N/0xAA/0xRR\" or "
                        "\"i2c-N/0xAA/0xRR..0xSS\" (bus number, 7-bit address, register range)",
                        f.target));
      const auto bus = std::find_if(s.buses.begin(), s.buses.end(),
                                    [&](const BusSpec& b) { return b.number == t->bus; });
      if (bus == s.buses.end()) fail(fmt::format("bus {} is not declared in a [[bus]]", t->bus));
      if (t->address) {
        const auto d = std::find_if(s.devices.begin(), s.devices.end(), [&](const DeviceSpec& x) {
          return x.on_i2c && x.bus == t->bus && x.address == *t->address;
        });
        // (A device may answer at a second address too, the MPU's magnetometer in bypass: such an
        // address is accepted, since it cannot be known here whether the controller enables it.)
        const bool second = std::any_of(s.devices.begin(), s.devices.end(), [&](const auto& x) {
          return x.on_i2c && x.bus == t->bus && (x.type == "mpu9150" || x.type == "mpu9250") &&
                 *t->address == 0x0C;
        });
        if (d == s.devices.end() && !second)
          fail(
              fmt::format("no device answers at 0x{:02x} on bus {}: a fault there would change "
                          "nothing",
                          *t->address, t->bus));
      }
      if (t->registers && !t->address) fail("a register range needs an address");
    } else {
      const auto dot = f.target.find('.');
      if (dot == std::string::npos || dot == 0 || dot + 1 == f.target.size())
        fail(fmt::format("\"{}\": a signal is \"plant.SIGNAL\" or \"DEVICE.PORT\"", f.target));
      if (fault_wires(s, f).empty()) {
        std::vector<std::string> ends;
        for (const WireSpec& w : s.wires) {
          if (std::find(ends.begin(), ends.end(), w.from) == ends.end()) ends.push_back(w.from);
          if (std::find(ends.begin(), ends.end(), w.to) == ends.end()) ends.push_back(w.to);
        }
        fail(fmt::format(
            "\"{}\" is on no wire, so a fault on it would act on nothing{}; wired "
            "signals: {}",
            f.target, did_you_mean(f.target, ends), ends.empty() ? "none" : name_list(ends)));
      }
    }
  }
}

FaultInjector::FaultInjector(const Scenario& s, std::optional<FaultReplay> replay)
    : step_ns_(std::max<std::int64_t>(1, std::llround(s.step_s * 1e9))),
      end_ns_(to_ns(s.duration_s)),
      replay_(std::move(replay)) {
  if (replay_) {
    // Virtual time is the run's own: a replayed effect comes at its logged instant or the run is
    // another one. Wall time is the machine's: only the order and the draws are replayed.
    replay_times_ = s.time_mode == "virtual";
    replay_->per_fault.resize(s.faults.size());
    replay_status_.file = replay_->file;
    replay_status_.lines = replay_->lines;
  }
  chain_of_wire_.assign(s.wires.size(), -1);
  faults_.reserve(s.faults.size());  // bus_faults_ points into it
  for (const FaultSpec& spec : s.faults) {
    State f;
    f.spec = &spec;
    f.rng.seed(stream_seed(s.fault_seed, spec.name));
    f.from_ns = to_ns(spec.from_s);
    f.until_ns = spec.for_s >= 1e299 ? INT64_MAX : f.from_ns + to_ns(spec.for_s);
    f.until_ns = std::min(f.until_ns, end_ns_);  // nothing acts after the run's end
    if (!spec.after_event.empty()) f.from_ns = f.until_ns = INT64_MAX;  // until its event comes
    const std::size_t index = faults_.size();
    if (replay_) f.replay = &replay_->per_fault[index];
    if (spec.kind == FaultKind::kTransportDelay) {
      f.max_delay_ns = to_ns(longest_delay_ms(spec) * 1e-3);
      if (spec.ramp_to_ms) f.ramp_ns = to_ns(spec.for_s);
    }
    if (spec.on_bus) {
      f.bus = *parse_bus_target(spec.target);  // checked at resolve
      if (std::find(buses_with_faults_.begin(), buses_with_faults_.end(), f.bus.bus) ==
          buses_with_faults_.end())
        buses_with_faults_.push_back(f.bus.bus);
    } else if (spec.target_class == FaultTarget::kController) {
      loop_faults_.push_back(index);  // asked at every bridge call (bridge_call)
    } else if (const auto daq = spec.target_class == FaultTarget::kDaq
                                    ? parse_daq_target(spec.target)  // checked when read
                                    : std::nullopt;
               daq && daq->type != DaqTarget::Type::kCounter) {
      // An AI pin or an AO output: a chain of its own, applied where the board converts.
      auto at = std::find_if(daq_chains_.begin(), daq_chains_.end(), [&](const auto& d) {
        return d.first.board == daq->board && d.first.type == daq->type &&
               d.first.index == daq->index;
      });
      if (at == daq_chains_.end()) {
        daq_chains_.emplace_back(*daq, static_cast<int>(chains_.size()));
        chains_.emplace_back().per_instant = daq->type == DaqTarget::Type::kAi;
        at = daq_chains_.end() - 1;
      }
      Chain& c = chains_[static_cast<std::size_t>(at->second)];
      c.faults.push_back(index);
      f.chains.push_back(at->second);
      c.from_ns = std::min(c.from_ns, f.from_ns);
      c.until_ns = std::max(c.until_ns, f.until_ns);
    } else if (spec.target_class == FaultTarget::kDevice ||
               spec.target_class == FaultTarget::kDaq) {  // a device's clock, a counter's edges
      auto at = std::find(device_names_.begin(), device_names_.end(), spec.target);
      if (at == device_names_.end()) {
        device_names_.push_back(spec.target);
        device_faults_.emplace_back();
        at = device_names_.end() - 1;
      }
      device_faults_[static_cast<std::size_t>(at - device_names_.begin())].push_back(index);
    } else {
      for (const std::size_t w : fault_wires(s, spec)) {
        if (chain_of_wire_[w] < 0) {
          chain_of_wire_[w] = static_cast<int>(chains_.size());
          chains_.emplace_back();
        }
        Chain& c = chains_[static_cast<std::size_t>(chain_of_wire_[w])];
        c.faults.push_back(index);
        f.chains.push_back(chain_of_wire_[w]);
        f.held_source = !s.wires[w].source.plant;  // a target's wires all share one source
        c.from_ns =
            std::min(c.from_ns, spec.kind == FaultKind::kTransportDelay ? INT64_MIN : f.from_ns);
        c.until_ns = std::max(c.until_ns, f.until_ns);
      }
    }
    faults_.push_back(std::move(f));
    if (spec.on_bus) {
      bus_faults_.push_back(&faults_.back());
      bus_from_ns_ = std::min(bus_from_ns_, faults_.back().from_ns);
      bus_until_ns_ = std::max(bus_until_ns_, faults_.back().until_ns);
    }
  }
}

bool FaultInjector::picks(State& f, std::uint64_t seq) {
  ++f.matches;
  const FaultSpec& s = *f.spec;
  if (s.at_transfer != 0) return f.matches == s.at_transfer;
  if (s.every_n != 0) return f.matches % s.every_n == 0;
  if (!s.probability && !s.burst) return true;
  // Random triggers. Replaying: picked exactly where the log has an effect of this fault.
  if (f.replay != nullptr) return logged(f, seq, {}) != nullptr;
  if (s.probability) return uniform(f.rng) < *s.probability;
  const BurstTrigger& b = *s.burst;
  if (uniform(f.rng) < (f.in_burst ? b.leave : b.enter)) f.in_burst = !f.in_burst;
  const double p = f.in_burst ? b.in_burst : b.outside;
  return p >= 1.0 || (p > 0.0 && uniform(f.rng) < p);
}

double FaultInjector::draw_delay_ms(State& f) {
  const DelayDistribution& d = f.spec->delay;
  if (d.shape == DelayDistribution::Shape::kConstant) return d.ms;
  const std::size_t n = d.shape == DelayDistribution::Shape::kParetoNormal ? 2 : 1;
  std::array<double, 2> u{0.5, 0.5};
  for (std::size_t i = 0; i < n; ++i) {
    if (d.correlation == 0.0) {
      u[i] = uniform(f.rng);
      continue;
    }
    const double g = standard_normal(f.rng);
    f.latent[i] = f.latent_started ? d.correlation * f.latent[i] +
                                         std::sqrt(1.0 - d.correlation * d.correlation) * g
                                   : g;
    u[i] = normal_cdf(f.latent[i]);
  }
  f.latent_started = true;
  return delay_quantile(d, u[0], u[1]);
}

void FaultInjector::on_event(std::string_view kind, SimTime now) {
  for (State& f : faults_) {
    if (f.spec->after_event != kind || f.count.opened.count() >= 0) continue;
    f.count.opened = now;
    const std::int64_t opens = now.count() + to_ns(f.spec->from_s);  // may be after the end
    f.from_ns = std::min(end_ns_, opens);
    f.until_ns = f.spec->for_s >= 1e299 ? INT64_MAX : f.from_ns + to_ns(f.spec->for_s);
    f.until_ns = std::min(f.until_ns, end_ns_);
    if (f.spec->on_bus) {
      bus_from_ns_ = std::min(bus_from_ns_, f.from_ns);
      bus_until_ns_ = std::max(bus_until_ns_, f.until_ns);
    }
    for (const int i : f.chains) {
      Chain& c = chains_[static_cast<std::size_t>(i)];
      c.from_ns = std::min(c.from_ns, f.from_ns);
      c.until_ns = std::max(c.until_ns, f.until_ns);
    }
    record(f, FaultRecord{now,
                          0,
                          f.spec,
                          fmt::format("window opens after \"{}\"", kind),
                          static_cast<double>(opens) / 1e9,
                          {}});
  }
}

const ReplayEntry* FaultInjector::logged(const State& f, std::uint64_t seq,
                                         std::string_view effect) const {
  if (f.replay == nullptr || f.replay->empty()) return nullptr;
  const ReplayEntry& e = f.replay->front();
  return e.seq == seq && (effect.empty() || e.effect == effect) ? &e : nullptr;
}

double FaultInjector::drawn(State& f, std::uint64_t seq, std::string_view effect,
                            const std::function<double()>& draw) {
  if (f.replay == nullptr) return draw();
  const ReplayEntry* e = logged(f, seq, effect);
  // Not logged here: the run has left the log (record() reports it); the stream stands in.
  return e != nullptr && e->value ? *e->value : draw();
}

namespace {

/// (t 0.005 s, seq 12, "late", value 1.2, bits 3,7)
std::string describe_effect(const ReplayEntry& e) {
  std::string bits;
  for (const std::uint32_t b : e.bits) bits += fmt::format("{}{}", bits.empty() ? "" : ",", b);
  return fmt::format("(t {} s, seq {}, \"{}\"{}{})", e.t, e.seq, e.effect,
                     e.value ? fmt::format(", value {}", *e.value) : std::string(),
                     bits.empty() ? std::string() : ", bits " + bits);
}

std::string describe(const std::string& file, const ReplayEntry& e) {
  return fmt::format("{} line {} {}", file, e.line, describe_effect(e));
}

}  // namespace

std::optional<ReplayStatus> FaultInjector::replay_status() const {
  if (!replay_) return std::nullopt;
  ReplayStatus st = replay_status_;
  if (st.diverged.empty()) {
    // Logged effects that never came: the earliest in the file.
    const ReplayEntry* first = nullptr;
    const FaultSpec* of = nullptr;
    for (const State& f : faults_)
      if (f.replay != nullptr && !f.replay->empty() &&
          (first == nullptr || f.replay->front().line < first->line)) {
        first = &f.replay->front();
        of = f.spec;
      }
    if (first != nullptr)
      st.diverged = fmt::format("fault \"{}\": {} never happened in this run", of->name,
                                describe(replay_->file, *first));
  }
  return st;
}

void FaultInjector::on_record(std::function<void(const FaultRecord&)> fn) {
  listener_ = std::move(fn);
  if (!listener_) return;
  heard_ = true;
  for (const FaultRecord& r : unheard_) listener_(r);
  unheard_.clear();
}

void FaultInjector::record(State& f, FaultRecord r) {
  if (f.replay != nullptr) {
    const double t = static_cast<double>(r.time.count()) / 1e9;  // as faults.jsonl has it
    const bool same = !f.replay->empty() && f.replay->front().seq == r.seq &&
                      (!replay_times_ || f.replay->front().t == t) &&
                      f.replay->front().effect == r.effect && f.replay->front().value == r.value &&
                      f.replay->front().bits == r.bits;
    if (same) {
      f.replay->pop_front();
      ++replay_status_.matched;
    } else if (replay_status_.diverged.empty()) {
      const ReplayEntry got{0, t, r.seq, r.effect, r.value, r.bits};
      replay_status_.diverged = fmt::format(
          "fault \"{}\" applied {} where {}", f.spec->name, describe_effect(got),
          f.replay->empty() ? fmt::format("{} logs no more effects of it", replay_->file)
                            : "the log has " + describe(replay_->file, f.replay->front()));
    }
  }
  if (listener_)
    listener_(r);
  else if (!heard_ && unheard_.size() < kMaxUnheard)  // a World nobody listens to keeps a few
    unheard_.push_back(std::move(r));
}

void FaultInjector::applied(State& f, SimTime now, std::uint64_t seq, std::string effect,
                            std::optional<double> value, std::vector<std::uint32_t> bits) {
  if (f.count.applied++ == 0) f.count.first = now;
  f.count.last = now;
  record(f, FaultRecord{now, seq, f.spec, std::move(effect), value, std::move(bits)});
}

TransferResult FaultInjector::transfer(I2cBus& bus, std::uint8_t number,
                                       std::span<I2cMessage> messages, SimTime now,
                                       std::uint64_t seq) {
  // Which faults this transfer meets; the first failure in declaration order is the one injected.
  std::optional<BusInjection> injection;
  State* failing = nullptr;
  after_.clear();  // delay, bitflip, stale: applied to the outcome
  bool stale = false;
  for (State* fp : bus_faults_) {
    State& f = *fp;
    if (f.bus.bus != number || !in_window(f, now) || !matches(f.bus, messages)) continue;
    const auto at = *first_message(f.bus, messages);
    // A failure at an address nobody answers at changes nothing: not a match.
    if (bus.target_at(messages[at].address) == nullptr && f.spec->kind != FaultKind::kBusDelay)
      continue;
    BusInjection inj;
    inj.message = at;
    switch (f.spec->kind) {
      case FaultKind::kNackAddress:
        inj.status = I2cStatus::kAddressNack;
        break;
      case FaultKind::kTimeout:
        inj.status = I2cStatus::kTimeout;
        break;
      case FaultKind::kArbitrationLost:
        inj.status = I2cStatus::kArbitrationLost;
        break;
      case FaultKind::kNackData: {
        // The first write to the target with that many data bytes; none: nothing to refuse.
        std::optional<std::size_t> write;
        for (std::size_t i = at; i < messages.size() && !write; ++i)
          if (!messages[i].is_read() && messages[i].address == messages[at].address &&
              messages[i].data.size() >= f.spec->byte)
            write = i;
        if (!write) continue;
        inj.status = I2cStatus::kDataNack;
        inj.message = *write;
        inj.byte = f.spec->byte;
        break;
      }
      default:
        stale = stale || f.spec->kind == FaultKind::kStale;
        after_.push_back(&f);
        continue;
    }
    if (injection || !picks(f, seq)) continue;  // one failure per transfer; later ones do not count
    injection = inj;
    failing = &f;
  }

  // The stale faults' memory is keyed by the request as it was, before the bus fills it.
  const std::string key = stale ? request_key(messages) : std::string();
  TransferResult r = bus.transfer(messages, injection ? &*injection : nullptr);
  // Credited only if the transfer ended as injected (the adapter may refuse it first).
  if (failing != nullptr &&
      (r.status != injection->status || r.failed_message != injection->message))
    failing = nullptr;
  if (failing != nullptr) {
    r.fault = failing->spec->name;
    const int e = bus.profile().to_errno(r.status);
    applied(*failing, now, seq,
            fmt::format("{} ({}) at message {}", protocol::to_string(r.status), errno_name(e),
                        r.failed_message + 1));
  }
  for (State* f : after_) {
    const FaultKind k = f->spec->kind;
    if (k == FaultKind::kBusDelay) {
      if (!picks(*f, seq)) continue;
      const double ms =
          std::clamp(drawn(*f, seq, "late", [&] { return draw_delay_ms(*f); }), 0.0, 60'000.0);
      const auto ns = static_cast<std::uint64_t>(std::llround(ms * 1e6));
      r.delay_ns += ns;
      if (ns == 0)
        record(*f, FaultRecord{now, seq, f->spec, "late", ms, {}});  // nothing later: not applied
      else
        applied(*f, now, seq, "late", ms);
      continue;
    }
    if (r.status != I2cStatus::kOk) continue;  // nothing was read
    if (k == FaultKind::kStale) {
      if (std::none_of(messages.begin(), messages.end(),
                       [](const I2cMessage& m) { return m.is_read(); }))
        continue;  // nothing read: nothing can be stale
      // The first reply to a request inside the window is fresh; every later one repeats it.
      auto [it, first] = f->replies.try_emplace(key);
      if (first) {
        for (const I2cMessage& m : messages)
          if (m.is_read()) it->second.push_back(m.data);
      } else if (picks(*f, seq)) {
        std::size_t j = 0;
        for (I2cMessage& m : messages)
          if (m.is_read()) m.data = it->second[j++];
        applied(*f, now, seq, "stale reply");
      }
      continue;
    }
    if (k == FaultKind::kBitflip && picks(*f, seq)) {
      // Replaying: the logged bits (those beyond this reply's length are not there to flip).
      const ReplayEntry* log = f->replay != nullptr ? logged(*f, seq, {}) : nullptr;
      std::vector<std::uint32_t> bits;
      std::uint32_t bit = 0;
      for (I2cMessage& m : messages) {
        if (!m.is_read()) continue;
        for (std::uint8_t& b : m.data)
          for (int i = 7; i >= 0; --i, ++bit) {
            const bool flip = f->replay != nullptr
                                  ? log != nullptr && std::find(log->bits.begin(), log->bits.end(),
                                                                bit) != log->bits.end()
                                  : uniform(f->rng) < f->spec->bit_rate;
            if (!flip) continue;
            b = static_cast<std::uint8_t>(b ^ (1u << i));
            bits.push_back(bit);
          }
      }
      if (!bits.empty()) {
        std::string flipped;
        for (const std::uint32_t b : bits)
          flipped += fmt::format("{}{}", flipped.empty() ? "" : ",", b);
        const auto n = static_cast<double>(bits.size());
        applied(*f, now, seq, "bits " + flipped + " flipped", n, std::move(bits));
      }
    }
  }
  return r;
}

SimTime FaultInjector::edge_jitter(std::size_t device, SimTime nominal, std::uint64_t n,
                                   SimTime most) {
  for (const std::size_t i : device_faults_[device]) {
    State& f = faults_[i];
    if (f.spec->kind != FaultKind::kClockJitter || !in_window(f, nominal)) continue;
    const FaultSpec& s = *f.spec;
    if ((s.every_n != 0 || s.probability || s.burst) && !picks(f, n)) continue;
    // The law's draw less its offset: zero-mean, within ±3 jitter_ms (normal) or ±jitter_ms.
    const double limit = std::chrono::duration<double, std::milli>(most).count();
    const double ms = std::clamp(
        drawn(f, n, "edge moved", [&] { return draw_delay_ms(f) - s.delay.ms; }), -limit, limit);
    const auto ns = static_cast<std::int64_t>(std::llround(ms * 1e6));
    if (ns == 0) {
      record(f, FaultRecord{nominal, n, &s, "edge moved", ms, {}});  // moved nowhere: not applied
    } else {
      applied(f, nominal, n, "edge moved", ms);
    }
    return SimTime(ns);  // the first in declaration order decides
  }
  return SimTime{0};
}

int FaultInjector::sample_copies(std::size_t device, SimTime t, std::uint64_t n) {
  int copies = 1;
  bool decided = false;
  for (const std::size_t i : device_faults_[device]) {
    State& f = faults_[i];
    const FaultKind k = f.spec->kind;
    // What is lost or doubled: a dropout's samples, a counter's edges.
    const char* const stop = k == FaultKind::kDropout        ? "samples stop"
                             : k == FaultKind::kMissedCounts ? "counts stop"
                                                             : "counts doubled";
    const char* const resume = k == FaultKind::kDropout ? "samples resume" : "counts resume";
    const char* const one = k == FaultKind::kDropout        ? "sample dropped"
                            : k == FaultKind::kMissedCounts ? "count missed"
                                                            : "count doubled";
    if (!in_window(f, t)) {
      if (f.active) {
        f.active = false;
        record(f, FaultRecord{t, n, f.spec, resume, std::nullopt, {}});
      }
      continue;
    }
    // A sample or edge an earlier fault (in declaration order) took: this one changes nothing.
    if (decided) continue;
    const FaultSpec& s = *f.spec;
    const int mine = k == FaultKind::kSpuriousCounts ? 2 : 0;
    if (s.every_n != 0 || s.probability || s.burst) {
      // One by one: each the trigger picks.
      if (!picks(f, n)) continue;
      decided = true;
      copies = mine;
      applied(f, t, n, one);
      continue;
    }
    decided = true;
    copies = mine;
    if (!f.active) {
      f.active = true;
      applied(f, t, n, stop);
    } else {
      ++f.count.applied;
      f.count.last = t;
    }
  }
  return copies;
}

int FaultInjector::chain_of_wire(std::size_t wire) const {
  return wire < chain_of_wire_.size() ? chain_of_wire_[wire] : -1;
}

double FaultInjector::signal(int chain, SimTime now, double value) {
  Chain& c = chains_[static_cast<std::size_t>(chain)];
  c.live = false;
  const std::int64_t sample = c.per_instant ? now.count() : now.count() / step_ns_;
  for (const std::size_t i : c.faults) {
    value = apply_signal(faults_[i], now, value, sample);
    c.live = c.live || faults_[i].active;
  }
  // A continuous effect counts where it changed the value and no later fault on the chain threw
  // its output away (a stuck value, a clip that clipped): then it did nothing this step.
  bool overridden = false;
  for (auto it = c.faults.rbegin(); it != c.faults.rend(); ++it) {
    State& f = faults_[*it];
    // Once per sample (a plant step: the World may cut one at the instants something samples
    // it; or an AI pin's conversion).
    if (f.changed && !overridden && f.counted_step != sample) {
      f.counted_step = sample;
      if (f.count.applied++ == 0) f.count.first = now;
      f.count.last = now;
    }
    f.changed = false;
    overridden = overridden || f.overrides;
    f.overrides = false;
  }
  return value;
}

CallDelay FaultInjector::bridge_call(SimTime now, std::uint64_t seq, bool after_wait) {
  CallDelay d;
  for (const std::size_t i : loop_faults_) {
    State& f = faults_[i];
    const FaultKind k = f.spec->kind;
    if (!in_window(f, now) || (k != FaultKind::kCallCpu && !after_wait)) continue;
    if (!picks(f, seq)) continue;
    const char* effect = k == FaultKind::kWakeLatency ? "wake late" : "cpu";
    const double ms =
        std::clamp(drawn(f, seq, effect, [&] { return draw_delay_ms(f); }), 0.0, 60'000.0);
    const auto ns = static_cast<std::int64_t>(std::llround(ms * 1e6));
    if (ns == 0) {
      // A draw of 0 changed nothing: logged (a replay takes it from the log), not applied.
      record(f, FaultRecord{now, seq, f.spec, effect, ms, {}});
      continue;
    }
    (k == FaultKind::kWakeLatency ? d.before_ns : d.after_ns) += ns;
    applied(f, now, seq, effect, ms);
  }
  return d;
}

std::int64_t FaultInjector::delay_ns(State& f, SimTime now, std::int64_t sample,
                                     std::uint64_t seq) {
  const FaultSpec& s = *f.spec;
  if (s.ramp_to_ms) return to_ns(ramp_ms(f, now) * 1e-3);
  if (s.delay.shape == DelayDistribution::Shape::kConstant) return to_ns(s.delay_ms * 1e-3);
  // A new length each plant step, held over the instants the step is cut at; each one recorded.
  if (f.step_seen != sample) {
    f.step_seen = sample;
    f.step_value =
        std::clamp(drawn(f, seq, "delay", [&] { return draw_delay_ms(f); }), 0.0, 60'000.0);
    record(f, FaultRecord{now, seq, &s, "delay", f.step_value, {}});
  }
  return to_ns(f.step_value * 1e-3);
}

SimTime FaultInjector::next_deadline(SimTime now) {
  SimTime next = SimTime::max();
  for (State& f : faults_) {
    if (f.spec->kind != FaultKind::kTransportDelay || !f.held_source || now.count() >= f.until_ns)
      continue;
    // The length now (a ramp or a drawn length changes it: exact for a constant one).
    const FaultSpec& s = *f.spec;
    const double ms = s.ramp_to_ms ? ramp_ms(f, now)
                      : s.delay.shape != DelayDistribution::Shape::kConstant && f.step_seen >= 0
                          ? f.step_value
                          : s.delay_ms;
    const std::int64_t d = to_ns(ms * 1e-3);
    // The first change the line took in that is still to be delivered.
    const auto it = std::upper_bound(f.changes.begin(), f.changes.end(), now.count() - d);
    f.echo_at = f.proposed_cut;  // the World may be at it now, about to carry the wire there
    f.proposed_cut = -1;
    if (it == f.changes.end()) continue;
    f.proposed_cut = std::max(*it + d, f.from_ns);
    next = std::min(next, SimTime(f.proposed_cut));
  }
  return next;
}

bool FaultInjector::delivery_instant(std::int64_t t) const {
  // Any held delay's (two lines on two wheels would otherwise feed each other's cuts).
  return std::any_of(faults_.begin(), faults_.end(),
                     [t](const State& f) { return f.proposed_cut == t || f.echo_at == t; });
}

double FaultInjector::ramp_ms(const State& f, SimTime now) const {
  const FaultSpec& s = *f.spec;
  // Over the window as declared (from_s, for_s), even where the run ends before it does.
  const double at = static_cast<double>(now.count() - f.from_ns) /
                    static_cast<double>(std::max<std::int64_t>(1, f.ramp_ns));
  return s.delay_ms + (*s.ramp_to_ms - s.delay_ms) * std::clamp(at, 0.0, 1.0);
}

double FaultInjector::apply_signal(State& f, SimTime now, double v, std::int64_t sample) {
  const auto step_no = static_cast<std::uint64_t>(now.count() / step_ns_);
  // Several wires from one source: one effect per step, the same on each.
  if (f.cache_t == now.count() && f.cache_in == v) return f.cache_out;  // (counted once)
  f.cache_t = now.count();
  f.cache_in = v;
  const FaultSpec& s = *f.spec;
  double out = v;
  if (s.kind == FaultKind::kTransportDelay) {
    if (!f.held_source || f.history.empty() || f.history.back().second != v) {
      f.history.emplace_back(now.count(), v);
      // A change to deliver d later at an instant of its own, unless it came at an instant a
      // delivery made: a source that changes at every instant (a drive's volts) would otherwise
      // make a cut d after each cut, without end.
      if (f.held_source && !delivery_instant(now.count())) f.changes.push_back(now.count());
    }
    // Keep what the longest delay the law can give still reaches back to.
    const std::int64_t oldest = now.count() - f.max_delay_ns;
    while (f.history.size() > 2 && f.history[1].first <= oldest) f.history.pop_front();
    while (!f.changes.empty() && f.changes.front() < oldest) f.changes.pop_front();
    if (in_window(f, now)) {
      const std::int64_t back = now.count() - delay_ns(f, now, sample, step_no);
      // The first sample after now - d, and the one before it (before the first: the first).
      const auto after =
          std::upper_bound(f.history.begin(), f.history.end(), back,
                           [](std::int64_t b, const auto& e) { return b < e.first; });
      if (after == f.history.begin()) {
        out = f.history.front().second;
      } else {
        const auto& [t0, v0] = *(after - 1);
        out = v0;  // a device's output held its value; a plant output is interpolated
        if (!f.held_source && after != f.history.end() && back > t0) {
          const auto& [t1, v1] = *after;
          out = v0 + (v1 - v0) * static_cast<double>(back - t0) / static_cast<double>(t1 - t0);
        }
      }
    }
  }
  const bool active = in_window(f, now);
  if (!active) {
    if (f.active) {
      f.active = false;
      if (s.kind != FaultKind::kNoise && s.kind != FaultKind::kSpike)
        record(f, FaultRecord{now, step_no, &s, "off", std::nullopt, {}});
    }
    f.cache_out = v;
    return v;
  }
  const bool began = !f.active;
  f.active = true;
  switch (s.kind) {
    case FaultKind::kStuck:
      if (began) f.held = s.value.value_or(v);
      out = f.held;
      break;
    case FaultKind::kOffset:
      out = v + s.offset;
      break;
    case FaultKind::kScale:
      out = v * s.scale;
      break;
    case FaultKind::kClipped:
      out = std::clamp(v, s.min_v, s.max_v);
      break;
    case FaultKind::kNoise:
    case FaultKind::kSpike: {
      // One draw (or pick) per sample, held over every instant the World cuts a plant step at.
      if (f.step_seen != sample) {
        f.step_seen = sample;
        f.step_hit = false;
        if (s.kind == FaultKind::kSpike) {
          f.step_hit = picks(f, step_no);
          f.step_value = s.amplitude;
        } else if (!s.burst || picks(f, step_no)) {  // outside a burst: the signal as it is
          f.step_hit = true;
          f.step_value =
              drawn(f, step_no, "noise", [&] { return s.stddev * standard_normal(f.rng); });
        }
        if (f.step_hit)
          applied(f, now, step_no, s.kind == FaultKind::kSpike ? "spike" : "noise", f.step_value);
      }
      if (f.step_hit) out = v + f.step_value;
      break;
    }
    default:
      break;
  }
  if (s.kind != FaultKind::kNoise && s.kind != FaultKind::kSpike) {
    // Continuous effects: one record when they begin, one when they end. A step counts only if
    // it changed the value: a clip never reached, a value stuck where it already is, a delay
    // on a constant signal did nothing there.
    if (began) {
      const std::optional<double> shown =
          s.kind == FaultKind::kStuck            ? std::optional<double>(f.held)
          : s.kind == FaultKind::kOffset         ? std::optional<double>(s.offset)
          : s.kind == FaultKind::kScale          ? std::optional<double>(s.scale)
          : s.kind == FaultKind::kTransportDelay ? std::optional<double>(s.delay_ms)
                                                 : std::nullopt;
      record(f, FaultRecord{now, step_no, &s, "on", shown, {}});
    }
    f.changed = out != v;  // credited by signal(), unless a later fault overrides it
    f.overrides = s.kind == FaultKind::kStuck || (s.kind == FaultKind::kClipped && out != v);
  }
  f.cache_out = out;
  return out;
}

}  // namespace hil::emulator
