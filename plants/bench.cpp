// SPDX-License-Identifier: MIT
#include "plants/bench.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include <Eigen/Geometry>

namespace hil::plants {
namespace {
[[noreturn]] void bad(const std::string& name, const std::string& why) {
  throw std::invalid_argument("plant parameter '" + name + "' " + why);
}
}  // namespace

void Emg30Params::validate() const {
  validate_params<Emg30Params>(kEmg30Params, *this, "plant parameter", "motor.");
  if (!(coulomb_smoothing_radps > 0)) bad("motor.coulomb_smoothing_radps", "must be > 0");
}

double Emg30Params::steady_rate(double voltage) const {
  // Bisection on acceleration(voltage, ω) = 0, which is monotonically decreasing in ω.
  double lo = -100.0, hi = 100.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (acceleration(voltage, mid) > 0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

void BenchParams::validate() const {
  motor.validate();
  validate_params<BenchParams>(kBenchParams, *this, "plant parameter");
  if (!(gravity_mps2 > 0)) bad("gravity_mps2", "must be > 0");
}

Bench::Bench(BenchParams params) : params_(params) {
  params_.validate();
  const double k = std::numbers::pi / 180.0;
  const Eigen::Matrix3d world_from_sensor =
      (Eigen::AngleAxisd(params_.imu_yaw_deg * k, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(params_.imu_pitch_deg * k, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(params_.imu_roll_deg * k, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  sensor_from_world_ = world_from_sensor.transpose();
}

Bench::Measurement Bench::measure(const State<double>& x, const Input<double>& u) const {
  Measurement m;
  m.wheel_angle_rad = {x(kLeftAngle), x(kRightAngle)};
  m.wheel_rate_radps = {x(kLeftRate), x(kRightRate)};
  m.motor_current_a = {params_.motor.current(u(0), x(kLeftRate)),
                       params_.motor.current(u(1), x(kRightRate))};
  // Specific force of a body at rest: the support pushes up with +g.
  const Eigen::Vector3d f = sensor_from_world_ * Eigen::Vector3d(0, 0, params_.gravity_mps2);
  const Eigen::Vector3d b =
      sensor_from_world_ *
      Eigen::Vector3d(params_.field_ut[0], params_.field_ut[1], params_.field_ut[2]);
  m.imu_specific_force_mps2 = {f.x(), f.y(), f.z()};
  m.imu_angular_rate_radps = {0.0, 0.0, 0.0};
  m.imu_field_ut = {b.x(), b.y(), b.z()};
  m.imu_temperature_c = params_.die_temperature_c;
  return m;
}

}  // namespace hil::plants
