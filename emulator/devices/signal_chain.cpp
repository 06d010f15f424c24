// SPDX-License-Identifier: MIT
#include "emulator/devices/signal_chain.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include "emulator/device_node.hpp"
#include "emulator/random.hpp"

namespace hil::emulator {

double sabertooth_transfer(double in, double stop_v, double deadband_v) {
  const double v = (std::isfinite(in) ? std::clamp(in, 0.0, 5.0) : stop_v) - stop_v;
  return std::abs(v) <= deadband_v ? 0.0 : v;
}

double optical_sensor_volts(const OpticalSensorOptions& o, double gap_m) {
  if (!std::isfinite(gap_m)) return o.min_v;
  return std::clamp(o.offset_v + o.gain_v_per_m * (o.reference_gap_m - gap_m), o.min_v, o.max_v);
}

double coil_amplifier_volts(const CoilAmplifierOptions& o, double input_v) {
  if (!std::isfinite(input_v)) return o.min_v;
  return std::clamp(o.gain * input_v, o.min_v, o.max_v);
}

namespace {

/// One volts input, one volts output: the ports of every element here.
struct VoltsIn {
  double v = 0.0;
};
struct VoltsOut {
  double v = 0.0;
};
constexpr InputPort<VoltsIn> input(std::string_view name, std::string_view unit,
                                   std::string_view doc) {
  return {name, unit, doc, [](VoltsIn& in, double v) { in.v = v; }};
}
constexpr OutputPort<VoltsOut> output(std::string_view name, std::string_view doc) {
  return {name, "V", doc, [](const VoltsOut& out) { return out.v; }};
}

// --- Sabertooth 2x20, analog mode -------------------------------------------------------------

struct SabertoothOptions {
  double stop_v = 2.5;  ///< the input that means "stop"
  double deadband_v = 0.0;
};
constexpr std::array<Param<SabertoothOptions>, 2> kSabertoothOptions{{
    {"stop_v", &SabertoothOptions::stop_v, 0.0, 5.0, "V", "the input that means stop"},
    {"deadband_v", &SabertoothOptions::deadband_v, 0.0, 2.5, "V",
     "inputs within ±this of stop_v are stop"},
}};
constexpr std::array<InputPort<VoltsIn>, 1> kSabertoothIn{
    input("input_v", "V", "control input, 0-5 V")};
constexpr std::array<OutputPort<VoltsOut>, 1> kSabertoothOut{
    output("output_v", "control volts relative to the stop point (what the drive gain k2 is per)")};

/// 0-5 V in, 2.5 V = stop; the output is the control voltage relative to the stop point
/// (docs/references/rigs.md rig 2: the identified drive constant k2 is per volt of this
/// difference).
class SabertoothNode final : public PortedNode<VoltsIn, VoltsOut> {
 public:
  explicit SabertoothNode(SabertoothOptions o)
      : PortedNode(kSabertoothIn, kSabertoothOut, VoltsIn{o.stop_v}), o_(o), input_(o.stop_v) {}
  void advance(SimTime) override {}

 private:
  void commit(const VoltsIn& in) override { input_ = in.v; }
  VoltsOut outputs() const override {
    return {sabertooth_transfer(input_, o_.stop_v, o_.deadband_v)};
  }
  SabertoothOptions o_;
  double input_;
};

DeviceConfig configure_sabertooth(Options& o, std::uint64_t) {
  SabertoothOptions s;
  read_params<SabertoothOptions>(o, kSabertoothOptions, s);
  o.finish();
  return ported_config<VoltsIn, VoltsOut>(kSabertoothIn, kSabertoothOut, {}, s);
}

// --- optical gap sensor -----------------------------------------------------------------------

constexpr std::array<Param<OpticalSensorOptions>, 7> kOpticalOptions{{
    {"gain_v_per_mm", &OpticalSensorOptions::gain_v_per_m, -1e4, 1e4, "V/mm",
     "B: volts per mm the gap shrinks", 1000.0},
    {"reference_gap_mm", &OpticalSensorOptions::reference_gap_m, 0.0, 1000.0, "mm",
     "x0: the gap at which the output reads offset_v", 1.0, 1000.0},
    {"offset_v", &OpticalSensorOptions::offset_v, -100.0, 100.0, "V", "the output at x0"},
    {"min_v", &OpticalSensorOptions::min_v, -100.0, 100.0, "V", "the output clips here"},
    {"max_v", &OpticalSensorOptions::max_v, -100.0, 100.0, "V", "and here (> min_v)"},
    {"noise_v_rms", &OpticalSensorOptions::noise_v_rms, 0.0, 10.0, "V",
     "white noise, a new sample each plant step"},
    {"seed", &OpticalSensorOptions::seed, 0, 0, "", "the noise generator's seed"},
}};
constexpr std::array<InputPort<VoltsIn>, 1> kOpticalIn{input("gap_m", "m", "the gap it sees")};
constexpr std::array<OutputPort<VoltsOut>, 1> kOpticalOut{output("volts", "the sensor output")};

/// gap_m → volts, with seeded white noise (replayable).
class OpticalSensorNode final : public PortedNode<VoltsIn, VoltsOut> {
 public:
  explicit OpticalSensorNode(OpticalSensorOptions o)
      : PortedNode(kOpticalIn, kOpticalOut), o_(o), rng_(o.seed) {}
  void advance(SimTime) override {}
  void begin_step() override {
    // A new noise sample with every plant step (white at the step rate, seeded, replayable),
    // held over the step however many instants the World cuts it at.
    noise_ = o_.noise_v_rms > 0.0 ? o_.noise_v_rms * standard_normal(rng_) : 0.0;
  }

 private:
  void commit(const VoltsIn& in) override { gap_ = in.v; }
  VoltsOut outputs() const override {
    return {std::clamp(optical_sensor_volts(o_, gap_) + noise_, o_.min_v, o_.max_v)};
  }
  OpticalSensorOptions o_;
  std::mt19937_64 rng_;
  double gap_ = 0.0, noise_ = 0.0;
};

DeviceConfig configure_optical(Options& o, std::uint64_t seed) {
  OpticalSensorOptions s;
  s.seed = seed;
  read_params<OpticalSensorOptions>(o, kOpticalOptions, s);
  if (!(s.max_v > s.min_v)) o.fail("max_v", "must be greater than min_v");
  o.finish();
  return ported_config<VoltsIn, VoltsOut>(kOpticalIn, kOpticalOut, {}, s);
}

// --- coil amplifier ---------------------------------------------------------------------------

constexpr std::array<Param<CoilAmplifierOptions>, 4> kCoilOptions{{
    {"gain", &CoilAmplifierOptions::gain, -1e3, 1e3, "V/V", "coil volts per input volt"},
    {"min_v", &CoilAmplifierOptions::min_v, -1e3, 1e3, "V", "the supply's low rail"},
    {"max_v", &CoilAmplifierOptions::max_v, -1e3, 1e3, "V", "the supply's high rail (> min_v)"},
    {"slew_v_per_us", &CoilAmplifierOptions::slew_v_per_s, 0.0, 1e6, "V/us",
     "the fastest the output moves (0: instantly)", 1e6},
}};
constexpr std::array<InputPort<VoltsIn>, 1> kCoilIn{input("input_v", "V", "the drive signal")};
constexpr std::array<OutputPort<VoltsOut>, 1> kCoilOut{output("coil_v", "volts across the coil")};

/// input_v → coil_v, clipped to the supply, slew-limited.
class CoilAmplifierNode final : public PortedNode<VoltsIn, VoltsOut> {
 public:
  explicit CoilAmplifierNode(CoilAmplifierOptions o)
      : PortedNode(kCoilIn, kCoilOut), o_(o), out_(coil_amplifier_volts(o, 0.0)) {}
  void advance(SimTime now) override {
    const double dt = std::chrono::duration<double>(now - last_).count();
    last_ = now;
    if (o_.slew_v_per_s <= 0.0 || dt <= 0.0) return;
    const double target = coil_amplifier_volts(o_, input_), step = o_.slew_v_per_s * dt;
    out_ += std::clamp(target - out_, -step, step);
  }

 private:
  void commit(const VoltsIn& in) override { input_ = in.v; }
  VoltsOut outputs() const override {
    return {o_.slew_v_per_s > 0.0 ? out_ : coil_amplifier_volts(o_, input_)};
  }
  CoilAmplifierOptions o_;
  double input_ = 0.0, out_ = 0.0;
  SimTime last_{0};
};

DeviceConfig configure_coil(Options& o, std::uint64_t) {
  CoilAmplifierOptions a;
  read_params<CoilAmplifierOptions>(o, kCoilOptions, a);
  if (!(a.max_v > a.min_v)) o.fail("max_v", "must be greater than min_v");
  o.finish();
  return ported_config<VoltsIn, VoltsOut>(kCoilIn, kCoilOut, {}, a);
}

/// The factory of an element: its node built from the options configure() read.
template <class Node, class Settings>
std::unique_ptr<DeviceNode> make(const DeviceConfig& config, DeviceContext&) {
  return std::make_unique<Node>(settings_of<Settings>(config));
}

template <class T, std::size_t N>
std::vector<ParamDoc> describe(const std::array<Param<T>, N>& table) {
  return describe_params<T>(table, T{});
}

}  // namespace

extern constinit const DeviceType kSabertoothDevice{
    {"sabertooth", false, 0, 0, 0, ""},
    "Sabertooth 2x20 motor driver, analog mode",
    &configure_sabertooth,
    &make<SabertoothNode, SabertoothOptions>,
    [] { return describe(kSabertoothOptions); },
    [] { return port_docs<VoltsIn, VoltsOut>(kSabertoothIn, kSabertoothOut); },
};
extern constinit const DeviceType kOpticalGapSensorDevice{
    {"optical_gap_sensor", false, 0, 0, 0, ""},
    "optical gap sensor (gap to volts)",
    &configure_optical,
    &make<OpticalSensorNode, OpticalSensorOptions>,
    [] { return describe(kOpticalOptions); },
    [] { return port_docs<VoltsIn, VoltsOut>(kOpticalIn, kOpticalOut); },
};
extern constinit const DeviceType kCoilAmplifierDevice{
    {"coil_amplifier", false, 0, 0, 0, ""},
    "coil power amplifier",
    &configure_coil,
    &make<CoilAmplifierNode, CoilAmplifierOptions>,
    [] { return describe(kCoilOptions); },
    [] { return port_docs<VoltsIn, VoltsOut>(kCoilIn, kCoilOut); },
};

}  // namespace hil::emulator
