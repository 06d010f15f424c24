// SPDX-License-Identifier: MIT
// A scenario's faults as its file declares them ([faults], [[fault]]): what is hit, how, when.
// The exact semantics of every kind, target and trigger are in docs/faults.md; the runtime is
// emulator/faults.hpp.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace hil::emulator {

class Options;

/// What a fault does. Bus kinds act on an I2C transfer; signal kinds on a plant or device signal
/// as it passes along the scenario's wires, once per plant step; device kinds on a device's own
/// sample clock.
enum class FaultKind : std::uint8_t {
  // bus
  kNackAddress,      ///< the address byte of the first message to the target is not acknowledged
  kNackData,         ///< data byte `byte` of the first write to the target is not acknowledged
  kTimeout,          ///< the adapter gives up at the first message to the target
  kArbitrationLost,  ///< another master wins the bus at the first message to the target
  kBusDelay,         ///< the transfer completes `delay` late (the caller blocks)
  kBitflip,          ///< each bit of the reply flips with probability `bit_rate`
  kStale,            ///< the reply repeats the previous reply to the same request
  // signal
  kStuck,           ///< the signal holds `value` (or its value when the fault began)
  kOffset,          ///< signal + `offset`
  kScale,           ///< signal × `scale`
  kNoise,           ///< signal + white noise of `stddev`, a new draw each plant step
  kSpike,           ///< signal + `amplitude` at the steps the trigger picks
  kTransportDelay,  ///< the signal as it was `delay_ms` earlier (a delay line)
  // device
  kDropout,      ///< the device takes no new samples: data-ready stays clear, registers hold
  kClockJitter,  ///< a DAQ board's buffered sample-clock edges each move by a drawn time (±)
  // DAQ channel (besides the signal kinds on AI and AO)
  kClipped,         ///< an AO output limited to [min_v, max_v]
  kMissedCounts,    ///< a counter misses the quadrature edges the trigger picks
  kSpuriousCounts,  ///< a counter counts the edges the trigger picks twice
  // the controller loop ("loop"): at its bridge calls
  kCallCpu,      ///< a call returns a drawn time late (extra CPU per bridge call)
  kLoopCpu,      ///< the first call after a wait returns a drawn time late (extra CPU per loop)
  kWakeLatency,  ///< the controller wakes a drawn time late (its first call after a wait is then)
};

/// What a fault's target names: an I2C bus, address or register range ("i2c-1/0x68"); a plant or
/// device signal on a wire ("plant.x", "imu.gyro_y_radps"); a device ("imu"); a DAQ channel
/// ("Dev1/ai0"); or the controller loop ("loop").
enum class FaultTarget : std::uint8_t { kBus, kSignal, kDevice, kDaq, kController };

/// A DAQ channel target: "Dev1/ai3", "Dev1/ao0", "Dev1/ctr1".
struct DaqTarget {
  std::string board;
  enum class Type : std::uint8_t { kAi, kAo, kCounter } type = Type::kAi;
  int index = 0;
};
/// std::nullopt if `text` is not BOARD/aiN, BOARD/aoN or BOARD/ctrN (N decimal, no leading 0).
std::optional<DaqTarget> parse_daq_target(std::string_view text);

/// A kind as a scenario names it, what it acts on and one line of doc (docs/faults.md).
struct FaultKindInfo {
  FaultKind kind;
  std::string_view name;
  FaultTarget target;  ///< what it acts on
  std::string_view doc;
};
/// Every kind. "delay" names two: kBusDelay on a bus target, kTransportDelay on a signal.
inline constexpr std::array<FaultKindInfo, 21> kFaultKinds{{
    {FaultKind::kNackAddress, "nack_address", FaultTarget::kBus,
     "the address byte is not acknowledged"},
    {FaultKind::kNackData, "nack_data", FaultTarget::kBus,
     "data byte `byte` of a write is not acknowledged"},
    {FaultKind::kTimeout, "timeout", FaultTarget::kBus,
     "the adapter gives up; the caller waits its fd's I2C_TIMEOUT"},
    {FaultKind::kArbitrationLost, "arbitration_lost", FaultTarget::kBus,
     "another master wins the bus"},
    {FaultKind::kBusDelay, "delay", FaultTarget::kBus,
     "the transfer completes late (the caller blocks)"},
    {FaultKind::kBitflip, "bitflip", FaultTarget::kBus,
     "reply bits flip, each with probability bit_rate"},
    {FaultKind::kStale, "stale", FaultTarget::kBus,
     "the reply repeats the previous one to the same request"},
    {FaultKind::kStuck, "stuck", FaultTarget::kSignal,
     "holds `value`, or the value when the fault began"},
    {FaultKind::kOffset, "offset", FaultTarget::kSignal, "adds `offset`"},
    {FaultKind::kScale, "scale", FaultTarget::kSignal, "multiplies by `scale`"},
    {FaultKind::kNoise, "noise", FaultTarget::kSignal,
     "adds white noise of `stddev` (a draw per plant step)"},
    {FaultKind::kSpike, "spike", FaultTarget::kSignal,
     "adds `amplitude` at the plant steps the trigger picks"},
    {FaultKind::kTransportDelay, "delay", FaultTarget::kSignal,
     "the value `delay_ms` earlier (a delay line)"},
    {FaultKind::kDropout, "dropout", FaultTarget::kDevice,
     "no new samples: data-ready stays clear, the FIFO stops, registers hold"},
    {FaultKind::kClockJitter, "clock_jitter", FaultTarget::kDevice,
     "each edge of a buffered acquisition's sample clock moves by a drawn time, early or late"},
    {FaultKind::kClipped, "clipped", FaultTarget::kDaq, "an AO output held within [min_v, max_v]"},
    {FaultKind::kMissedCounts, "missed_counts", FaultTarget::kDaq,
     "the counter misses the encoder edges the trigger picks"},
    {FaultKind::kSpuriousCounts, "spurious_counts", FaultTarget::kDaq,
     "the counter counts the encoder edges the trigger picks twice"},
    {FaultKind::kCallCpu, "call_cpu", FaultTarget::kController,
     "each bridge call the trigger picks costs a drawn extra time (CPU per call)"},
    {FaultKind::kLoopCpu, "loop_cpu", FaultTarget::kController,
     "the first bridge call after each wait costs a drawn extra time (CPU per loop)"},
    {FaultKind::kWakeLatency, "wake_latency", FaultTarget::kController,
     "the controller wakes from each wait a drawn time late (loop jitter; virtual time)"},
}};
/// Whether a kind draws a delay from a DelayDistribution (delay_ms, distribution, jitter_ms, …).
constexpr bool draws_delay(FaultKind k) {
  return k == FaultKind::kBusDelay || k == FaultKind::kCallCpu || k == FaultKind::kLoopCpu ||
         k == FaultKind::kWakeLatency;
}

/// A delay's distribution (docs/faults.md "Delay distributions"). Each draw is the quantile of
/// one or two uniform variates u in (0, 1):
/// - "constant": ms;
/// - "uniform": ms − jitter + 2 jitter u (jitter ≤ ms);
/// - "normal": mean ms, standard deviation jitter, truncated to [max(0, ms − 3 jitter),
///   ms + 3 jitter] (the quantile of the truncated law, not a clamp);
/// - "pareto": Pareto type I of mean ms and standard deviation jitter (shape
///   α = 1 + √(1 + (ms/jitter)²) > 2, minimum ms (α − 1)/α): a heavy right tail;
/// - "paretonormal": ms + jitter (3 P + N)/√10, P a standardised Pareto of shape 3 and N a standard
///   normal, each from its own variate; negative values are 0;
/// - "empirical": the sample quantile of `samples_ms`, interpolated linearly between the sorted
///   samples (u = 0 the smallest, u = 1 the largest).
/// With `correlation` ρ > 0 each variate is Φ(g) of a latent AR(1) g_k = ρ g_{k−1} + √(1 − ρ²) n_k:
/// the draws keep their distribution and successive draws are correlated.
struct DelayDistribution {
  enum class Shape : std::uint8_t {
    kConstant,
    kUniform,
    kNormal,
    kPareto,
    kParetoNormal,
    kEmpirical
  } shape = Shape::kConstant;
  double ms = 0.0, jitter_ms = 0.0;
  double correlation = 0.0;
  std::vector<double> samples_ms;  ///< empirical: sorted ascending
};

/// The longest a transport delay fault's length gets (its ramp's end, its law's top; 60 s for a
/// Pareto tail), ms.
double longest_delay_ms(const struct FaultSpec& f);
/// The delay a distribution gives for the variates `u1` (and `u2`, for "paretonormal"), in ms.
double delay_quantile(const DelayDistribution& d, double u1, double u2);
/// The standard normal CDF Φ.
double normal_cdf(double x);

/// A Gilbert–Elliott trigger: a two-state chain advanced at each match inside the window. It
/// starts outside a burst; at a match it enters one with probability `enter` or, inside one,
/// leaves with probability `leave`; the match is then picked with probability `in_burst` (inside)
/// or `outside`. Mean burst length 1/leave matches; share of matches in bursts enter/(enter+leave).
struct BurstTrigger {
  double enter = 0.0, leave = 0.0, in_burst = 1.0, outside = 0.0;
};

/// One [[fault]] entry.
struct FaultSpec {
  std::string name;
  std::string target;  ///< "i2c-1", "i2c-1/0x68", "i2c-1/0x68/0x3b..0x48", "plant.x", "imu.port"
  std::string kind_name;
  FaultKind kind = FaultKind::kNackAddress;  ///< from kind_name and the target's class
  FaultTarget target_class = FaultTarget::kBus;
  bool on_bus = false;  ///< target_class == kBus: an I2C bus, address or register range
  // When: the window [from_s, from_s + for_s), then at most one of these within it.
  double from_s = 0.0, for_s = 1e300;
  std::uint64_t at_transfer = 0;  ///< bus: only the n-th matching transfer (1-based; 0: not given)
  std::uint64_t every_n = 0;      ///< every n-th match (0: not given)
  std::optional<double> probability;  ///< each match (transfer, plant step, sample) with this
  std::optional<BurstTrigger> burst;  ///< matches picked in Gilbert–Elliott bursts
  /// The window opens `from_s` after the first event of this kind (from any source); "" = from
  /// engine time 0.
  std::string after_event;
  bool optional = false;  ///< a fault that never took effect does not void the run
  // What: the kind's parameters.
  std::uint32_t byte = 1;                ///< nack_data: the data byte refused (1-based)
  DelayDistribution delay;               ///< delay (bus)
  double delay_ms = 0.0;                 ///< delay (signal): its length (the median if empirical)
  std::optional<double> ramp_to_ms;      ///< delay (signal): the length at the window's end
  double bit_rate = 0.0;                 ///< bitflip
  std::optional<double> value;           ///< stuck
  double offset = 0.0, scale = 1.0;      ///< offset, scale
  double stddev = 0.0, amplitude = 0.0;  ///< noise, spike
  double min_v = -1e300, max_v = 1e300;  ///< clipped
  // Where the file says it.
  std::string where, target_where, kind_where;
};

/// Reads one [[fault]] table: the target's class (a bus target starts with "i2c-", a signal is
/// "plant.NAME" or "DEVICE.PORT", a device is its name) picks the kind; only the keys of that
/// kind and its triggers are accepted. Whether the bus, address or signal exists is checked by
/// resolve_scenario. Throws ScenarioError naming the key.
FaultSpec read_fault(Options& o, std::string where);

}  // namespace hil::emulator
