// SPDX-License-Identifier: MIT
// The motor bench (plants/bench.hpp) as a plant type: its spec, factory and record.
#include "emulator/plant_adapter.hpp"

#include <fmt/format.h>

#include "emulator/params.hpp"
#include "plants/bench.hpp"

namespace hil::emulator {
namespace {

using Events = std::vector<PlantModel::ConstraintEvent>;

/// The motor bench (plants/bench.hpp): two free wheels and a static IMU mount.
struct BenchSpec {
  using Plant = plants::Bench;
  using Continuous = Plant::State<double>;
  using Input = Plant::Input<double>;
  static constexpr std::array<std::string_view, 4> kStates{"left_angle_rad", "left_rate_radps",
                                                           "right_angle_rad", "right_rate_radps"};
  static constexpr std::array<std::string_view, 2> kInputs{"left_voltage_v", "right_voltage_v"};
  static constexpr std::array<std::string_view, 16> kOutputs{
      "left_angle_rad", "right_angle_rad", "left_rate_radps", "right_rate_radps",
      "left_current_a", "right_current_a", kImuOutputs[0],    kImuOutputs[1],
      kImuOutputs[2],   kImuOutputs[3],    kImuOutputs[4],    kImuOutputs[5],
      kImuOutputs[6],   kImuOutputs[7],    kImuOutputs[8],    kImuOutputs[9]};
  static constexpr std::array<std::string_view, 0> kEvents{};
  using Discrete = std::array<double, 0>;

  Plant plant;
  Continuous initial() const { return Continuous::Zero(); }
  Discrete initial_discrete() const { return {}; }
  Continuous derivative(const Continuous& x, const Input& u, const Discrete&) const {
    return plant.derivative(x, u);
  }
  void after_step(Continuous&, const Continuous&, Discrete&, double) const {}
  Events constrain(Continuous&, Discrete&) const { return {}; }
  std::array<double, 16> measure(const Continuous& x, const Input& u, const Discrete&) const {
    const auto m = plant.measure(x, u);
    return {m.wheel_angle_rad[0],
            m.wheel_angle_rad[1],
            m.wheel_rate_radps[0],
            m.wheel_rate_radps[1],
            m.motor_current_a[0],
            m.motor_current_a[1],
            m.imu_specific_force_mps2[0],
            m.imu_specific_force_mps2[1],
            m.imu_specific_force_mps2[2],
            m.imu_angular_rate_radps[0],
            m.imu_angular_rate_radps[1],
            m.imu_angular_rate_radps[2],
            m.imu_field_ut[0],
            m.imu_field_ut[1],
            m.imu_field_ut[2],
            m.imu_temperature_c};
  }
  std::optional<PlantModel::Jacobians> jacobians() const { return std::nullopt; }
};

std::unique_ptr<PlantModel> make_bench(Options& params) {
  plants::BenchParams p;
  Options motor = params.table("motor");
  read_params<plants::Emg30Params>(motor, plants::kEmg30Params, p.motor);
  motor.finish();
  read_params<plants::BenchParams>(params, plants::kBenchParams, p);
  params.finish();
  return std::make_unique<PlantAdapter<BenchSpec>>(BenchSpec{plants::Bench(p)});
}

}  // namespace

extern constinit const PlantType kBenchPlant{
    "bench",
    "two EMG30 motors with free wheels and a fixed IMU mount",
    &make_bench,
    [] {
      return join_docs(
          describe_params<plants::BenchParams>(plants::kBenchParams, plants::BenchParams{}),
          describe_params<plants::Emg30Params>(plants::kEmg30Params, plants::Emg30Params{},
                                               "motor."));
    },
};

}  // namespace hil::emulator
