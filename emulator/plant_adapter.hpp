// SPDX-License-Identifier: MIT
// The one adapter from a plant (plants/: stateless, its derivative and its discrete events) to
// the World's PlantModel: the stepping policy (fixed-step RK4 on the continuous states under
// constant inputs, then the plant's discrete update) is here and nowhere else.
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <boost/numeric/odeint.hpp>

#include "emulator/plant_model.hpp"

namespace hil::emulator {

/// Fixed-step RK4 on an Eigen state (a fixed-size one allocates nothing). The stepper is made
/// per step, not kept in a static: the in-process engine's last steps run from the preload's
/// destructor at exit, after the C++ runtime has destroyed thread-locals (a kept VectorXd
/// stepper's storage was then freed twice: the controller died of SIGABRT or SIGSEGV at exit).
template <typename State, typename Rhs>
void rk4_step(State& x, double h, Rhs&& rhs) {
  namespace odeint = boost::numeric::odeint;
  odeint::runge_kutta4<State, double, State, double, odeint::vector_space_algebra> stepper;
  stepper.do_step([&](const State& s, State& d, double) { d = rhs(s); }, x, 0.0, h);
}

/// A plant as the adapter wants it. `Spec` declares, once:
///   using Continuous = Eigen::Matrix<double, N, 1>;  using Input = Eigen::Matrix<double, M, 1>;
///   static constexpr std::array<std::string_view, N + K> kStates;  (continuous, then K discrete)
///   static constexpr std::array<std::string_view, M> kInputs;
///   static constexpr std::array<std::string_view, P> kOutputs;
///   static constexpr std::array<std::string_view, E> kEvents;  (what constrain() reports)
///   Continuous initial() const;  Discrete initial_discrete() const;
///   Continuous derivative(const Continuous&, const Input&, const Discrete&) const;
///   void after_step(Continuous& x, const Continuous& before, Discrete& d, double h) const;
///   std::vector<PlantModel::ConstraintEvent> constrain(Continuous& x, Discrete& d) const;
///   std::array<double, P> measure(const Continuous&, const Input&, const Discrete&) const;
///   std::optional<PlantModel::Jacobians> jacobians() const;
/// where Discrete = std::array<double, K> (a hold timer, a "fallen" or contact flag).
template <class Spec>
class PlantAdapter final : public PlantModel {
 public:
  using Continuous = typename Spec::Continuous;
  using Input = typename Spec::Input;
  static constexpr std::size_t kContinuous =
      static_cast<std::size_t>(Continuous::RowsAtCompileTime);
  static constexpr std::size_t kDiscrete = Spec::kStates.size() - kContinuous;
  using Discrete = std::array<double, kDiscrete>;
  static_assert(static_cast<std::size_t>(Input::RowsAtCompileTime) == Spec::kInputs.size(),
                "one input name per input");

  explicit PlantAdapter(Spec spec) : spec_(std::move(spec)) {}

  std::span<const std::string_view> input_names() const override { return Spec::kInputs; }
  std::span<const std::string_view> output_names() const override { return Spec::kOutputs; }
  std::span<const std::string_view> state_names() const override { return Spec::kStates; }
  std::span<const std::string_view> event_kinds() const override { return Spec::kEvents; }
  std::vector<double> initial_state() const override {
    const Continuous c = spec_.initial();
    std::vector<double> x(c.data(), c.data() + kContinuous);
    for (double d : spec_.initial_discrete()) x.push_back(d);
    return x;
  }
  void step(std::vector<double>& x, const std::vector<double>& u, double h) const override {
    const Input in = Eigen::Map<const Input>(u.data());
    Discrete d = discrete(x);
    const Continuous before = Eigen::Map<const Continuous>(x.data());
    Continuous s = before;
    rk4_step(s, h, [&](const Continuous& v) { return spec_.derivative(v, in, d); });
    spec_.after_step(s, before, d, h);
    store(x, s, d);
  }
  std::vector<ConstraintEvent> constrain(std::vector<double>& x) const override {
    Continuous s = Eigen::Map<const Continuous>(x.data());
    Discrete d = discrete(x);
    auto events = spec_.constrain(s, d);
    store(x, s, d);
    return events;
  }
  void measure(const std::vector<double>& x, const std::vector<double>& u,
               std::vector<double>& y) const override {
    const auto out = spec_.measure(Eigen::Map<const Continuous>(x.data()),
                                   Eigen::Map<const Input>(u.data()), discrete(x));
    y.assign(out.begin(), out.end());
  }
  std::optional<Jacobians> jacobians() const override { return spec_.jacobians(); }
  [[nodiscard]] const Spec& spec() const { return spec_; }

 private:
  /// The discrete states of `x`; 0 for those it does not carry (linearize_plant measures at the
  /// Jacobians' operating point, which covers the physical states only: not held, not fallen).
  static Discrete discrete(const std::vector<double>& x) {
    Discrete d{};
    for (std::size_t i = 0; i < kDiscrete && kContinuous + i < x.size(); ++i)
      d[i] = x[kContinuous + i];
    return d;
  }
  static void store(std::vector<double>& x, const Continuous& s, const Discrete& d) {
    Eigen::Map<Continuous>(x.data()) = s;
    for (std::size_t i = 0; i < kDiscrete; ++i) x[kContinuous + i] = d[i];
  }

  Spec spec_;
};

/// The IMU-facing outputs every robot-like plant provides, in this order (a plant wired to an
/// IMU names them so).
inline constexpr std::array<std::string_view, 10> kImuOutputs{
    "imu_accel_x_mps2", "imu_accel_y_mps2", "imu_accel_z_mps2", "imu_gyro_x_radps",
    "imu_gyro_y_radps", "imu_gyro_z_radps", "imu_field_x_ut",   "imu_field_y_ut",
    "imu_field_z_ut",   "imu_temperature_c"};

/// Rows of a matrix (the Jacobians' layout).
std::vector<std::vector<double>> matrix_rows(const Eigen::MatrixXd& m);

}  // namespace hil::emulator
