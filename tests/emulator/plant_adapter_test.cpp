// SPDX-License-Identifier: MIT
// The generic plant adapter (emulator/plant_adapter.hpp) on the smallest plant there is: a
// first-order lag τ ẋ = u − x with a hold timer. Adding a plant is this spec, its parameter table
// and one line in the plant factory map (emulator/plant_models.cpp) — docs/adding-a-plant.md.
#include "emulator/plant_adapter.hpp"

#include "emulator/params.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace hil::emulator {
namespace {

/// τ ẋ = u − x, y = x; held (the timer runs), x stays put; reaching 1 is a "saturated" event.
struct LagSpec {
  using Continuous = Eigen::Matrix<double, 1, 1>;
  using Input = Eigen::Matrix<double, 1, 1>;
  static constexpr std::array<std::string_view, 2> kStates{"x", "held_s"};
  static constexpr std::array<std::string_view, 1> kInputs{"u"};
  static constexpr std::array<std::string_view, 1> kOutputs{"y"};
  static constexpr std::array<std::string_view, 1> kEvents{"saturated"};
  using Discrete = std::array<double, 1>;

  double tau_s = 0.5;
  double hold_s = 0.0;
  Continuous initial() const { return Continuous::Zero(); }
  Discrete initial_discrete() const { return {hold_s}; }
  Continuous derivative(const Continuous& x, const Input& u, const Discrete&) const {
    return (u - x) / tau_s;
  }
  void after_step(Continuous& x, const Continuous& before, Discrete& d, double h) const {
    if (d[0] <= 0.0) return;
    d[0] = std::max(0.0, d[0] - h);
    x = before;
  }
  std::vector<PlantModel::ConstraintEvent> constrain(Continuous& x, Discrete&) const {
    if (x(0) < 1.0) return {};
    x(0) = 1.0;
    return {{"saturated", "x reached 1"}};
  }
  std::array<double, 1> measure(const Continuous& x, const Input&, const Discrete&) const {
    return {x(0)};
  }
  std::optional<PlantModel::Jacobians> jacobians() const {
    return PlantModel::Jacobians{{0.0}, {0.0}, {{-1.0 / tau_s}}, {{1.0 / tau_s}}};
  }
};

/// The lag's parameters, once: the scenario reader, the validation and `hil types` use this table.
constexpr std::array<Param<LagSpec>, 2> kLagParams{{
    {"tau_ms", &LagSpec::tau_s, 0.1, 1e6, "ms", "the time constant", 1.0, 1000.0},
    {"hold_s", &LagSpec::hold_s, 0.0, 1e6, "s", "x is held until then"},
}};

TEST(PlantAdapterTest, TheParameterTableReadsChecksAndDescribesTheSpec) {
  Options o = options_from_assignments({"tau_ms=250"});
  LagSpec lag;
  read_params<LagSpec>(o, kLagParams, lag);
  o.finish();
  EXPECT_DOUBLE_EQ(lag.tau_s, 0.25);  // ms in the file, s in the spec
  EXPECT_EQ(lag.hold_s, 0.0);         // the struct's default
  Options bad = options_from_assignments({"tau_ms=0.01"});
  try {
    read_params<LagSpec>(bad, kLagParams, lag);
    FAIL() << "accepted";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("'tau_ms'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("outside 0.1..1000000"), std::string::npos) << e.what();
  }
  LagSpec wrong;
  wrong.tau_s = 2e4;  // 2e7 ms
  EXPECT_THROW(plants::validate_params<LagSpec>(kLagParams, wrong, "lag parameter"),
               std::invalid_argument);
  const auto docs = describe_params<LagSpec>(kLagParams, LagSpec{});
  ASSERT_EQ(docs.size(), 2u);
  EXPECT_EQ(docs[0].default_value, "500");  // 0.5 s in ms
  EXPECT_EQ(docs[0].unit, "ms");
}

TEST(PlantAdapterTest, NamesStatesAndEventsComeFromTheSpecOnce) {
  const PlantAdapter<LagSpec> lag(LagSpec{});
  ASSERT_EQ(lag.state_names().size(), 2u);
  EXPECT_EQ(lag.state_names()[1], "held_s");
  EXPECT_EQ(lag.input_names()[0], "u");
  EXPECT_EQ(lag.output_names()[0], "y");
  EXPECT_EQ(lag.event_kinds()[0], "saturated");
  EXPECT_EQ(lag.initial_state(), (std::vector<double>{0.0, 0.0}));
}

TEST(PlantAdapterTest, Rk4StepResponseMatchesTheExactSolution) {
  const PlantAdapter<LagSpec> lag(LagSpec{});
  std::vector<double> x = lag.initial_state(), y;
  const std::vector<double> u{0.8};
  for (int i = 0; i < 500; ++i) lag.step(x, u, 1e-3);  // 0.5 s = one time constant
  lag.measure(x, u, y);
  EXPECT_NEAR(y[0], 0.8 * (1.0 - std::exp(-1.0)), 1e-12);
}

TEST(PlantAdapterTest, DiscreteStatesHoldAndConstraintsReportEvents) {
  const PlantAdapter<LagSpec> lag(LagSpec{0.5, 0.1});
  std::vector<double> x = lag.initial_state();
  const std::vector<double> u{2.0};
  for (int i = 0; i < 100; ++i) lag.step(x, u, 1e-3);
  EXPECT_EQ(x[0], 0.0);  // held for 0.1 s
  EXPECT_NEAR(x[1], 0.0, 1e-12);
  lag.step(x, u, 1e-3);
  EXPECT_GT(x[0], 0.0);  // released
  std::vector<PlantModel::ConstraintEvent> events;
  for (int i = 0; i < 2000 && events.empty(); ++i) {
    lag.step(x, u, 1e-3);
    events = lag.constrain(x);
  }
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].kind, "saturated");
  EXPECT_EQ(x[0], 1.0);
  const auto lin = linearize_plant(lag, "lag");
  EXPECT_EQ(lin.A, (std::vector<std::vector<double>>{{-2.0}}));
  EXPECT_NEAR(lin.eigenvalues[0].first, -2.0, 1e-12);
}

}  // namespace
}  // namespace hil::emulator
