// SPDX-License-Identifier: MIT
// The "bench" rig: two EMG30 motors turning free wheels, and an IMU on a fixed mount.
//   x = [θ_L, ω_L, θ_R, ω_R],  u = [V_L, V_R];  θ̇ = ω,  ω̇ = EMG30 dynamics (emg30.hpp).
// The mount is static: the accelerometer sees −g rotated into the sensor frame (+1 g on Z when
// level and face up), the gyro sees zero, the magnetometer the local field rotated likewise.
#pragma once

#include <array>

#include <Eigen/Core>

#include "plants/emg30.hpp"

namespace hil::plants {

struct BenchParams {
  Emg30Params motor;
  double imu_roll_deg =
      0.0;  ///< Rotation about world X [deg]; sensor = Rz(yaw) Ry(pitch) Rx(roll).
  double imu_pitch_deg = 0.0;  ///< About world Y [deg].
  double imu_yaw_deg = 0.0;    ///< About world Z (up) [deg].
  /// Local field in the world frame (X north, Y west, Z up) [µT]. Default: a mid-latitude
  /// northern field, 20 µT horizontal, 45 µT downward.
  std::array<double, 3> field_ut{20.0, 0.0, -45.0};
  double gravity_mps2 = 9.80665;
  double die_temperature_c = 25.0;
  void validate() const;
};

/// BenchParams as a scenario's [plant.params] names them (the motor's: kEmg30Params, under
/// [plant.params.motor]; docs/types.md).
inline constexpr std::array<Param<BenchParams>, 5> kBenchParams{{
    {"imu_roll_deg", &BenchParams::imu_roll_deg, -360.0, 360.0, "deg",
     "the IMU mount about world X (sensor = Rz(yaw) Ry(pitch) Rx(roll))"},
    {"imu_pitch_deg", &BenchParams::imu_pitch_deg, -360.0, 360.0, "deg", "about world Y"},
    {"imu_yaw_deg", &BenchParams::imu_yaw_deg, -360.0, 360.0, "deg", "about world Z (up)"},
    {"field_ut", &BenchParams::field_ut, -1e4, 1e4, "uT",
     "the local field, world frame (X north, Y west, Z up)"},
    {"die_temperature_c", &BenchParams::die_temperature_c, -40.0, 85.0, "degC",
     "the IMU's die temperature"},
}};

class Bench final {
 public:
  static constexpr int kNumStates = 4, kNumInputs = 2;
  enum StateIndex : int { kLeftAngle, kLeftRate, kRightAngle, kRightRate };
  template <typename T>
  using State = Eigen::Matrix<T, kNumStates, 1>;
  template <typename T>
  using Input = Eigen::Matrix<T, kNumInputs, 1>;

  /// What the devices consume, SI units.
  struct Measurement {
    std::array<double, 2> wheel_angle_rad{};
    std::array<double, 2> wheel_rate_radps{};
    std::array<double, 2> motor_current_a{};
    std::array<double, 3> imu_specific_force_mps2{};  ///< Sensor frame.
    std::array<double, 3> imu_angular_rate_radps{};
    std::array<double, 3> imu_field_ut{};
    double imu_temperature_c = 25.0;
  };

  explicit Bench(BenchParams params);

  template <typename T>
  State<T> derivative(const State<T>& x, const Input<T>& u) const {
    State<T> xdot;
    xdot(kLeftAngle) = x(kLeftRate);
    xdot(kLeftRate) = params_.motor.acceleration(u(0), x(kLeftRate));
    xdot(kRightAngle) = x(kRightRate);
    xdot(kRightRate) = params_.motor.acceleration(u(1), x(kRightRate));
    return xdot;
  }
  [[nodiscard]] Measurement measure(const State<double>& x, const Input<double>& u) const;
  [[nodiscard]] const BenchParams& params() const { return params_; }

 private:
  BenchParams params_;
  Eigen::Matrix3d sensor_from_world_;
};

}  // namespace hil::plants
