// SPDX-License-Identifier: MIT
// The linear delay-margin prediction (emulator/controller_model.hpp) against closed forms, the
// exact sampled loop's eigenvalues, and a scenario's [controller_model] errors.
#include "emulator/controller_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "emulator/scenario.hpp"

namespace hil::emulator {
namespace {

SampledLoop first_order(double a, double b, double k, double T) {
  SampledLoop l;
  l.T = T;
  l.num = {k};
  l.den = {1.0};
  l.A = Eigen::MatrixXd::Constant(1, 1, a);
  l.B = Eigen::VectorXd::Constant(1, b);
  l.C = Eigen::RowVectorXd::Constant(1, 1.0);
  return l;
}

/// The crossover and margin of K·g/(z − p) (a first-order plant x' = a x + b u behind a ZOH,
/// p = e^{aT}, g = b (p − 1)/a): |e^{jωT} − p| = K g gives cos ωT, the phase of L is
/// −atan2(sin ωT, cos ωT − p).
struct Closed {
  double wc, pm, margin;
};
Closed first_order_closed_form(double a, double b, double k, double T) {
  const double p = std::exp(a * T), g = b * (p - 1.0) / a, kg = k * g;
  const double wc = std::acos((1.0 + p * p - kg * kg) / (2.0 * p)) / T;
  double pm = std::fmod(-std::atan2(std::sin(wc * T), std::cos(wc * T) - p) + M_PI, 2.0 * M_PI);
  if (pm < 0.0) pm += 2.0 * M_PI;
  return {wc, pm, pm / wc};
}

TEST(ControllerModel, TheIntegratorsPredictionIsItsClosedForm) {
  // K T/(z − 1): ωc = (2/T) asin(K T/2), PM = π/2 − ωc T/2, margin PM/ωc (78.04 ms).
  const double K = 20.0, T = 1e-3;
  SampledLoop l;
  l.T = T;
  l.num = {K};
  l.den = {1.0};
  l.A = Eigen::MatrixXd::Zero(1, 1);
  l.B = Eigen::VectorXd::Ones(1);
  l.C = Eigen::RowVectorXd::Ones(1);
  const LoopPrediction p = predict_loop(l);
  const double wc = 2.0 / T * std::asin(K * T / 2.0), pm = M_PI / 2.0 - wc * T / 2.0;
  ASSERT_EQ(p.crossovers.size(), 1u);
  ASSERT_TRUE(p.limiting);
  EXPECT_NEAR(p.limiting->wc_radps, wc, 1e-9 * wc);
  EXPECT_NEAR(p.limiting->phase_margin_deg, pm * 180.0 / M_PI, 1e-7);
  EXPECT_NEAR(p.limiting->margin_s, pm / wc, 1e-9);
  EXPECT_NEAR(p.limiting->margin_s, 0.07804, 1e-5);
  EXPECT_LT(p.spectral_radius, 1.0);
  // The exact sampled loop with a delay on the plant input goes unstable there too.
  ASSERT_TRUE(p.eigenvalue_margin_s);
  EXPECT_NEAR(*p.eigenvalue_margin_s, pm / wc, 0.01 * pm / wc);
}

TEST(ControllerModel, AFirstOrderLagsPredictionIsItsClosedForm) {
  // x' = (u − x)/τ, τ = 50 ms, u = −5 y at 500 Hz.
  const double tau = 0.05, K = 5.0, T = 0.002;
  const Closed c = first_order_closed_form(-1.0 / tau, 1.0 / tau, K, T);
  const LoopPrediction p = predict_loop(first_order(-1.0 / tau, 1.0 / tau, K, T));
  ASSERT_EQ(p.crossovers.size(), 1u);
  EXPECT_NEAR(p.limiting->wc_radps, c.wc, 1e-9 * c.wc);
  EXPECT_NEAR(p.limiting->phase_margin_deg, c.pm * 180.0 / M_PI, 1e-7);
  EXPECT_NEAR(p.limiting->margin_s, c.margin, 1e-9);
  ASSERT_TRUE(p.eigenvalue_margin_s);
  EXPECT_NEAR(*p.eigenvalue_margin_s, c.margin, 0.03 * c.margin);
}

TEST(ControllerModel, AnOpenLoopUnstablePlantGoesUnstableAtThePredictedDelay) {
  // x' = 20 x + u (unstable), u = −40 y at 500 Hz: L = 40/(s − 20) in the continuous limit, which
  // crosses over at √(40² − 20²) with phase −180° + 60°, i.e. 60° to go in the delay's direction.
  const double a = 20.0, K = 40.0, T = 0.002;
  const SampledLoop l = first_order(a, 1.0, K, T);
  const Closed c = first_order_closed_form(a, 1.0, K, T);
  const LoopPrediction p = predict_loop(l);
  EXPECT_LT(p.spectral_radius, 1.0);
  ASSERT_EQ(p.crossovers.size(), 1u);
  EXPECT_NEAR(p.limiting->wc_radps, c.wc, 1e-9 * c.wc);
  EXPECT_NEAR(p.limiting->margin_s, c.margin, 1e-9);
  EXPECT_GT(p.limiting->phase_margin_deg, 0.0);
  EXPECT_LT(p.limiting->phase_margin_deg, 90.0);
  // Closed-loop eigenvalues with the delay added: inside the unit circle a little below the
  // prediction, outside a little above it.
  EXPECT_LT(closed_loop_spectral_radius(l, 0.95 * c.margin), 1.0);
  EXPECT_GT(closed_loop_spectral_radius(l, 1.05 * c.margin), 1.0);
  ASSERT_TRUE(p.eigenvalue_margin_s);
  EXPECT_NEAR(*p.eigenvalue_margin_s, c.margin, 0.03 * c.margin);
  // Whole samples of delay: k samples of z^-k on the loop.
  EXPECT_LT(closed_loop_spectral_radius(l, T * std::floor(0.95 * c.margin / T)), 1.0);
  EXPECT_GT(closed_loop_spectral_radius(l, T * std::ceil(1.05 * c.margin / T)), 1.0);
}

TEST(ControllerModel, TheMaglevLoopsPredictionAgreesWithItsEigenvalues) {
  const Scenario s = load_scenario(std::string(HIL_SOURCE_DIR) + "/scenarios/maglev.toml");
  ASSERT_TRUE(s.controller_model);
  const DelayPrediction p = predict_delay_margin(s);
  EXPECT_EQ(p.plant_input, "plant.coil_v");
  EXPECT_EQ(p.plant_output, "plant.gap_m");
  EXPECT_NEAR(p.actuator_gain, 4.0, 1e-6);       // the coil amplifier
  EXPECT_NEAR(p.sensor_gain, -1140.0, 1e-3);     // 1.14 V per mm the gap shrinks
  EXPECT_NEAR(p.actuator_at, 21.28 / 4.0, 0.1);  // the equilibrium's R i0 through the amplifier
  EXPECT_LT(p.loop.spectral_radius, 1.0);
  ASSERT_TRUE(p.loop.limiting);
  ASSERT_TRUE(p.loop.eigenvalue_margin_s);
  EXPECT_NEAR(*p.loop.eigenvalue_margin_s, p.loop.limiting->margin_s,
              0.05 * p.loop.limiting->margin_s);
}

TEST(ControllerModel, ThePublishedMaglevEquationsLoopIsUnstableWithoutDelay) {
  const Scenario s = load_scenario(std::string(HIL_SOURCE_DIR) + "/scenarios/maglev_thesis.toml");
  const DelayPrediction p = predict_delay_margin(s);
  EXPECT_GT(p.loop.spectral_radius, 1.0);
  EXPECT_FALSE(p.loop.eigenvalue_margin_s);
}

const char* kRig = R"(
[plant]
type = "linear_state_space"
[plant.params]
states = ["x"]
inputs = ["u"]
outputs = ["y"]
A = [[0.0]]
B = [[1.0]]
C = [[1.0]]
D = [[0.0]]
[[device]]
name = "Dev1"
type = "pci6221"
[[wire]]
from = "Dev1.ao0"
to = "plant.u"
[[wire]]
from = "plant.y"
to = "Dev1.ai0"
[controller_model]
)";

std::string error_of(const std::string& model) {
  try {
    parse_scenario(std::string(kRig) + model, "rig.toml");
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

TEST(ControllerModel, ABrokenModelFailsAtLoadNamingTheKey) {
  const std::string ok = "sample_s = 0.001\ninput = \"Dev1.ai0\"\noutput = \"Dev1.ao0\"\n";
  EXPECT_EQ(error_of(ok + "num = [20.0]\nden = [1.0]\n"), "");
  EXPECT_EQ(error_of(ok + "sos = [[20.0, 0, 0, 1, 0, 0]]\n"), "");
  auto has = [](const std::string& what, const std::string& part) {
    EXPECT_NE(what.find(part), std::string::npos) << what;
  };
  has(error_of(ok + "num = [20.0]\nden = [0.0, 1.0]\n"), "rig.toml:26:");
  has(error_of(ok + "num = [20.0]\nden = [0.0, 1.0]\n"), "key 'controller_model.den': den[0]");
  has(error_of(ok + "sos = [[20.0, 0, 0, 1, 0]]\n"), "key 'controller_model.sos': section 0 has 5");
  has(error_of(ok + "sos = [[20.0, 0, 0, 0, 1, 0]]\n"), "section 0: a0 must not be 0");
  has(error_of(ok + "num = [nan]\nden = [1.0]\n"), "key 'controller_model.num': entry 0 is nan");
  has(error_of(ok + "num = [20.0]\n"), "key 'controller_model.den'");
  has(error_of(ok + "num = [1.0]\nden = [1.0]\nsos = [[1, 0, 0, 1, 0, 0]]\n"), "not both");
  EXPECT_EQ(error_of(ok + "num = []\nden = []\nsos = [[1, 0, 0, 1, 0, 0]]\n"), "");
  has(error_of(ok + "num = [1.0]\nden = []\n"), "key 'controller_model.den': num and den");
  has(error_of(ok + "num = []\nden = []\n"), "key 'controller_model.num': declare C(z)");
  has(error_of(ok + "num = [1.0]\nden = [1.0]\nnumerator = [1.0]\n"),
      "key 'controller_model.numerator': unknown key");
  has(error_of("sample_s = 0.001\ninput = \"Dev1.ai1\"\noutput = \"Dev1.ao0\"\nnum = [1.0]\nden = "
               "[1.0]\n"),
      "rig.toml:23:9: key 'controller_model.input': \"Dev1.ai1\" is not a device input a wire "
      "feeds (did you mean \"Dev1.ai0\"?)");
  has(error_of("sample_s = 0.001\ninput = \"Dev1.ai0\"\noutput = \"plant.y\"\nnum = [1.0]\nden = "
               "[1.0]\n"),
      "key 'controller_model.output'");
  has(error_of("input = \"Dev1.ai0\"\noutput = \"Dev1.ao0\"\nnum = [1.0]\nden = [1.0]\n"),
      "key 'controller_model.sample_s'");
}

}  // namespace
}  // namespace hil::emulator
