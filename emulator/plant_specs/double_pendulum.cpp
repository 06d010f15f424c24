// SPDX-License-Identifier: MIT
// The double inverted pendulum (plants/double_pendulum.hpp) as a plant type: its spec, initial
// conditions, factory and record.
#include "emulator/plant_adapter.hpp"

#include <array>
#include <numbers>

#include <fmt/format.h>

#include "emulator/params.hpp"
#include "plants/double_pendulum.hpp"

namespace hil::emulator {
namespace {

using Events = std::vector<PlantModel::ConstraintEvent>;

/// docs/references/rigs.md §2: the cart's end stops are inelastic impacts and "end_stop" events;
/// outputs are what the rig's encoders see. While held (the DAQ's AO powers up at 0 V, which the
/// Sabertooth reads as full reverse until the controller runs) cart and rods keep their state.
struct DoublePendulumSpec {
  using Plant = plants::DoublePendulum;
  using Continuous = Plant::State<double>;
  using Input = Plant::Input<double>;
  static constexpr std::array<std::string_view, 7> kStates{
      "x_m",        "x_rate_mps",        "theta1_rad", "theta1_rate_radps",
      "theta2_rad", "theta2_rate_radps", "held_s"};
  static constexpr std::array<std::string_view, 1> kInputs{"v"};
  static constexpr std::array<std::string_view, 6> kOutputs{
      "x_m", "motor_angle_rad", "theta1_rad", "theta2_rad", "elbow_rad", "force_n"};
  static constexpr std::array<std::string_view, 1> kEvents{"end_stop"};
  using Discrete = std::array<double, 1>;  // held_s

  Plant plant;
  Continuous initial_x;
  double hold_s = 0.0;

  Continuous initial() const { return initial_x; }
  Discrete initial_discrete() const { return {hold_s}; }
  Continuous derivative(const Continuous& x, const Input& u, const Discrete&) const {
    return plant.derivative(x, u);
  }
  void after_step(Continuous& x, const Continuous& before, Discrete& d, double h) const {
    if (d[0] <= 0.0) return;
    d[0] = std::max(0.0, d[0] - h);
    x = before;  // held: nothing moves
  }
  Events constrain(Continuous& x, Discrete& d) const {
    if (d[0] > 0.0) return {};
    const double speed = x(Plant::kXRate);
    if (!plant.end_stop(x)) return {};
    return {{"end_stop", fmt::format("cart hit the {} end stop at {:+.3f} m/s",
                                     speed > 0 ? "positive" : "negative", speed)}};
  }
  std::array<double, 6> measure(const Continuous& x, const Input& u, const Discrete&) const {
    const auto& p = plant.params();
    return {x(Plant::kX),
            p.motor_rad_per_m * x(Plant::kX),
            x(Plant::kTheta1),
            x(Plant::kTheta2),
            x(Plant::kTheta2) -
                x(Plant::kTheta1),  // the elbow encoder measures rod 2 relative to rod 1
            p.drive_gain_n_per_v * u(0) - p.drive_damping_ns_per_m * x(Plant::kXRate)};
  }
  std::optional<PlantModel::Jacobians> jacobians() const {
    const plants::Linearization lin = plant.linearize();
    return PlantModel::Jacobians{
        std::vector<double>(6, 0.0), {0.0}, matrix_rows(lin.A), matrix_rows(lin.B)};
  }
};

/// Where the double pendulum starts (beside the plant's parameters).
struct PendulumSetup {
  double initial_x_m = 0.0, initial_theta1_rad = 0.0, initial_theta2_rad = 0.0, hold_s = 0.0;
};
constexpr std::array<Param<PendulumSetup>, 4> kPendulumSetup{{
    {"initial_x_m", &PendulumSetup::initial_x_m, -100.0, 100.0, "m",
     "cart position at t = 0 (inside travel_limit_m)"},
    {"initial_theta1_rad", &PendulumSetup::initial_theta1_rad, -3.2, 3.2, "rad",
     "rod 1 from upright at t = 0"},
    {"initial_theta2_rad", &PendulumSetup::initial_theta2_rad, -3.2, 3.2, "rad",
     "rod 2 from upright at t = 0"},
    {"hold_s", &PendulumSetup::hold_s, 0.0, 1e6, "s", "cart and rods are held until then"},
}};

std::unique_ptr<PlantModel> make_double_pendulum(Options& params) {
  plants::DoublePendulumParams p;
  read_params<plants::DoublePendulumParams>(params, plants::kDoublePendulumParams, p);
  PendulumSetup s;
  read_params<PendulumSetup>(params, kPendulumSetup, s);
  params.finish();
  if (std::abs(s.initial_x_m) > p.travel_limit_m)
    params.fail("initial_x_m", "starts beyond the end stops (travel_limit_m)");
  plants::DoublePendulum::State<double> x0;
  x0 << s.initial_x_m, 0.0, s.initial_theta1_rad, 0.0, s.initial_theta2_rad, 0.0;
  return std::make_unique<PlantAdapter<DoublePendulumSpec>>(
      DoublePendulumSpec{plants::DoublePendulum(p), x0, s.hold_s});
}

}  // namespace

/// The pendulum's report plots: the cart, both rods, the motor's volts.
constexpr std::array<PlotDoc, 3> kPendulumPlots{{
    {"Cart position", "m", 1.0, "x.x_m"},
    {"Rod angles", "deg", 180.0 / std::numbers::pi, "x.theta1_rad x.theta2_rad"},
    {"Motor volts", "V", 1.0, "u.v"},
}};

extern constinit const PlantType kDoublePendulumPlant{
    "double_pendulum",
    "double inverted pendulum on a cart",
    &make_double_pendulum,
    [] {
      return join_docs(describe_params<plants::DoublePendulumParams>(
                           plants::kDoublePendulumParams, plants::DoublePendulumParams{}),
                       describe_params<PendulumSetup>(kPendulumSetup, PendulumSetup{}));
    },
    kPendulumPlots,
};

}  // namespace hil::emulator
