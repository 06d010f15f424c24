// SPDX-License-Identifier: MIT
#include "emulator/fault_spec.hpp"

#include <algorithm>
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
  }
  return "?";
}

}  // namespace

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
           "\"plant.SIGNAL\", \"DEVICE.PORT\" or \"DEVICE\"");
  f.on_bus = f.target.starts_with("i2c-");
  f.target_class = f.on_bus                                  ? FaultTarget::kBus
                   : f.target.find('.') != std::string::npos ? FaultTarget::kSignal
                                                             : FaultTarget::kDevice;
  if (!f.on_bus && (f.target.find('/') != std::string::npos || f.target == "loop"))
    o.fail("target",
           fmt::format("\"{}\": faults on DAQ channels and on the controller loop are not "
                       "supported yet; supported targets: an I2C bus, address or register range "
                       "(\"i2c-1\", \"i2c-1/0x68\", \"i2c-1/0x68/0x3b..0x48\"), a plant or "
                       "device signal (\"plant.SIGNAL\", \"DEVICE.PORT\") and a device "
                       "(\"DEVICE\")",
                       f.target));
  f.kind_name = o.string("kind", "");
  f.kind_where = o.where("kind");
  const auto kind = std::find_if(kFaultKinds.begin(), kFaultKinds.end(), [&](const auto& k) {
    return k.name == f.kind_name && k.target == f.target_class;
  });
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
  const bool picks = f.on_bus || f.kind == FaultKind::kSpike || f.kind == FaultKind::kDropout;
  int triggers = 0;
  if (o.has("at_transfer")) {
    if (!f.on_bus) o.fail("at_transfer", "at_transfer counts I2C transfers: a bus fault's trigger");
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
    ++triggers;
  }
  if (triggers > 1)
    o.fail(o.has("probability") ? "probability" : "every_n",
           "give at most one of at_transfer, every_n and probability");
  if (f.kind == FaultKind::kSpike && triggers == 0)
    o.fail("kind", "a spike needs every_n or probability (which plant steps it hits)");

  // What. A parameter the kind needs: present, in range, and not the value that changes nothing.
  auto effect = [&](const char* key, double min, double max, double idle) {
    if (!o.has(key)) o.fail(key, fmt::format("a {} fault needs {}", f.kind_name, key));
    const double v = o.number(key, idle, min, max);
    if (v == idle) o.fail(key, fmt::format("{} = {} does nothing", key, idle));
    return v;
  };
  switch (f.kind) {
    case FaultKind::kNackData:
      f.byte = static_cast<std::uint32_t>(o.integer("byte", 1, 1, 8192));
      break;
    case FaultKind::kBusDelay: {
      f.delay.ms = effect("delay_ms", 0.0, 60'000.0, 0.0);
      const std::string shape = o.string("distribution", "constant");
      if (shape == "constant") {
        f.delay.shape = DelayDistribution::Shape::kConstant;
      } else if (shape == "uniform" || shape == "normal") {
        f.delay.shape = shape == "uniform" ? DelayDistribution::Shape::kUniform
                                           : DelayDistribution::Shape::kNormal;
        if (!o.has("jitter_ms"))
          o.fail("jitter_ms", fmt::format("a {} delay needs jitter_ms", shape));
        f.delay.jitter_ms = o.number("jitter_ms", 0.0, 0.0, 60'000.0);
        if (f.delay.shape == DelayDistribution::Shape::kUniform && f.delay.jitter_ms > f.delay.ms)
          o.fail("jitter_ms",
                 fmt::format("{} ms is more than delay_ms {}: a uniform delay on [delay_ms - "
                             "jitter_ms, delay_ms + jitter_ms] would be negative",
                             f.delay.jitter_ms, f.delay.ms));
      } else {
        o.fail("distribution",
               fmt::format("\"{}\"{}: expected \"constant\", \"uniform\" or \"normal\"", shape,
                           did_you_mean(shape, {"constant", "uniform", "normal"})));
      }
      break;
    }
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
      f.delay_ms = effect("delay_ms", 0.0, 60'000.0, 0.0);
      break;
    case FaultKind::kNackAddress:
    case FaultKind::kTimeout:
    case FaultKind::kArbitrationLost:
    case FaultKind::kStale:
    case FaultKind::kDropout:
      break;
  }
  // Every key this kind accepts, for the message about one it does not.
  std::vector<std::string> keys{"name", "target", "kind", "from_s", "for_s", "optional"};
  if (f.on_bus) keys.insert(keys.end(), {"at_transfer", "every_n", "probability"});
  if (f.kind == FaultKind::kSpike || f.kind == FaultKind::kDropout)
    keys.insert(keys.end(), {"every_n", "probability"});
  static constexpr std::pair<FaultKind, std::string_view> kKeys[] = {
      {FaultKind::kNackData, "byte"},          {FaultKind::kBusDelay, "delay_ms"},
      {FaultKind::kBusDelay, "distribution"},  {FaultKind::kBusDelay, "jitter_ms"},
      {FaultKind::kBitflip, "bit_rate"},       {FaultKind::kStuck, "value"},
      {FaultKind::kOffset, "offset"},          {FaultKind::kScale, "scale"},
      {FaultKind::kNoise, "stddev"},           {FaultKind::kSpike, "amplitude"},
      {FaultKind::kTransportDelay, "delay_ms"}};
  for (const auto& [k, key] : kKeys)
    if (k == f.kind) keys.emplace_back(key);
  o.finish(fmt::format(
      "keys of a {} fault on {}: {}{}", f.kind_name, class_name(f.target_class), name_list(keys),
      f.kind == FaultKind::kBusDelay && f.delay.shape == DelayDistribution::Shape::kConstant
          ? "; jitter_ms only with distribution = \"uniform\" or \"normal\""
          : ""));
  return f;
}

}  // namespace hil::emulator
