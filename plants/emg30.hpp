// SPDX-License-Identifier: MIT
// EMG30 12 V gear motor (30:1) seen at the output shaft, inductance neglected:
//   i = (V − k_e ω) / R,   J ω̇ = k_m i − b ω − τ_c tanh(ω / ω_s).
// Constants: docs/references/rigs.md §1 (thesis table 4.1: R, k_e, k_m); friction chosen so the
// no-load current at 12 V is the published 150 mA (docs/references/devices.md §1.10).
#pragma once

#include <cmath>

#include "plants/param_table.hpp"

namespace hil::plants {

struct Emg30Params {
  double resistance_ohm = 7.101;       ///< R [Ω], thesis table 4.1.
  double back_emf_vs_per_rad = 0.509;  ///< k_e [V·s/rad] at the output shaft, table 4.1.
  double torque_nm_per_a = 0.2774;     ///< k_m [N·m/A] at the output shaft, table 4.1.
  /// Rotor (reflected through 30:1) + gearbox + free wheel [kg·m²]. Not published; chosen for a
  /// mechanical time constant J R / (k_m k_e) ≈ 25 ms.
  double inertia_kgm2 = 5.0e-4;
  /// Friction split evenly between Coulomb and viscous so that at 12 V the steady no-load current
  /// is 0.150 A: then ω_nl = (12 − 0.15 R)/k_e = 21.483 rad/s and k_m·0.15 = 0.041610 N·m =
  /// τ_c + b ω_nl.
  double coulomb_nm = 0.020805;                     ///< τ_c [N·m]
  double viscous_nms_per_rad = 0.020805 / 21.4830;  ///< b [N·m·s/rad]
  double coulomb_smoothing_radps = 0.1;  ///< ω_s: tanh width that keeps the ODE smooth [rad/s].
  void validate() const;                 ///< Throws std::invalid_argument naming the parameter.

  template <typename T>
  T current(const T& voltage, const T& rate) const {
    return (voltage - back_emf_vs_per_rad * rate) / resistance_ohm;
  }
  template <typename T>
  T acceleration(const T& voltage, const T& rate) const {
    using std::tanh;
    const T torque = torque_nm_per_a * current(voltage, rate) - viscous_nms_per_rad * rate -
                     coulomb_nm * tanh(rate / coulomb_smoothing_radps);
    return torque / inertia_kgm2;
  }
  /// Steady speed at constant `voltage` with no external load [rad/s] (solved numerically).
  double steady_rate(double voltage) const;
};

/// Emg30Params as a scenario's [plant.params.motor] names them (docs/types.md).
inline constexpr std::array<Param<Emg30Params>, 6> kEmg30Params{{
    {"resistance_ohm", &Emg30Params::resistance_ohm, 1e-6, 1e6, "ohm", "R"},
    {"back_emf_vs_per_rad", &Emg30Params::back_emf_vs_per_rad, 0.0, 1e3, "V s/rad",
     "k_e at the output shaft"},
    {"torque_nm_per_a", &Emg30Params::torque_nm_per_a, 1e-9, 1e3, "N m/A",
     "k_m at the output shaft"},
    {"inertia_kgm2", &Emg30Params::inertia_kgm2, 1e-12, 1e3, "kg m^2",
     "rotor through the gearbox, gearbox and wheel"},
    {"coulomb_nm", &Emg30Params::coulomb_nm, 0.0, 1e3, "N m", "Coulomb friction"},
    {"viscous_nms_per_rad", &Emg30Params::viscous_nms_per_rad, 0.0, 1e3, "N m s/rad",
     "viscous friction"},
}};

}  // namespace hil::plants
