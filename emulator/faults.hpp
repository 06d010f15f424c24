// SPDX-License-Identifier: MIT
// The faults of a run (docs/faults.md): each draws from its own random stream (derived from the
// scenario's fault seed and the fault's name), acts on the I2C transfers or the wired signals it
// targets inside its window, and reports every effect it applied (faults.jsonl) and how often.
#pragma once

#include <algorithm>
#include <climits>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "emulator/event_sink.hpp"
#include "emulator/i2c_bus.hpp"
#include "emulator/scenario.hpp"

namespace hil::emulator {

/// One effect a fault applied.
struct FaultRecord {
  SimTime time{0};
  /// Bus faults: the World's transfer number (1-based); signal faults: the plant step number;
  /// device faults: the device's sample clock count (from 0).
  std::uint64_t seq = 0;
  const FaultSpec* fault = nullptr;
  std::string effect;  ///< "address NACK (EREMOTEIO)", "2.5 ms late", "on", "off", "draw", ...
  std::optional<double> value;      ///< the drawn or applied value, if there is one
  std::vector<std::uint32_t> bits;  ///< bitflip: the reply bits flipped (0 = the first byte's MSB)
};

/// The faults.jsonl line of a record (without its newline): t, seq, fault, target, kind, effect,
/// and value and bits where it has them. t is divided, not multiplied, by 1e9: the nearest
/// double to the decimal time (3.201075, not 3.2010750000000003).
std::string fault_record_line(const FaultRecord& r);

/// One line of a faults.jsonl being replayed (`hil run --replay-faults`).
struct ReplayEntry {
  std::size_t line = 0;  ///< in the file, 1-based
  double t = 0.0;        ///< engine time, s
  std::uint64_t seq = 0;
  std::string effect;
  std::optional<double> value;
  std::vector<std::uint32_t> bits;
};
/// A faults.jsonl read for replay: per declared fault (index in Scenario::faults), its effects in
/// the order the run that wrote the file applied them.
struct FaultReplay {
  std::string file;  ///< as the user named it, for messages
  std::size_t lines = 0;
  std::vector<std::deque<ReplayEntry>> per_fault;
};
/// Reads `text`, a run's faults.jsonl named `file` in messages, against `scenario`'s faults.
/// Throws ScenarioError naming the file and line: not JSON, a field missing, of the wrong type or
/// out of the kind's range, a fault the scenario does not declare, or one whose target or kind
/// differ from the declaration.
FaultReplay parse_fault_replay(std::string_view text, const std::string& file,
                               const Scenario& scenario);
/// The same for the file at `path` (read once).
FaultReplay read_fault_replay(const std::filesystem::path& path, const Scenario& scenario);

/// How a replay went: every logged effect happened, in order, and nothing else did; or where the
/// run first differed from the log (the run is then invalid: it did not replay what was asked).
struct ReplayStatus {
  std::string file;
  std::size_t lines = 0, matched = 0;
  std::string diverged;  ///< empty: no difference so far
};

/// How often a fault took effect.
struct FaultCount {
  std::uint64_t applied = 0;
  SimTime first{-1}, last{-1};
  SimTime opened{-1};  ///< after_event: when its event came (-1: not yet)
};

/// An I2C target of a fault: a bus, an address on it, a register range of that address.
struct BusTarget {
  std::uint8_t bus = 0;
  std::optional<std::uint8_t> address;
  std::optional<std::pair<std::uint8_t, std::uint8_t>> registers;  ///< first..last, inclusive
};
/// Parses "i2c-N", "i2c-N/0xAA", "i2c-N/0xAA/0xRR" or "i2c-N/0xAA/0xRR..0xSS"; std::nullopt if
/// the text is none of them.
std::optional<BusTarget> parse_bus_target(std::string_view text);

/// The wires (indices in Scenario::wires) a signal fault acts on: those from its target if it is a
/// plant or device output, the one into it if it is an input. `scenario` must have its wires
/// resolved.
std::vector<std::size_t> fault_wires(const Scenario& scenario, const FaultSpec& fault);

/// Checks every fault's target against the resolved rig: the bus is declared, a device answers at
/// the address, the signal is on a wire. Throws ScenarioError naming the fault's `target` key.
void check_fault_targets(const Scenario& scenario);

/// How a bridge call is late by the loop faults (docs/faults.md "Kinds on the controller loop"):
/// the controller wakes `before_ns` late (the call is served then), and the call returns
/// `after_ns` after it was served (CPU the controller spends).
struct CallDelay {
  std::int64_t before_ns = 0, after_ns = 0;
};

class FaultInjector {
 public:
  /// `replay`: take every random decision and draw from it instead of the faults' streams, and
  /// check that every effect applied is the next one it logged for that fault.
  explicit FaultInjector(const Scenario& scenario, std::optional<FaultReplay> replay = {});
  [[nodiscard]] bool empty() const { return faults_.empty(); }
  /// Whether a bus fault can act on a transfer on `bus` at `now` (false: the World hands the
  /// transfer to the bus directly, so idle faults cost one comparison).
  [[nodiscard]] bool touches_bus(std::uint8_t bus, SimTime now) const {
    return now.count() >= bus_from_ns_ && now.count() < bus_until_ns_ &&
           std::find(buses_with_faults_.begin(), buses_with_faults_.end(), bus) !=
               buses_with_faults_.end();
  }

  /// One transfer on `bus` (number `number`) at `now`, the World's `seq`-th, with the bus
  /// faults that match it applied.
  TransferResult transfer(I2cBus& bus, std::uint8_t number,
                          std::span<protocol::I2cMessage> messages, SimTime now, std::uint64_t seq);

  /// The signal faults on wire `wire` (index in Scenario::wires), as a chain id; -1 if none.
  [[nodiscard]] int chain_of_wire(std::size_t wire) const;
  /// Whether chain `chain` can change a value at `now` (false: signal() would return it as is;
  /// the World skips the call, so idle faults cost one comparison per wire and step).
  [[nodiscard]] bool touches(int chain, SimTime now) const {
    const Chain& c = chains_[static_cast<std::size_t>(chain)];
    return c.live || (now.count() >= c.from_ns && now.count() < c.until_ns);
  }
  /// `value` on a wire with chain `chain` at `now` (a plant step, or an instant the World cuts
  /// one at), the chain's faults applied in declaration order.
  double signal(int chain, SimTime now, double value);
  /// Whether any fault acts on the controller loop (the engine asks bridge_call at each call).
  [[nodiscard]] bool has_loop_faults() const { return !loop_faults_.empty(); }
  /// The loop faults at one bridge call at `now`, the World's `seq`-th; `after_wait`: the first
  /// call since the controller's clock moved by a wait (a sleep, a timer, a DAQmx wait).
  CallDelay bridge_call(SimTime now, std::uint64_t seq, bool after_wait);
  /// The next instant after `now` at which a transport delay on a device's output changes what it
  /// delivers (a change the line took in, d later), or SimTime::max(): the World integrates the
  /// plant to it, so a delayed step arrives exactly d late.
  SimTime next_deadline(SimTime now);

  /// The devices that device faults (dropout) act on, and the counters that missed_counts act on
  /// ("Dev1/ctr0"), in the order of their first fault: the World hands each one a gate that calls
  /// sample_copies(index, ...).
  [[nodiscard]] const std::vector<std::string>& fault_devices() const { return device_names_; }
  /// The AI pins and AO outputs that DAQ-channel faults act on, each with its chain (signal()).
  [[nodiscard]] const std::vector<std::pair<DaqTarget, int>>& daq_chains() const {
    return daq_chains_;
  }
  /// How many times device `device` (index in fault_devices()) takes its `n`-th sample (from 0)
  /// at `t`, or a counter sees its `n`-th edge: 1, 0 (dropped, missed) or 2 (a spurious count).
  int sample_copies(std::size_t device, SimTime t, std::uint64_t n);
  /// How far the `n`-th sample-clock edge (from 0) of board `device` (index in fault_devices()),
  /// due at `nominal`, moves (clock_jitter): within ±`most`, 0 outside every window.
  SimTime edge_jitter(std::size_t device, SimTime nominal, std::uint64_t n, SimTime most);
  /// An event of kind `kind` at `now`: opens the windows of the faults waiting for it (after_event;
  /// only its first occurrence counts).
  void on_event(std::string_view kind, SimTime now);

  /// Called for every applied effect; first with those applied before it was set (the World's
  /// first sample at t = 0, taken while it is built).
  void on_record(std::function<void(const FaultRecord&)> fn);
  [[nodiscard]] const FaultCount& count(std::size_t fault) const { return faults_[fault].count; }
  [[nodiscard]] std::size_t size() const { return faults_.size(); }
  [[nodiscard]] const FaultSpec& spec(std::size_t fault) const { return *faults_[fault].spec; }
  /// The replay's state so far (logged effects not yet applied count as a difference); nullopt if
  /// the run does not replay a log.
  [[nodiscard]] std::optional<ReplayStatus> replay_status() const;

 private:
  struct State {
    const FaultSpec* spec = nullptr;
    std::mt19937_64 rng;
    std::int64_t from_ns = 0, until_ns = 0;  ///< the window [from, until)
    std::uint64_t matches = 0;               ///< matches inside the window
    FaultCount count;
    BusTarget bus;  ///< bus faults
    // stale: the first reply to each request inside the window (key: address, written bytes,
    // read lengths)
    std::map<std::string, std::vector<std::vector<std::uint8_t>>> replies;
    // signal faults
    bool active = false;
    double held = 0.0;                                    ///< stuck: the value held
    std::deque<std::pair<std::int64_t, double>> history;  ///< delay: (t ns, value)
    std::int64_t cache_t = -1;
    double cache_in = 0.0, cache_out = 0.0;
    std::deque<ReplayEntry>* replay = nullptr;  ///< replaying: the effects still to come
    bool in_burst = false;                      ///< burst trigger: the chain's state
    bool changed = false, overrides = false;    ///< this step: changed its input, discarded it
    std::array<double, 2> latent{};             ///< correlated delays: the AR(1) states
    bool latent_started = false;
    std::vector<int> chains;  ///< signal faults: the chains it is on
    /// The sample (Chain::per_instant) of the last noise draw / spike pick, and its result.
    std::int64_t step_seen = -1;
    bool step_hit = false;
    double step_value = 0.0;
    std::int64_t counted_step = -1;  ///< continuous effects: the last step credited
    /// delay on a wire from a device: the source is piecewise constant (it changes at instants:
    /// a write, a device's tick), so the line keeps its changes and delivers each exactly d late;
    /// from the plant it is continuous, and the line interpolates between its samples.
    bool held_source = false;
    std::int64_t max_delay_ns = 0;  ///< delay: the longest its law gives (the line keeps that much)
    std::int64_t ramp_ns = 0;       ///< delay ramp: for_s as declared (not cut at the run's end)
    std::deque<std::int64_t> changes;  ///< held delay: the instants of changes still to deliver
    std::int64_t proposed_cut = -1;    ///< held delay: the delivery instant last asked of the World
    std::int64_t echo_at = -1;         ///< held delay: the one asked before it
  };
  [[nodiscard]] bool in_window(const State& f, SimTime now) const {
    return now.count() >= f.from_ns && now.count() < f.until_ns;
  }
  /// A match inside the window (the `seq`-th transfer or plant step): whether the trigger picks
  /// it (counts it; draws if probabilistic, or reads the replayed log).
  bool picks(State& f, std::uint64_t seq);
  /// Replaying: the logged effect of `f` at `seq` with this effect text, if it is the next one.
  const ReplayEntry* logged(const State& f, std::uint64_t seq, std::string_view effect) const;
  /// A delay from f's distribution (correlated draws through its latent AR(1) states).
  double draw_delay_ms(State& f);
  /// A draw of `f` at `seq`: `draw()` from its stream, or the logged value when replaying.
  double drawn(State& f, std::uint64_t seq, std::string_view effect,
               const std::function<double()>& draw);
  void applied(State& f, SimTime now, std::uint64_t seq, std::string effect,
               std::optional<double> value = std::nullopt, std::vector<std::uint32_t> bits = {});
  /// `sample`: what one noise draw or spike pick holds for (the plant step, or the instant).
  double apply_signal(State& f, SimTime now, double v, std::int64_t sample);
  /// Whether `t` is an instant a held delay asked the World to cut at (a change there is the
  /// delivery's echo, not one to deliver again).
  [[nodiscard]] bool delivery_instant(std::int64_t t) const;
  /// A delay ramp's length at `now`, ms.
  [[nodiscard]] double ramp_ms(const State& f, SimTime now) const;
  /// A transport delay's length at `now` (constant, a ramp, or this sample's draw), ns.
  std::int64_t delay_ns(State& f, SimTime now, std::int64_t sample, std::uint64_t seq);

  /// The signal faults on one wire, and when any of them can act: from the earliest window start
  /// (a delay line records always) to the latest end, or while one is active.
  struct Chain {
    std::vector<std::size_t> faults;
    std::int64_t from_ns = INT64_MAX, until_ns = INT64_MIN;
    bool live = false;
    /// An AI pin's chain: every conversion is a sample of its own (a noise draw each), where a
    /// wire's faults act once per plant step however many instants the World cuts the step at.
    bool per_instant = false;
  };
  std::vector<State> faults_;
  std::vector<State*> bus_faults_;        ///< in declaration order
  std::vector<std::size_t> loop_faults_;  ///< faults on the controller loop, in declaration order
  std::vector<State*> after_;             ///< scratch: the faults that act on a transfer's outcome
  std::int64_t step_ns_ = 1;              ///< the plant step: a signal record's seq is now / step
  std::int64_t end_ns_ = INT64_MAX;       ///< the run's duration: nothing acts from then on
  std::vector<Chain> chains_;
  std::vector<int> chain_of_wire_;
  std::vector<std::string> device_names_;
  std::vector<std::pair<DaqTarget, int>> daq_chains_;
  std::vector<std::vector<std::size_t>> device_faults_;  ///< per fault_devices() entry
  std::vector<std::uint8_t> buses_with_faults_;
  std::int64_t bus_from_ns_ = INT64_MAX, bus_until_ns_ = INT64_MIN;  ///< all bus faults' windows
  std::function<void(const FaultRecord&)> listener_;
  static constexpr std::size_t kMaxUnheard = 4096;
  std::vector<FaultRecord> unheard_;  ///< records made before the first listener (at most 4096)
  bool heard_ = false;                ///< a listener was set once: later records without one drop
  std::optional<FaultReplay> replay_;
  ReplayStatus replay_status_;
  bool replay_times_ = false;  ///< virtual time: a replayed effect must come at its logged t too
  /// Compares a record with the next logged effect of its fault (replaying), then hands it on.
  void record(State& f, FaultRecord r);
};

}  // namespace hil::emulator
