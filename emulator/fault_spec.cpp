// SPDX-License-Identifier: MIT
#include "emulator/fault_spec.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include <fmt/format.h>

#include "emulator/scenario.hpp"

namespace hil::emulator {
namespace {

/// The kinds' names for one class of target, for messages.
std::vector<std::string> kind_names(FaultTarget target) {
  std::vector<std::string> out;
  for (const FaultKindInfo& k : kFaultKinds)
    if (k.target == target) out.emplace_back(k.name);
  return out;
}

std::string_view class_name(FaultTarget t) {
  switch (t) {
    case FaultTarget::kBus:
      return "an I2C target";
    case FaultTarget::kSignal:
      return "a signal";
    case FaultTarget::kDevice:
      return "a device";
    case FaultTarget::kDaq:
      return "a DAQ channel";
    case FaultTarget::kController:
      return "the controller loop";
  }
  return "?";
}

/// The kinds a DAQ channel of this type takes: the signal kinds an AI pin or an AO output can
/// carry, and the channel's own.
std::vector<std::string_view> daq_kinds(DaqTarget::Type t) {
  switch (t) {
    case DaqTarget::Type::kAi:
      return {"offset", "scale", "noise", "stuck", "spike"};
    case DaqTarget::Type::kAo:
      return {"stuck", "offset", "scale", "clipped"};
    case DaqTarget::Type::kCounter:
      return {"missed_counts", "spurious_counts"};
  }
  return {};
}

std::string_view type_name(DaqTarget::Type t) {
  return t == DaqTarget::Type::kAi   ? "an AI channel"
         : t == DaqTarget::Type::kAo ? "an AO channel"
                                     : "a counter";
}

/// Its inverse: Abramowitz & Stegun 26.2.23 (|error| < 4.5e-4) as a start, then Halley steps on
/// the CDF to full double precision.
double normal_quantile(double p) {
  p = std::clamp(p, 1e-300, 1.0 - 1e-16);
  const double q = std::min(p, 1.0 - p);
  const double t = std::sqrt(-2.0 * std::log(q));
  double x = t - (2.515517 + 0.802853 * t + 0.010328 * t * t) /
                     (1.0 + 1.432788 * t + 0.189269 * t * t + 0.001308 * t * t * t);
  if (p < 0.5) x = -x;
  for (int i = 0; i < 3; ++i) {
    const double e = normal_cdf(x) - p;
    const double u = e * std::sqrt(2.0 * std::numbers::pi) * std::exp(x * x / 2.0);
    x -= u / (1.0 + x * u / 2.0);
  }
  return x;
}

}  // namespace

std::optional<DaqTarget> parse_daq_target(std::string_view text) {
  const auto slash = text.find('/');
  if (slash == std::string_view::npos || slash == 0) return std::nullopt;
  DaqTarget t;
  t.board = std::string(text.substr(0, slash));
  std::string_view ch = text.substr(slash + 1);
  if (ch.starts_with("ctr")) {
    t.type = DaqTarget::Type::kCounter;
    ch.remove_prefix(3);
  } else if (ch.starts_with("ai") || ch.starts_with("ao")) {
    t.type = ch[1] == 'i' ? DaqTarget::Type::kAi : DaqTarget::Type::kAo;
    ch.remove_prefix(2);
  } else {
    return std::nullopt;
  }
  if (ch.empty() || ch.size() > 3 || (ch.size() > 1 && ch[0] == '0')) return std::nullopt;
  int n = 0;
  for (const char c : ch) {
    if (c < '0' || c > '9') return std::nullopt;
    n = n * 10 + (c - '0');
  }
  t.index = n;
  return t;
}

double normal_cdf(double x) { return 0.5 * std::erfc(-x / std::numbers::sqrt2); }

double longest_delay_ms(const FaultSpec& f) {
  using Shape = DelayDistribution::Shape;
  const DelayDistribution& d = f.delay;
  const double ms = f.ramp_to_ms                   ? std::max(f.delay_ms, *f.ramp_to_ms)
                    : d.shape == Shape::kConstant  ? f.delay_ms
                    : d.shape == Shape::kUniform   ? d.ms + d.jitter_ms
                    : d.shape == Shape::kNormal    ? d.ms + 3.0 * d.jitter_ms
                    : d.shape == Shape::kEmpirical ? d.samples_ms.back()
                                                   : 60'000.0;  // a Pareto tail
  return std::min(ms, 60'000.0);
}

double delay_quantile(const DelayDistribution& d, double u1, double u2) {
  using Shape = DelayDistribution::Shape;
  const double ms = d.ms, j = d.jitter_ms;
  switch (d.shape) {
    case Shape::kConstant:
      return ms;
    case Shape::kUniform:
      return ms - j + 2.0 * j * u1;
    case Shape::kNormal: {
      if (j == 0.0) return ms;
      const double lo = std::max(0.0, ms - 3.0 * j), hi = ms + 3.0 * j;
      const double pa = normal_cdf((lo - ms) / j), pb = normal_cdf((hi - ms) / j);
      return std::clamp(ms + j * normal_quantile(pa + u1 * (pb - pa)), lo, hi);
    }
    case Shape::kPareto: {
      const double r = ms / j;
      const double alpha = 1.0 + std::sqrt(1.0 + r * r);
      const double xm = ms * (alpha - 1.0) / alpha;
      return std::min(60'000.0, xm * std::pow(1.0 - std::min(u1, 1.0 - 1e-16), -1.0 / alpha));
    }
    case Shape::kParetoNormal: {
      // Pareto of shape 3 and minimum 1: mean 3/2, standard deviation √3/2.
      const double p = std::pow(1.0 - std::min(u1, 1.0 - 1e-16), -1.0 / 3.0);
      const double ps = (p - 1.5) / (std::sqrt(3.0) / 2.0);
      const double x = ms + j * (3.0 * ps + normal_quantile(u2)) / std::sqrt(10.0);
      return std::clamp(x, 0.0, 60'000.0);
    }
    case Shape::kEmpirical: {
      const std::vector<double>& v = d.samples_ms;
      const double at = std::clamp(u1, 0.0, 1.0) * static_cast<double>(v.size() - 1);
      const auto i = std::min(static_cast<std::size_t>(at), v.size() - 2);
      return v[i] + (v[i + 1] - v[i]) * (at - static_cast<double>(i));
    }
  }
  return ms;
}

FaultSpec read_fault(Options& o, std::string where) {
  FaultSpec f;
  f.where = std::move(where);
  f.name = o.string("name", "");
  if (f.name.empty())
    o.fail("name", "every fault needs a name (its random stream derives from it)");
  f.target = o.string("target", "");
  f.target_where = o.where("target");
  if (f.target.empty())
    o.fail("target",
           "every fault needs a target: \"i2c-N\", \"i2c-N/0xAA\", \"i2c-N/0xAA/0xRR[..0xSS]\", "
           "\"plant.SIGNAL\", \"DEVICE.PORT\", \"DEVICE\", \"BOARD/aiN\" (a DAQ channel) or "
           "\"loop\" (the controller)");
  f.on_bus = f.target.starts_with("i2c-");
  f.target_class = f.on_bus                                  ? FaultTarget::kBus
                   : f.target == "loop"                      ? FaultTarget::kController
                   : f.target.find('/') != std::string::npos ? FaultTarget::kDaq
                   : f.target.find('.') != std::string::npos ? FaultTarget::kSignal
                                                             : FaultTarget::kDevice;
  std::optional<DaqTarget> daq;
  if (f.target_class == FaultTarget::kDaq) {
    daq = parse_daq_target(f.target);
    if (!daq)
      o.fail("target", fmt::format("\"{}\": a DAQ channel is \"BOARD/aiN\", \"BOARD/aoN\" or "
                                   "\"BOARD/ctrN\" (\"Dev1/ai0\"); an I2C target starts with "
                                   "\"i2c-N/\"",
                                   f.target));
  }
  f.kind_name = o.string("kind", "");
  f.kind_where = o.where("kind");
  const auto kind = std::find_if(kFaultKinds.begin(), kFaultKinds.end(), [&](const auto& k) {
    if (k.name != f.kind_name) return false;
    if (!daq) return k.target == f.target_class;
    const auto ok = daq_kinds(daq->type);
    return (k.target == FaultTarget::kDaq || k.target == FaultTarget::kSignal) &&
           std::find(ok.begin(), ok.end(), k.name) != ok.end();
  });
  if (kind == kFaultKinds.end() && daq) {
    std::vector<std::string> ok;
    for (const auto k : daq_kinds(daq->type)) ok.emplace_back(k);
    o.fail("kind", fmt::format("\"{}\" does not act on {} (\"{}\"){}; kinds on one: {}",
                               f.kind_name, type_name(daq->type), f.target,
                               did_you_mean(f.kind_name, ok), name_list(ok)));
  }
  if (kind == kFaultKinds.end()) {
    const auto here = kind_names(f.target_class);
    const auto other = std::find_if(kFaultKinds.begin(), kFaultKinds.end(),
                                    [&](const auto& k) { return k.name == f.kind_name; });
    o.fail("kind", fmt::format("\"{}\" {}; kinds on {}: {}", f.kind_name,
                               other != kFaultKinds.end()
                                   ? fmt::format("acts on {}, not on \"{}\"",
                                                 class_name(other->target), f.target)
                                   : "is not a fault kind" + did_you_mean(f.kind_name, here),
                               class_name(f.target_class), name_list(here)));
  }
  f.kind = kind->kind;

  // When.
  f.from_s = o.number("from_s", 0.0, 0.0, 1e9);
  if (o.has("for_s")) f.for_s = o.number("for_s", 0.0, 1e-9, 1e9);
  f.optional = o.boolean("optional", false);
  if (o.has("after_event")) {  // (only if given: the resolved record has no empty one)
    f.after_event = o.string("after_event", "");  // checked at resolve: something must emit it
    if (f.after_event.empty())
      o.fail("after_event", "expected an event kind (\"wake\", \"fell\", ...)");
  }
  const bool calls = f.target_class == FaultTarget::kController;  // its matches: bridge calls
  const bool picks = f.on_bus || calls || f.kind == FaultKind::kSpike ||
                     f.kind == FaultKind::kDropout || f.kind == FaultKind::kMissedCounts ||
                     f.kind == FaultKind::kSpuriousCounts || f.kind == FaultKind::kClockJitter;
  const bool bursts = picks || f.kind == FaultKind::kNoise;  // noise in bursts
  int triggers = 0;
  if (o.has("at_transfer")) {
    if (!f.on_bus && !calls)
      o.fail("at_transfer",
             "at_transfer counts I2C transfers (a bus fault) or bridge calls (a loop fault)");
    f.at_transfer = static_cast<std::uint64_t>(o.integer("at_transfer", 1, 1, INT64_MAX));
    ++triggers;
  }
  if (o.has("every_n")) {
    if (!picks)
      o.fail("every_n", fmt::format("a {} fault acts at every plant step of its window; every_n "
                                    "picks transfers (bus faults), steps (spike) or samples "
                                    "(dropout)",
                                    f.kind_name));
    f.every_n = static_cast<std::uint64_t>(o.integer("every_n", 1, 1, INT64_MAX));
    ++triggers;
  }
  if (o.has("probability")) {
    if (!picks)
      o.fail("probability",
             fmt::format("a {} fault acts at every plant step of its window; probability picks "
                         "transfers (bus faults), steps (spike) or samples (dropout)",
                         f.kind_name));
    f.probability = o.number("probability", 1.0, 0.0, 1.0);
    if (*f.probability == 0.0) o.fail("probability", "probability = 0 never picks a match");
    ++triggers;
  }
  if (o.has("burst")) {
    if (!bursts)
      o.fail("burst", fmt::format("a {} fault acts at every plant step of its window; a burst "
                                  "picks transfers (bus faults), steps (spike, noise) or samples "
                                  "(dropout)",
                                  f.kind_name));
    Options b = o.table("burst");
    BurstTrigger t;
    t.enter = b.number("enter", 0.0, 0.0, 1.0);
    t.leave = b.number("leave", 0.0, 0.0, 1.0);
    t.in_burst = b.number("in_burst", 1.0, 0.0, 1.0);
    t.outside = b.number("outside", 0.0, 0.0, 1.0);
    if (!b.has("enter") || !b.has("leave"))
      o.fail("burst",
             "a burst needs enter and leave (the chance per match to enter and to leave "
             "a burst)");
    if (t.enter == 0.0) o.fail("burst", "enter = 0: no burst ever begins");
    if (t.leave == 0.0) o.fail("burst", "leave = 0: the first burst never ends (use from_s)");
    if (t.in_burst == t.outside)
      o.fail("burst", fmt::format("in_burst = outside = {}: that is probability = {}, not a burst",
                                  t.in_burst, t.in_burst));
    b.finish("keys of a burst: enter, leave, in_burst, outside");
    f.burst = t;
    ++triggers;
  }
  if (triggers > 1)
    o.fail(o.has("burst")         ? "burst"
           : o.has("probability") ? "probability"
                                  : "every_n",
           "give at most one of at_transfer, every_n, probability and burst");
  if (f.kind == FaultKind::kSpike && triggers == 0)
    o.fail("kind", "a spike needs every_n or probability (which plant steps it hits)");

  // What. A parameter the kind needs: present, in range, and not the value that changes nothing.
  auto effect = [&](const char* key, double min, double max, double idle) {
    if (!o.has(key)) o.fail(key, fmt::format("a {} fault needs {}", f.kind_name, key));
    const double v = o.number(key, idle, min, max);
    if (v == idle) o.fail(key, fmt::format("{} = {} does nothing", key, idle));
    return v;
  };
  // A delay's law (docs/faults.md "Delay distributions"): delay_ms, or samples_ms, and a spread.
  auto read_distribution = [&] {
    using Shape = DelayDistribution::Shape;
    static constexpr std::pair<std::string_view, Shape> kShapes[] = {
        {"constant", Shape::kConstant},
        {"uniform", Shape::kUniform},
        {"normal", Shape::kNormal},
        {"pareto", Shape::kPareto},
        {"paretonormal", Shape::kParetoNormal},
        {"empirical", Shape::kEmpirical}};
    const std::string shape = o.string("distribution", "constant");
    const auto it = std::find_if(std::begin(kShapes), std::end(kShapes),
                                 [&](const auto& k) { return k.first == shape; });
    if (it == std::end(kShapes)) {
      std::vector<std::string> names;
      for (const auto& k : kShapes) names.emplace_back(k.first);
      o.fail("distribution", fmt::format("\"{}\"{}: expected one of {}", shape,
                                         did_you_mean(shape, names), name_list(names)));
    }
    f.delay.shape = it->second;
    if (f.delay.shape == Shape::kEmpirical) {
      // A measured table (e.g. a real Raspberry Pi's transfer latencies), not a formula.
      if (!o.has("samples_ms"))
        o.fail("samples_ms", "an empirical delay needs samples_ms (the measured delays)");
      f.delay.samples_ms = o.numbers("samples_ms");
      if (f.delay.samples_ms.size() < 2)
        o.fail("samples_ms", "an empirical delay needs at least 2 samples");
      for (const double v : f.delay.samples_ms)
        if (v < 0.0 || v > 60'000.0)
          o.fail("samples_ms", fmt::format("{} ms is outside 0..60000 ms", v));
      std::sort(f.delay.samples_ms.begin(), f.delay.samples_ms.end());
      if (f.delay.samples_ms.back() == 0.0) o.fail("samples_ms", "every sample is 0: no delay");
    } else {
      f.delay.ms = effect("delay_ms", 0.0, 60'000.0, 0.0);
      if (f.delay.ms < 1e-6)
        o.fail("delay_ms",
               fmt::format("{} ms is below the 1 ns the clock resolves: no delay", f.delay.ms));
    }
    const bool spread = f.delay.shape != Shape::kConstant && f.delay.shape != Shape::kEmpirical;
    if (spread) {
      if (!o.has("jitter_ms"))
        o.fail("jitter_ms", fmt::format("a {} delay needs jitter_ms", shape));
      f.delay.jitter_ms = o.number("jitter_ms", 0.0, 0.0, 60'000.0);
      if (f.delay.shape == Shape::kUniform && f.delay.jitter_ms > f.delay.ms)
        o.fail("jitter_ms",
               fmt::format("{} ms is more than delay_ms {}: a uniform delay on [delay_ms - "
                           "jitter_ms, delay_ms + jitter_ms] would be negative",
                           f.delay.jitter_ms, f.delay.ms));
      if (f.delay.jitter_ms == 0.0)
        o.fail("jitter_ms", fmt::format("a {} delay needs jitter_ms > 0 (jitter_ms = 0 is "
                                        "distribution = \"constant\")",
                                        shape));
      // Every delay is at most 60 s: a law that reaches beyond would be cut, not drawn.
      const double top = f.delay.shape == Shape::kUniform  ? f.delay.ms + f.delay.jitter_ms
                         : f.delay.shape == Shape::kNormal ? f.delay.ms + 3.0 * f.delay.jitter_ms
                                                           : 0.0;
      if (top > 60'000.0)
        o.fail("jitter_ms", fmt::format("this {} delay reaches {} ms, beyond the 60000 ms a "
                                        "delay may last",
                                        shape, top));
    }
    if (o.has("correlation")) {
      if (f.delay.shape == Shape::kConstant)
        o.fail("correlation", "a constant delay has nothing to correlate");
      f.delay.correlation = o.number("correlation", 0.0, 0.0, 0.999);
    }
  };
  switch (f.kind) {
    case FaultKind::kNackData:
      f.byte = static_cast<std::uint32_t>(o.integer("byte", 1, 1, 8192));
      break;
    case FaultKind::kBusDelay:
    case FaultKind::kCallCpu:
    case FaultKind::kLoopCpu:
    case FaultKind::kWakeLatency:
      read_distribution();
      break;
    case FaultKind::kBitflip:
      f.bit_rate = effect("bit_rate", 0.0, 1.0, 0.0);  // per reply bit
      break;
    case FaultKind::kStuck:
      if (o.has("value")) f.value = o.number("value", 0.0, -1e300, 1e300);
      break;
    case FaultKind::kOffset:
      f.offset = effect("offset", -1e300, 1e300, 0.0);
      break;
    case FaultKind::kScale:
      f.scale = effect("scale", -1e300, 1e300, 1.0);
      break;
    case FaultKind::kNoise:
      f.stddev = effect("stddev", 0.0, 1e300, 0.0);
      break;
    case FaultKind::kSpike:
      f.amplitude = effect("amplitude", -1e300, 1e300, 0.0);
      break;
    case FaultKind::kTransportDelay:
      if (o.has("ramp_to_ms")) {
        // A length that changes linearly over the window: a sweep in one run.
        f.delay_ms = o.number("delay_ms", 0.0, 0.0, 60'000.0);
        f.ramp_to_ms = o.number("ramp_to_ms", 0.0, 0.0, 60'000.0);
        if (!o.has("for_s"))
          o.fail("ramp_to_ms", "a delay ramp needs for_s: the time it takes to reach ramp_to_ms");
        if (o.has("after_event"))
          o.fail("ramp_to_ms",
                 "a delay ramp runs over a fixed window (from_s, for_s), not after "
                 "an event");
        if (*f.ramp_to_ms == f.delay_ms)
          o.fail("ramp_to_ms",
                 fmt::format("{} ms is delay_ms: that is a constant delay", *f.ramp_to_ms));
        if (o.has("distribution"))
          o.fail("distribution", "a delay ramp has no distribution (give one or the other)");
        break;
      }
      // A constant length, or a new one drawn at each plant step (a jittery delay line).
      read_distribution();
      f.delay_ms = f.delay.shape == DelayDistribution::Shape::kEmpirical
                       ? f.delay.samples_ms[f.delay.samples_ms.size() / 2]
                       : f.delay.ms;
      break;
    case FaultKind::kClockJitter: {
      // Zero-mean: uniform on [-j, j], or normal of standard deviation j truncated at ±3j (the
      // delay laws, shifted by their offset: delay.ms).
      const std::string shape = o.string("distribution", "normal");
      if (shape != "normal" && shape != "uniform")
        o.fail("distribution", fmt::format("\"{}\": a clock's jitter is \"normal\" (jitter_ms "
                                           "its standard deviation, truncated at ±3 jitter_ms) or "
                                           "\"uniform\" (on ±jitter_ms)",
                                           shape));
      const double j = effect("jitter_ms", 0.0, 1'000.0, 0.0);
      if (j < 1e-6)
        o.fail("jitter_ms", fmt::format("{} ms is below the 1 ns the clock resolves", j));
      f.delay.shape = shape == "normal" ? DelayDistribution::Shape::kNormal
                                        : DelayDistribution::Shape::kUniform;
      f.delay.jitter_ms = j;
      f.delay.ms = shape == "normal" ? 3.0 * j : j;
      if (o.has("correlation")) f.delay.correlation = o.number("correlation", 0.0, 0.0, 0.999);
      break;
    }
    case FaultKind::kClipped:
      if (!o.has("min_v") && !o.has("max_v"))
        o.fail("kind", "a clipped output needs min_v, max_v or both");
      f.min_v = o.number("min_v", -1e300, -1e300, 1e300);
      f.max_v = o.number("max_v", 1e300, -1e300, 1e300);
      if (f.min_v >= f.max_v)
        o.fail("max_v", fmt::format("max_v {} is not above min_v {}", f.max_v, f.min_v));
      break;
    case FaultKind::kNackAddress:
    case FaultKind::kTimeout:
    case FaultKind::kArbitrationLost:
    case FaultKind::kStale:
    case FaultKind::kDropout:
    case FaultKind::kMissedCounts:
    case FaultKind::kSpuriousCounts:
      break;
  }
  // Every key this kind accepts, for the message about one it does not.
  std::vector<std::string> keys{"name",  "target",   "kind",       "from_s",
                                "for_s", "optional", "after_event"};
  if (f.on_bus || calls) keys.insert(keys.end(), {"at_transfer", "every_n", "probability"});
  if (f.kind == FaultKind::kSpike || f.kind == FaultKind::kDropout ||
      f.kind == FaultKind::kMissedCounts || f.kind == FaultKind::kSpuriousCounts ||
      f.kind == FaultKind::kClockJitter)
    keys.insert(keys.end(), {"every_n", "probability"});
  if (bursts) keys.emplace_back("burst");
  static constexpr std::pair<FaultKind, std::string_view> kKeys[] = {
      {FaultKind::kNackData, "byte"},
      {FaultKind::kBusDelay, "delay_ms"},
      {FaultKind::kBusDelay, "distribution"},
      {FaultKind::kBusDelay, "jitter_ms"},
      {FaultKind::kBusDelay, "correlation"},
      {FaultKind::kBusDelay, "samples_ms"},
      {FaultKind::kBitflip, "bit_rate"},
      {FaultKind::kStuck, "value"},
      {FaultKind::kOffset, "offset"},
      {FaultKind::kScale, "scale"},
      {FaultKind::kNoise, "stddev"},
      {FaultKind::kSpike, "amplitude"},
      {FaultKind::kTransportDelay, "delay_ms"},
      {FaultKind::kTransportDelay, "distribution"},
      {FaultKind::kTransportDelay, "jitter_ms"},
      {FaultKind::kTransportDelay, "correlation"},
      {FaultKind::kTransportDelay, "samples_ms"},
      {FaultKind::kTransportDelay, "ramp_to_ms"},
      {FaultKind::kClockJitter, "jitter_ms"},
      {FaultKind::kClockJitter, "distribution"},
      {FaultKind::kClockJitter, "correlation"},
      {FaultKind::kClipped, "min_v"},
      {FaultKind::kClipped, "max_v"}};
  for (const auto& [k, key] : kKeys)
    if (k == (draws_delay(f.kind) ? FaultKind::kBusDelay : f.kind)) keys.emplace_back(key);
  o.finish(fmt::format("keys of a {} fault on {}: {}{}", f.kind_name, class_name(f.target_class),
                       name_list(keys),
                       !draws_delay(f.kind) ? ""
                       : f.delay.shape == DelayDistribution::Shape::kConstant
                           ? "; jitter_ms and correlation only with another distribution"
                       : f.delay.shape == DelayDistribution::Shape::kEmpirical
                           ? "; an empirical delay takes samples_ms, not delay_ms or jitter_ms"
                           : "; samples_ms only with distribution = \"empirical\""));
  return f;
}

}  // namespace hil::emulator
