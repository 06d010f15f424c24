// SPDX-License-Identifier: MIT
#include "plants/double_pendulum.hpp"

#include <stdexcept>
#include <string>

namespace hil::plants {
void DoublePendulumParams::validate() const {
  validate_params<DoublePendulumParams>(kDoublePendulumParams, *this, "plant parameter");
  if (rod1_com_m > rod1_length_m)
    throw std::invalid_argument("plant parameter 'rod1_com_m' must be <= rod1_length_m");
}

DoublePendulum::DoublePendulum(DoublePendulumParams params) : p_(params) { p_.validate(); }

double DoublePendulum::total_mass() const {
  return p_.cart_mass_kg + p_.rod1_mass_kg + p_.rod2_mass_kg;
}
double DoublePendulum::j1() const {
  return p_.rod1_mass_kg * p_.rod1_com_m * p_.rod1_com_m +
         p_.rod2_mass_kg * p_.rod1_length_m * p_.rod1_length_m + p_.rod1_inertia_kgm2;
}
double DoublePendulum::j2() const {
  return p_.rod2_mass_kg * p_.rod2_com_m * p_.rod2_com_m + p_.rod2_inertia_kgm2;
}

bool DoublePendulum::end_stop(State<double>& x) const {
  const double lim = p_.travel_limit_m;
  const bool beyond_hi = x(kX) >= lim && x(kXRate) > 0.0;
  const bool beyond_lo = x(kX) <= -lim && x(kXRate) < 0.0;
  if (!beyond_hi && !beyond_lo) {
    if (std::abs(x(kX)) > lim) x(kX) = x(kX) > 0 ? lim : -lim;
    return false;
  }
  x(kX) = beyond_hi ? lim : -lim;
  // Impulse λ along the cart coordinate that brings ẋ0 to zero: Δq̇ = M⁻¹ e0 λ.
  const Eigen::Vector3d col = mass_matrix(x).inverse().col(0);
  const double lambda = -x(kXRate) / col(0);
  x(kXRate) = 0.0;
  x(kTheta1Rate) += col(1) * lambda;
  x(kTheta2Rate) += col(2) * lambda;
  return true;
}

double DoublePendulum::energy(const State<double>& x) const {
  const Eigen::Vector3d qd(x(kXRate), x(kTheta1Rate), x(kTheta2Rate));
  const double a = p_.rod1_mass_kg * p_.rod1_com_m + p_.rod2_mass_kg * p_.rod1_length_m;
  const double potential =
      p_.gravity_mps2 *
      (a * std::cos(x(kTheta1)) + p_.rod2_mass_kg * p_.rod2_com_m * std::cos(x(kTheta2)));
  return 0.5 * qd.dot(mass_matrix(x) * qd) + potential;
}

}  // namespace hil::plants
