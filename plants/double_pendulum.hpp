// SPDX-License-Identifier: MIT
// Two-stage inverted pendulum on a ball-screw cart (docs/references/rigs.md §2, Lagrange form).
// State [x0, ẋ0, θ1, θ̇1, θ2, θ̇2]: cart position [m], rod angles from upright [rad], both
// absolute (θ2 is rod 2's angle to the vertical, not to rod 1). Input v: the amplifier's
// control voltage relative to its stop point [V]. The identified drive gives the cart force
// F − c0 ẋ0 = k2 v − (c0 + k1 k3) ẋ0, so `drive_damping` is the sum c0 + k1 k3.
//   M(θ) q̈ = rhs(q, q̇, v) with
//   M = [m0+m1+m2         a cos θ1          m2 l2 cos θ2
//        a cos θ1         m1 l1² + m2 L1² + J1   m2 L1 l2 cos(θ1−θ2)
//        m2 l2 cos θ2     m2 L1 l2 cos(θ1−θ2)    m2 l2² + J2 ],   a = m1 l1 + m2 L1
//   rhs = [k2 v − d ẋ0 + a sin θ1 θ̇1² + m2 l2 sin θ2 θ̇2²
//          −m2 L1 l2 sin(θ1−θ2) θ̇2² + a g sin θ1 − c1 θ̇1
//           m2 L1 l2 sin(θ1−θ2) θ̇1² + m2 g l2 sin θ2 − c2 θ̇2]
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <Eigen/LU>

#include "plants/linearize.hpp"
#include "plants/param_table.hpp"

namespace hil::plants {

struct DoublePendulumParams {
  // Thesis table 1 (docs/references/rigs.md §2).
  double gravity_mps2 = 9.81;
  double cart_mass_kg = 1.0;            ///< m0
  double rod1_mass_kg = 0.3;            ///< m1
  double rod2_mass_kg = 0.3;            ///< m2
  double rod1_length_m = 0.3;           ///< L1 (pivot to elbow)
  double rod1_com_m = 0.15;             ///< l1
  double rod2_com_m = 0.3;              ///< l2 (elbow to rod 2's centre of mass)
  double rod1_inertia_kgm2 = 0.0034;    ///< J1 about its centre of mass
  double rod2_inertia_kgm2 = 0.0117;    ///< J2
  double joint1_friction_nms = 0.0011;  ///< c1
  double joint2_friction_nms = 0.0004;  ///< c2
  // Identified drive.
  double drive_gain_n_per_v = 28.3873;       ///< k2
  double drive_damping_ns_per_m = 185.1620;  ///< c0 + k1 k3
  double motor_rad_per_m = 157.0796;         ///< k1 = 2π / 0.04 m
  // Constraint.
  double travel_limit_m = 0.25;  ///< the cart's end stops at ±this
  void validate() const;         ///< Throws std::invalid_argument naming the parameter.
};

/// DoublePendulumParams as a scenario's [plant.params] names them (docs/types.md).
inline constexpr std::array<Param<DoublePendulumParams>, 15> kDoublePendulumParams{{
    {"gravity_mps2", &DoublePendulumParams::gravity_mps2, 0.1, 100.0, "m/s^2", "g"},
    {"cart_mass_kg", &DoublePendulumParams::cart_mass_kg, 1e-6, 1e3, "kg", "m0"},
    {"rod1_mass_kg", &DoublePendulumParams::rod1_mass_kg, 1e-6, 1e3, "kg", "m1"},
    {"rod2_mass_kg", &DoublePendulumParams::rod2_mass_kg, 1e-6, 1e3, "kg", "m2"},
    {"rod1_length_m", &DoublePendulumParams::rod1_length_m, 1e-4, 10.0, "m", "L1: pivot to elbow"},
    {"rod1_com_m", &DoublePendulumParams::rod1_com_m, 1e-4, 10.0, "m",
     "l1: pivot to rod 1's centre of mass (<= rod1_length_m)"},
    {"rod2_com_m", &DoublePendulumParams::rod2_com_m, 1e-4, 10.0, "m",
     "l2: elbow to rod 2's centre of mass"},
    {"rod1_inertia_kgm2", &DoublePendulumParams::rod1_inertia_kgm2, 0.0, 1e3, "kg m^2",
     "J1 about its centre of mass"},
    {"rod2_inertia_kgm2", &DoublePendulumParams::rod2_inertia_kgm2, 0.0, 1e3, "kg m^2",
     "J2 about its centre of mass"},
    {"joint1_friction_nms", &DoublePendulumParams::joint1_friction_nms, 0.0, 1e3, "N m s", "c1"},
    {"joint2_friction_nms", &DoublePendulumParams::joint2_friction_nms, 0.0, 1e3, "N m s", "c2"},
    {"drive_gain_n_per_v", &DoublePendulumParams::drive_gain_n_per_v, -1e4, 1e4, "N/V",
     "k2: cart force per volt of Sabertooth control voltage"},
    {"drive_damping_ns_per_m", &DoublePendulumParams::drive_damping_ns_per_m, 0.0, 1e5, "N s/m",
     "c0 + k1 k3: the drive's damping of the cart"},
    {"motor_rad_per_m", &DoublePendulumParams::motor_rad_per_m, 1e-3, 1e6, "rad/m",
     "k1: motor shaft angle per metre of cart travel"},
    {"travel_limit_m", &DoublePendulumParams::travel_limit_m, 1e-3, 100.0, "m",
     "the cart's end stops at ±this (end_stop events)"},
}};

class DoublePendulum final {
 public:
  static constexpr int kNumStates = 6, kNumInputs = 1;
  enum StateIndex : int { kX, kXRate, kTheta1, kTheta1Rate, kTheta2, kTheta2Rate };
  template <typename T>
  using State = Eigen::Matrix<T, kNumStates, 1>;
  template <typename T>
  using Input = Eigen::Matrix<T, kNumInputs, 1>;

  explicit DoublePendulum(DoublePendulumParams params);
  [[nodiscard]] const DoublePendulumParams& params() const { return p_; }

  template <typename T>
  Eigen::Matrix<T, 3, 3> mass_matrix(const State<T>& x) const {
    using std::cos;
    const double a = p_.rod1_mass_kg * p_.rod1_com_m + p_.rod2_mass_kg * p_.rod1_length_m;
    const double b = p_.rod2_mass_kg * p_.rod1_length_m * p_.rod2_com_m;
    const double m2l2 = p_.rod2_mass_kg * p_.rod2_com_m;
    const T c1 = cos(x(kTheta1)), c2 = cos(x(kTheta2)), c12 = cos(x(kTheta1) - x(kTheta2));
    Eigen::Matrix<T, 3, 3> M;
    M << T(total_mass()), a * c1, m2l2 * c2,  //
        a * c1, T(j1()), b * c12,             //
        m2l2 * c2, b * c12, T(j2());
    return M;
  }

  template <typename T>
  State<T> derivative(const State<T>& x, const Input<T>& u) const {
    using std::sin;
    const double g = p_.gravity_mps2;
    const double a = p_.rod1_mass_kg * p_.rod1_com_m + p_.rod2_mass_kg * p_.rod1_length_m;
    const double b = p_.rod2_mass_kg * p_.rod1_length_m * p_.rod2_com_m;
    const double m2l2 = p_.rod2_mass_kg * p_.rod2_com_m;
    const T s1 = sin(x(kTheta1)), s2 = sin(x(kTheta2)), s12 = sin(x(kTheta1) - x(kTheta2));
    const T& w1 = x(kTheta1Rate);
    const T& w2 = x(kTheta2Rate);
    Eigen::Matrix<T, 3, 1> rhs;
    rhs(0) = p_.drive_gain_n_per_v * u(0) - p_.drive_damping_ns_per_m * x(kXRate) +
             a * s1 * w1 * w1 + m2l2 * s2 * w2 * w2;
    rhs(1) = -b * s12 * w2 * w2 + a * g * s1 - p_.joint1_friction_nms * w1;
    rhs(2) = b * s12 * w1 * w1 + m2l2 * g * s2 - p_.joint2_friction_nms * w2;
    const Eigen::Matrix<T, 3, 1> acc = mass_matrix(x).partialPivLu().solve(rhs);
    State<T> d;
    d << x(kXRate), acc(0), w1, acc(1), w2, acc(2);
    return d;
  }

  /// A and B at (x0, u0) (upright and at rest by default) by automatic differentiation.
  [[nodiscard]] Linearization linearize(const State<double>& x0 = State<double>::Zero(),
                                        const Input<double>& u0 = Input<double>::Zero()) const {
    return plants::linearize(*this, x0, u0);
  }

  /// The cart hitting an end stop: an inelastic impact that stops the cart. The stop's impulse
  /// acts on the cart coordinate only, so the rods' rates change with it (M Δq̇ = e0 λ).
  /// Returns true if `x` was at or beyond a stop moving outward (and is now on the stop).
  bool end_stop(State<double>& x) const;

  [[nodiscard]] double total_mass() const;  ///< m0 + m1 + m2
  [[nodiscard]] double j1() const;          ///< m1 l1² + m2 L1² + J1
  [[nodiscard]] double j2() const;          ///< m2 l2² + J2
  /// Kinetic + potential energy of the cart and rods [J] (conserved without drive and friction).
  [[nodiscard]] double energy(const State<double>& x) const;

 private:
  DoublePendulumParams p_;
};

}  // namespace hil::plants
