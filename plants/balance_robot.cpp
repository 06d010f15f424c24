// SPDX-License-Identifier: MIT
#include "plants/balance_robot.hpp"

#include <stdexcept>
#include <string>

#include <Eigen/Geometry>

namespace hil::plants {
void BalanceRobotParams::validate() const {
  validate_params<BalanceRobotParams>(kBalanceRobotParams, *this, "plant parameter");
}

BalanceRobot::BalanceRobot(BalanceRobotParams params) : p_(params) { p_.validate(); }

double BalanceRobot::beta() const {
  const double r = p_.wheel_radius_m;
  return 2.0 * p_.wheel_mass_kg + 2.0 * p_.wheel_inertia_kgm2 / (r * r) + p_.body_mass_kg;
}
double BalanceRobot::j_body() const {
  return p_.body_inertia_kgm2 + p_.body_mass_kg * p_.com_height_m * p_.com_height_m;
}
double BalanceRobot::yaw_inertia() const {
  const double r = p_.wheel_radius_m, D = p_.track_width_m;
  return p_.yaw_inertia_kgm2 + 0.5 * D * D * (p_.wheel_mass_kg + p_.wheel_inertia_kgm2 / (r * r));
}

BalanceRobot::State<double> BalanceRobot::fallen_derivative(const State<double>& x,
                                                            const Input<double>& u) const {
  State<double> d = derivative(x, u);
  const double r = p_.wheel_radius_m, R = p_.resistance_ohm, km = p_.torque_nm_per_a,
               ke = p_.back_emf_vs_per_rad;
  // The floor holds the body: φ̇ = φ̈ = 0 and the wheel equation loses its coupling term.
  d(kTilt) = 0.0;
  d(kTiltRate) = 0.0;
  d(kXRate) = (km * (u(0) + u(1)) / (R * r) - 2.0 * km * ke * x(kXRate) / (R * r * r)) / beta();
  return d;
}

std::array<double, 2> BalanceRobot::wheel_travel(const State<double>& x) const {
  const double h = 0.5 * p_.track_width_m * x(kYaw);
  return {x(kX) - h, x(kX) + h};
}

std::array<double, 2> BalanceRobot::wheel_speed(const State<double>& x) const {
  const double h = 0.5 * p_.track_width_m * x(kYawRate);
  return {x(kXRate) - h, x(kXRate) + h};
}

std::array<double, 2> BalanceRobot::motor_current(const State<double>& x,
                                                  const Input<double>& u) const {
  const auto v = wheel_speed(x);
  const double k = p_.back_emf_vs_per_rad / p_.wheel_radius_m;
  return {(u(0) - k * v[0]) / p_.resistance_ohm, (u(1) - k * v[1]) / p_.resistance_ohm};
}

BalanceRobot::ImuReading BalanceRobot::imu(const State<double>& x, const State<double>& xdot,
                                           const Eigen::Vector3d& mount_m,
                                           const Eigen::Matrix3d& sensor_from_body,
                                           const Eigen::Vector3d& world_field) const {
  const double phi = x(kTilt), dphi = x(kTiltRate), psi = x(kYaw), dpsi = x(kYawRate);
  const double ddphi = xdot(kTiltRate), ddpsi = xdot(kYawRate), ddx = xdot(kXRate), dx = x(kXRate);
  const double s = std::sin(phi), c = std::cos(phi);
  // World from body: yaw about Z, then the tilt, which turns the body's z axis toward −x.
  const Eigen::Matrix3d world_from_body = (Eigen::AngleAxisd(psi, Eigen::Vector3d::UnitZ()) *
                                           Eigen::AngleAxisd(-phi, Eigen::Vector3d::UnitY()))
                                              .toRotationMatrix();
  // Body-frame angular velocity and acceleration.
  const Eigen::Vector3d w(s * dpsi, -dphi, c * dpsi);
  const Eigen::Vector3d a(c * dphi * dpsi + s * ddpsi, -ddphi, -s * dphi * dpsi + c * ddpsi);
  // Axle acceleration in the world: along the heading, plus the turning (centripetal) term.
  const Eigen::Vector3d heading(std::cos(psi), std::sin(psi), 0.0),
      side(-std::sin(psi), std::cos(psi), 0.0);
  const Eigen::Vector3d axle_acc = ddx * heading + dx * dpsi * side;
  const Eigen::Vector3d point_acc =
      axle_acc + world_from_body * (a.cross(mount_m) + w.cross(w.cross(mount_m)));
  const Eigen::Vector3d f_world = point_acc + Eigen::Vector3d(0, 0, p_.gravity_mps2);
  const Eigen::Matrix3d sensor_from_world = sensor_from_body * world_from_body.transpose();
  return {sensor_from_world * f_world, sensor_from_body * w, sensor_from_world * world_field};
}

double BalanceRobot::energy(const State<double>& x) const {
  const double mpl = p_.body_mass_kg * p_.com_height_m;
  const double dx = x(kXRate), dphi = x(kTiltRate), c = std::cos(x(kTilt));
  return 0.5 * beta() * dx * dx - mpl * c * dx * dphi + 0.5 * j_body() * dphi * dphi +
         mpl * p_.gravity_mps2 * c;
}

}  // namespace hil::plants
