// SPDX-License-Identifier: MIT
#include "plants/maglev.hpp"

#include <stdexcept>
#include <string>

namespace hil::plants {

void MaglevParams::validate() const {
  validate_params<MaglevParams>(kMaglevParams, *this, "plant parameter");
  if (!(max_gap_m > min_gap_m))
    throw std::invalid_argument("plant parameter 'max_gap_m' must be > min_gap_m");
  if (!(equilibrium_gap_m > min_gap_m && equilibrium_gap_m < max_gap_m))
    throw std::invalid_argument(
        "plant parameter 'equilibrium_gap_m' must lie between min_gap_m and max_gap_m");
}

Maglev::Maglev(MaglevParams params) : p_(params) { p_.validate(); }

Maglev::State<double> Maglev::equilibrium() const {
  return State<double>(p_.equilibrium_gap_m, 0.0, p_.equilibrium_current_a);
}

Maglev::Contact Maglev::contact(State<double>& x) const {
  if (x(kGap) <= p_.min_gap_m) {
    x(kGap) = p_.min_gap_m;
    if (x(kGapRate) < 0.0) x(kGapRate) = 0.0;  // the face stops it; it may fall away again
    return Contact::kMagnet;
  }
  if (x(kGap) >= p_.max_gap_m) {
    x(kGap) = p_.max_gap_m;
    if (x(kGapRate) > 0.0) x(kGapRate) = 0.0;  // the stand stops it; the magnet may lift it again
    return Contact::kStand;
  }
  return Contact::kNone;
}

}  // namespace hil::plants
