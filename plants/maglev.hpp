// SPDX-License-Identifier: MIT
// Magnetic levitation (docs/references/rigs.md §3): a steel ball under an electromagnet.
// State [x, ẋ, i]: gap from the magnet face to the ball [m] (down is positive), its rate [m/s],
// coil current [A]. Input e: coil voltage [V].
//   f = C (i/x)²          magnetic force
//   L di/dt = e − R i     coil
//   m ẍ = m g − f         ball
// Contacts: the ball stops at the magnet face (x = min_gap_m) and rests on the stand below
// (x = max_gap_m); both are the end of levitation ("lost").
#pragma once

#include <cmath>

#include <Eigen/Core>

#include "plants/linearize.hpp"
#include "plants/param_table.hpp"

namespace hil::plants {

struct MaglevParams {
  // Thesis table 3.1 (docs/references/rigs.md §3).
  double mass_kg = 0.068;                      ///< m
  double coil_resistance_ohm = 28.0;           ///< R
  double coil_inductance_h = 0.483;            ///< L
  double force_constant_nm2_per_a2 = 7.39e-5;  ///< C
  double gravity_mps2 = 9.81;
  double equilibrium_gap_m = 0.008;     ///< x0
  double equilibrium_current_a = 0.76;  ///< i0 (C (i0/x0)² = m g to 0.02 %)
  // Contacts (ours).
  double min_gap_m = 0.001;  ///< the magnet face (a spacer keeps the ball 1 mm away)
  double max_gap_m = 0.025;  ///< the stand the ball rests on
  void validate() const;     ///< Throws std::invalid_argument naming the parameter.
};

/// MaglevParams as a scenario's [plant.params] names them (docs/types.md).
inline constexpr std::array<Param<MaglevParams>, 9> kMaglevParams{{
    {"mass_kg", &MaglevParams::mass_kg, 1e-6, 1e3, "kg", "m: the ball"},
    {"coil_resistance_ohm", &MaglevParams::coil_resistance_ohm, 1e-6, 1e6, "ohm", "R"},
    {"coil_inductance_h", &MaglevParams::coil_inductance_h, 1e-9, 1e3, "H", "L"},
    {"force_constant_nm2_per_a2", &MaglevParams::force_constant_nm2_per_a2, 1e-12, 1.0, "N m^2/A^2",
     "C in f = C (i/x)^2"},
    {"gravity_mps2", &MaglevParams::gravity_mps2, 0.1, 100.0, "m/s^2", "g"},
    {"equilibrium_gap_m", &MaglevParams::equilibrium_gap_m, 1e-5, 1.0, "m",
     "x0: the linearisation's gap (between min_gap_m and max_gap_m)"},
    {"equilibrium_current_a", &MaglevParams::equilibrium_current_a, 1e-6, 1e3, "A",
     "i0: the current holding the ball at x0"},
    {"min_gap_m", &MaglevParams::min_gap_m, 1e-5, 1.0, "m",
     "the magnet face (ours; reaching it is a lost event)"},
    {"max_gap_m", &MaglevParams::max_gap_m, 1e-5, 1.0, "m",
     "the stand (ours; > min_gap_m; reaching it is a lost event)"},
}};

class Maglev final {
 public:
  static constexpr int kNumStates = 3, kNumInputs = 1;
  enum StateIndex : int { kGap, kGapRate, kCurrent };
  template <typename T>
  using State = Eigen::Matrix<T, kNumStates, 1>;
  template <typename T>
  using Input = Eigen::Matrix<T, kNumInputs, 1>;

  explicit Maglev(MaglevParams params);
  [[nodiscard]] const MaglevParams& params() const { return p_; }

  template <typename T>
  T force(const T& gap, const T& current) const {
    const T r = current / gap;
    return p_.force_constant_nm2_per_a2 * r * r;
  }

  template <typename T>
  State<T> derivative(const State<T>& x, const Input<T>& u) const {
    State<T> d;
    d(kGap) = x(kGapRate);
    d(kGapRate) = p_.gravity_mps2 - force(x(kGap), x(kCurrent)) / p_.mass_kg;
    d(kCurrent) = (u(0) - p_.coil_resistance_ohm * x(kCurrent)) / p_.coil_inductance_h;
    return d;
  }

  /// The equilibrium (x0, 0, i0) and its coil voltage R i0.
  [[nodiscard]] State<double> equilibrium() const;
  [[nodiscard]] double equilibrium_voltage() const {
    return p_.coil_resistance_ohm * p_.equilibrium_current_a;
  }

  /// A and B at the equilibrium by automatic differentiation.
  [[nodiscard]] Linearization linearize() const {
    return plants::linearize(*this, equilibrium(), Input<double>(equilibrium_voltage()));
  }

  enum class Contact { kNone, kMagnet, kStand };
  /// Keeps the ball between the magnet face and the stand. A ball moving into either stops
  /// there (inelastic); a ball on a contact may leave it when the net force pulls it away.
  /// Returns the contact the ball is on after the call (kNone: levitating or in flight).
  Contact contact(State<double>& x) const;

 private:
  MaglevParams p_;
};

}  // namespace hil::plants
