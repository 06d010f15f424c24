// SPDX-License-Identifier: MIT
// Two-wheel self-balancing robot (docs/references/rigs.md §1; thesis eqs. 3.13-3.17 with the two
// corrections noted there). Generalised coordinates: x = axle travel [m], φ = body tilt from
// upright [rad] (φ = θ_p − π; positive when the top leans toward −x), ψ = yaw [rad].
// With J = I_p + M_p l², β = 2M_w + 2I_w/r² + M_p, V_Σ = V_L + V_R (each motor half of the
// thesis's 2 k_m terms):
//   β ẍ − M_p l cos φ φ̈ = k_m V_Σ/(R r) − 2 k_m k_e ẋ/(R r²) − M_p l φ̇² sin φ
//   J φ̈ − M_p l cos φ ẍ = 2 k_m k_e ẋ/(R r) − k_m V_Σ/R + M_p g l sin φ
//   I_ψ ψ̈ = (D / 2r)(k_m/R) [(V_R − V_L) − k_e D ψ̇ / r],   I_ψ = I_z + (D²/2)(M_w + I_w/r²)
// As in the thesis, the motors' back-EMF and the encoders use the wheel speed over ground
// (ẋ_w / r), not the speed relative to the tilting body.
#pragma once

#include <array>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "plants/linearize.hpp"
#include "plants/param_table.hpp"

namespace hil::plants {

struct BalanceRobotParams {
  // Thesis table 4.1.
  double gravity_mps2 = 9.81;             ///< g
  double wheel_radius_m = 0.05;           ///< r
  double wheel_mass_kg = 0.13;            ///< M_w (each wheel)
  double body_mass_kg = 1.24;             ///< M_p
  double com_height_m = 0.213;            ///< l: wheel axle to body centre of mass
  double wheel_inertia_kgm2 = 0.0002899;  ///< I_w (each wheel)
  double body_inertia_kgm2 = 0.05626;     ///< I_p (pitch, about the centre of mass)
  double torque_nm_per_a = 0.2774;        ///< k_m
  double back_emf_vs_per_rad = 0.509;     ///< k_e
  double resistance_ohm = 7.101;          ///< R
  // Not in the thesis (ours, for the yaw degree of freedom).
  double track_width_m = 0.20;       ///< D: distance between the wheels.
  double yaw_inertia_kgm2 = 0.0052;  ///< I_z of the body about the vertical axis.
  // Constraint.
  double fall_angle_deg = 60.0;  ///< |φ| at which the body rests on the floor.
  void validate() const;         ///< Throws std::invalid_argument naming the parameter.
};

/// BalanceRobotParams as a scenario's [plant.params] names them (docs/types.md).
inline constexpr std::array<Param<BalanceRobotParams>, 13> kBalanceRobotParams{{
    {"gravity_mps2", &BalanceRobotParams::gravity_mps2, 0.1, 100.0, "m/s^2", "g"},
    {"wheel_radius_m", &BalanceRobotParams::wheel_radius_m, 1e-3, 10.0, "m", "r"},
    {"wheel_mass_kg", &BalanceRobotParams::wheel_mass_kg, 1e-6, 1e3, "kg", "M_w, each wheel"},
    {"body_mass_kg", &BalanceRobotParams::body_mass_kg, 1e-6, 1e3, "kg", "M_p"},
    {"com_height_m", &BalanceRobotParams::com_height_m, 1e-4, 10.0, "m",
     "l: wheel axle to the body's centre of mass"},
    {"wheel_inertia_kgm2", &BalanceRobotParams::wheel_inertia_kgm2, 1e-12, 1e3, "kg m^2",
     "I_w, each wheel"},
    {"body_inertia_kgm2", &BalanceRobotParams::body_inertia_kgm2, 1e-12, 1e3, "kg m^2",
     "I_p: pitch, about the centre of mass"},
    {"torque_nm_per_a", &BalanceRobotParams::torque_nm_per_a, 0.0, 1e3, "N m/A", "k_m"},
    {"back_emf_vs_per_rad", &BalanceRobotParams::back_emf_vs_per_rad, 0.0, 1e3, "V s/rad", "k_e"},
    {"resistance_ohm", &BalanceRobotParams::resistance_ohm, 1e-6, 1e6, "ohm", "R, each motor"},
    {"track_width_m", &BalanceRobotParams::track_width_m, 1e-3, 10.0, "m",
     "D: between the wheels (ours, for yaw)"},
    {"yaw_inertia_kgm2", &BalanceRobotParams::yaw_inertia_kgm2, 1e-12, 1e3, "kg m^2",
     "I_z: the body about the vertical (ours)"},
    {"fall_angle_deg", &BalanceRobotParams::fall_angle_deg, 1.0, 90.0, "deg",
     "|tilt| at which the body rests on the floor (a fell event)"},
}};

class BalanceRobot final {
 public:
  static constexpr int kNumStates = 6, kNumInputs = 2;
  enum StateIndex : int { kX, kXRate, kTilt, kTiltRate, kYaw, kYawRate };
  enum InputIndex : int { kLeftVoltage, kRightVoltage };
  template <typename T>
  using State = Eigen::Matrix<T, kNumStates, 1>;
  template <typename T>
  using Input = Eigen::Matrix<T, kNumInputs, 1>;

  explicit BalanceRobot(BalanceRobotParams params);
  [[nodiscard]] const BalanceRobotParams& params() const { return p_; }

  template <typename T>
  State<T> derivative(const State<T>& x, const Input<T>& u) const {
    using std::cos;
    using std::sin;
    const double r = p_.wheel_radius_m, R = p_.resistance_ohm, km = p_.torque_nm_per_a,
                 ke = p_.back_emf_vs_per_rad;
    const double mpl = p_.body_mass_kg * p_.com_height_m;
    const T s = sin(x(kTilt)), c = cos(x(kTilt));
    const T v_sum = u(kLeftVoltage) + u(kRightVoltage);
    Eigen::Matrix<T, 2, 2> M;
    M << T(beta()), -mpl * c, -mpl * c, T(j_body());
    Eigen::Matrix<T, 2, 1> rhs;
    rhs(0) = km * v_sum / (R * r) - 2.0 * km * ke * x(kXRate) / (R * r * r) -
             mpl * x(kTiltRate) * x(kTiltRate) * s;
    rhs(1) = 2.0 * km * ke * x(kXRate) / (R * r) - km * v_sum / R + mpl * p_.gravity_mps2 * s;
    const Eigen::Matrix<T, 2, 1> acc = M.ldlt().solve(rhs);
    const double D = p_.track_width_m;
    State<T> xdot;
    xdot(kX) = x(kXRate);
    xdot(kXRate) = acc(0);
    xdot(kTilt) = x(kTiltRate);
    xdot(kTiltRate) = acc(1);
    xdot(kYaw) = x(kYawRate);
    xdot(kYawRate) = (D / (2.0 * r)) * (km / R) *
                     ((u(kRightVoltage) - u(kLeftVoltage)) - ke * D * x(kYawRate) / r) /
                     yaw_inertia();
    return xdot;
  }

  /// A and B at (x0, u0) by automatic differentiation.
  [[nodiscard]] Linearization linearize(const State<double>& x0 = State<double>::Zero(),
                                        const Input<double>& u0 = Input<double>::Zero()) const {
    return plants::linearize(*this, x0, u0);
  }

  /// While the body lies on the floor: tilt fixed, only the wheels (and yaw) move.
  [[nodiscard]] State<double> fallen_derivative(const State<double>& x,
                                                const Input<double>& u) const;

  /// Wheel travel of each side: x_L = x − (D/2) ψ, x_R = x + (D/2) ψ [m].
  [[nodiscard]] std::array<double, 2> wheel_travel(const State<double>& x) const;
  [[nodiscard]] std::array<double, 2> wheel_speed(const State<double>& x) const;
  /// Motor currents i = (V − k_e ẋ_w / r) / R [A].
  [[nodiscard]] std::array<double, 2> motor_current(const State<double>& x,
                                                    const Input<double>& u) const;

  /// Kinematics of a point fixed to the body, for an IMU mounted there.
  struct ImuReading {
    Eigen::Vector3d specific_force_mps2;  ///< p̈ − g, in the sensor frame.
    Eigen::Vector3d angular_rate_radps;   ///< Body rate, in the sensor frame.
    Eigen::Vector3d field;                ///< A world vector (the Earth field) in the sensor frame.
  };
  /// `mount_m`: position in the body frame (x forward, y left, z along the body from the axle);
  /// `sensor_from_body`: the sensor's orientation; `xdot`: derivative at `x` (gives ẍ, φ̈, ψ̈).
  [[nodiscard]] ImuReading imu(const State<double>& x, const State<double>& xdot,
                               const Eigen::Vector3d& mount_m,
                               const Eigen::Matrix3d& sensor_from_body,
                               const Eigen::Vector3d& world_field) const;

  [[nodiscard]] double beta() const;    ///< 2M_w + 2I_w/r² + M_p
  [[nodiscard]] double j_body() const;  ///< I_p + M_p l²
  [[nodiscard]] double yaw_inertia() const;
  /// Kinetic + potential energy of the x-φ subsystem [J] (conserved without motors).
  [[nodiscard]] double energy(const State<double>& x) const;

 private:
  BalanceRobotParams p_;
};

}  // namespace hil::plants
