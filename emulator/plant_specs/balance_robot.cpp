// SPDX-License-Identifier: MIT
// The balancing robot (plants/balance_robot.hpp) as a plant type: its spec, initial conditions and
// IMU mount, factory and record.
#include "emulator/plant_adapter.hpp"

#include <numbers>

#include <fmt/format.h>
#include <Eigen/Geometry>

#include "emulator/params.hpp"
#include "plants/balance_robot.hpp"

namespace hil::emulator {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

Eigen::Matrix3d rotation_deg(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw * kDeg, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch * kDeg, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll * kDeg, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

using Events = std::vector<PlantModel::ConstraintEvent>;

/// The balancing robot (plants/balance_robot.hpp) with two discrete states: fallen (0 upright,
/// ±1 lying on the floor) and the time left until a hand lets go of the body.
struct BalanceRobotSpec {
  using Plant = plants::BalanceRobot;
  using Continuous = Plant::State<double>;
  using Input = Plant::Input<double>;
  static constexpr std::array<std::string_view, 8> kStates{
      "x_m",     "x_rate_mps",     "tilt_rad", "tilt_rate_radps",
      "yaw_rad", "yaw_rate_radps", "fallen",   "held_s"};
  static constexpr std::array<std::string_view, 2> kInputs{"left_voltage_v", "right_voltage_v"};
  static constexpr std::array<std::string_view, 18> kOutputs{
      "left_angle_rad", "right_angle_rad", "left_rate_radps", "right_rate_radps",
      "left_current_a", "right_current_a", "tilt_deg",        "x_m",
      kImuOutputs[0],   kImuOutputs[1],    kImuOutputs[2],    kImuOutputs[3],
      kImuOutputs[4],   kImuOutputs[5],    kImuOutputs[6],    kImuOutputs[7],
      kImuOutputs[8],   kImuOutputs[9]};
  static constexpr std::array<std::string_view, 1> kEvents{"fell"};
  using Discrete = std::array<double, 2>;  // fallen, held_s

  plants::BalanceRobotParams params;
  Plant plant{params};
  Continuous initial_x = Continuous::Zero();
  Eigen::Vector3d mount_m{0.0, 0.0, 0.15};
  Eigen::Matrix3d sensor_from_body = Eigen::Matrix3d::Identity();
  Eigen::Vector3d field_ut{20.0, 0.0, -45.0};
  double die_temperature_c = 25.0;
  double hold_s = 0.0;  ///< the body is held at its initial tilt until then

  Continuous initial() const { return initial_x; }
  Discrete initial_discrete() const { return {0.0, hold_s}; }
  /// Lying on the floor or held by a hand, the body's tilt is fixed and only the wheels move.
  Continuous derivative(const Continuous& x, const Input& u, const Discrete& d) const {
    return (d[0] != 0.0 || d[1] > 0.0) ? plant.fallen_derivative(x, u) : plant.derivative(x, u);
  }
  void after_step(Continuous&, const Continuous&, Discrete& d, double h) const {
    d[1] = std::max(0.0, d[1] - h);
  }
  Events constrain(Continuous& x, Discrete& d) const {
    const double limit = params.fall_angle_deg * kDeg;
    if (d[0] != 0.0 || std::abs(x(Plant::kTilt)) < limit) return {};
    d[0] = x(Plant::kTilt) > 0 ? 1.0 : -1.0;
    x(Plant::kTilt) = d[0] * limit;  // the body rests on the floor
    x(Plant::kTiltRate) = 0.0;
    return {{"fell",
             fmt::format("body reached the floor at {:+.1f} deg", d[0] * params.fall_angle_deg)}};
  }
  std::array<double, 18> measure(const Continuous& s, const Input& u, const Discrete& disc) const {
    const Continuous d = derivative(s, u, disc);
    const auto travel = plant.wheel_travel(s);
    const auto speed = plant.wheel_speed(s);
    const auto current = plant.motor_current(s, u);
    const auto imu = plant.imu(s, d, mount_m, sensor_from_body, field_ut);
    const double r = params.wheel_radius_m;
    return {travel[0] / r,
            travel[1] / r,
            speed[0] / r,
            speed[1] / r,
            current[0],
            current[1],
            s(Plant::kTilt) / kDeg,
            s(Plant::kX),
            imu.specific_force_mps2.x(),
            imu.specific_force_mps2.y(),
            imu.specific_force_mps2.z(),
            imu.angular_rate_radps.x(),
            imu.angular_rate_radps.y(),
            imu.angular_rate_radps.z(),
            imu.field.x(),
            imu.field.y(),
            imu.field.z(),
            die_temperature_c};
  }
  /// Upright and at rest, on its own (not fallen, not held); the flag states are constants.
  std::optional<PlantModel::Jacobians> jacobians() const {
    const plants::Linearization lin = plant.linearize();
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(8, 8), B = Eigen::MatrixXd::Zero(8, 2);
    A.topLeftCorner(6, 6) = lin.A;
    B.topRows(6) = lin.B;
    return PlantModel::Jacobians{
        std::vector<double>(8, 0.0), {0.0, 0.0}, matrix_rows(A), matrix_rows(B)};
  }
};

/// What a balancing-robot run starts from and where its IMU sits (beside the plant's parameters).
struct RobotSetup {
  double initial_tilt_rad = 0.0, initial_tilt_rate_radps = 0.0, initial_x_m = 0.0,
         initial_yaw_rad = 0.0;
  std::array<double, 3> imu_mount_m{0.0, 0.0, 0.15};
  double imu_roll_deg = 0.0, imu_pitch_deg = 0.0, imu_yaw_deg = 0.0;
  std::array<double, 3> field_ut{20.0, 0.0, -45.0};
  double die_temperature_c = 25.0;
  double hold_s = 0.0;
};
constexpr std::array<Param<RobotSetup>, 11> kRobotSetup{{
    {"initial_tilt_deg", &RobotSetup::initial_tilt_rad, -89.0, 89.0, "deg",
     "tilt at t = 0 (inside fall_angle_deg)", kDeg},
    {"initial_tilt_rate_dps", &RobotSetup::initial_tilt_rate_radps, -1e4, 1e4, "deg/s",
     "tilt rate at t = 0", kDeg},
    {"initial_x_m", &RobotSetup::initial_x_m, -1e6, 1e6, "m", "position at t = 0"},
    {"initial_yaw_deg", &RobotSetup::initial_yaw_rad, -360.0, 360.0, "deg", "heading at t = 0",
     kDeg},
    {"imu_mount_m", &RobotSetup::imu_mount_m, -1e3, 1e3, "m",
     "the IMU's position in the body frame (from the axle)"},
    {"imu_roll_deg", &RobotSetup::imu_roll_deg, -360.0, 360.0, "deg",
     "the IMU's rotation from the body frame about X"},
    {"imu_pitch_deg", &RobotSetup::imu_pitch_deg, -360.0, 360.0, "deg", "about Y"},
    {"imu_yaw_deg", &RobotSetup::imu_yaw_deg, -360.0, 360.0, "deg", "about Z"},
    {"field_ut", &RobotSetup::field_ut, -1e4, 1e4, "uT",
     "the local field, world frame (X north, Y west, Z up)"},
    {"die_temperature_c", &RobotSetup::die_temperature_c, -40.0, 85.0, "degC",
     "the IMU's die temperature"},
    {"hold_s", &RobotSetup::hold_s, 0.0, 1e6, "s", "a hand holds the body at its initial tilt"},
}};

std::unique_ptr<PlantModel> make_balance_robot(Options& params) {
  BalanceRobotSpec c;
  read_params<plants::BalanceRobotParams>(params, plants::kBalanceRobotParams, c.params);
  RobotSetup s;
  read_params<RobotSetup>(params, kRobotSetup, s);
  params.finish();
  if (std::abs(s.initial_tilt_rad) >= c.params.fall_angle_deg * kDeg)
    params.fail("initial_tilt_deg", "starts at or beyond fall_angle_deg");
  c.initial_x(plants::BalanceRobot::kTilt) = s.initial_tilt_rad;
  c.initial_x(plants::BalanceRobot::kTiltRate) = s.initial_tilt_rate_radps;
  c.initial_x(plants::BalanceRobot::kX) = s.initial_x_m;
  c.initial_x(plants::BalanceRobot::kYaw) = s.initial_yaw_rad;
  c.mount_m = Eigen::Vector3d(s.imu_mount_m[0], s.imu_mount_m[1], s.imu_mount_m[2]);
  c.sensor_from_body = rotation_deg(s.imu_roll_deg, s.imu_pitch_deg, s.imu_yaw_deg).transpose();
  c.field_ut = Eigen::Vector3d(s.field_ut[0], s.field_ut[1], s.field_ut[2]);
  c.die_temperature_c = s.die_temperature_c;
  c.hold_s = s.hold_s;
  c.plant = plants::BalanceRobot(c.params);
  return std::make_unique<PlantAdapter<BalanceRobotSpec>>(std::move(c));
}

}  // namespace

/// The robot's report plots: the tilt and the wheels, the MD25's drive, what the IMU measures.
constexpr std::array<PlotDoc, 5> kRobotPlots{{
    {"Tilt", "deg", 180.0 / std::numbers::pi, "x.tilt_rad"},
    {"Wheel speeds", "rad/s", 1.0, "y.left_rate_radps y.right_rate_radps"},
    {"Motor volts", "V", 1.0, "u.left_voltage_v u.right_voltage_v"},
    {"IMU gyro", "rad/s", 1.0, "y.imu_gyro_x_radps y.imu_gyro_y_radps y.imu_gyro_z_radps"},
    {"IMU accel", "m/s²", 1.0, "y.imu_accel_x_mps2 y.imu_accel_y_mps2 y.imu_accel_z_mps2"},
}};

extern constinit const PlantType kBalanceRobotPlant{
    "balance_robot",
    "two-wheeled balancing robot (thesis seed 000)",
    &make_balance_robot,
    [] {
      return join_docs(describe_params<plants::BalanceRobotParams>(plants::kBalanceRobotParams,
                                                                   plants::BalanceRobotParams{}),
                       describe_params<RobotSetup>(kRobotSetup, RobotSetup{}));
    },
    kRobotPlots,
};

}  // namespace hil::emulator
