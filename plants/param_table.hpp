// SPDX-License-Identifier: MIT
// A model's parameters described once: one row per parameter (its scenario key, the struct member
// it sets, the range a value must lie in, its unit, one doc line). Plants validate their Params
// against their table; the emulator reads scenario files and writes docs from the same rows, and
// devices describe their options the same way. The defaults are the struct's own member
// initialisers, so no value is written twice.
#pragma once

#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>

namespace hil::plants {

/// One parameter of `T`. A value `v` in the file's unit sets the member to v × mul / div (a key in
/// mm for a member in m: div = 1000; in degrees for radians: mul = π/180); the member's value in
/// the file's unit is member × div / mul. `min`/`max` are in the file's unit, for arrays per
/// entry. Integer members are read as integers; a std::uint64_t member (a seed) takes any 64-bit
/// value and ignores the range; a duration member is an integer number of microseconds.
template <class T>
struct Param {
  using Member = std::variant<double T::*, bool T::*, std::uint8_t T::*, std::uint32_t T::*,
                              std::int64_t T::*, std::uint64_t T::*, std::array<double, 3> T::*,
                              std::array<std::uint8_t, 3> T::*, std::chrono::nanoseconds T::*>;
  std::string_view key;
  Member member;
  double min = 0.0, max = 0.0;
  std::string_view unit;  ///< of the file value ("" for pure numbers and flags)
  std::string_view doc;
  double mul = 1.0, div = 1.0;

  /// The member's value in the file's unit (a scalar member; an array's entry `i`).
  [[nodiscard]] double file_value(const T& t, std::size_t i = 0) const {
    return std::visit(
        [&](auto m) -> double {
          const auto& v = t.*m;
          using V = std::decay_t<decltype(v)>;
          if constexpr (std::is_same_v<V, std::array<double, 3>> ||
                        std::is_same_v<V, std::array<std::uint8_t, 3>>)
            return static_cast<double>(v.at(i)) * div / mul;
          else if constexpr (std::is_same_v<V, std::chrono::nanoseconds>)
            return static_cast<double>(v.count()) / 1000.0;
          else if constexpr (std::is_same_v<V, double>)
            return v * div / mul;
          else
            return static_cast<double>(v);
        },
        member);
  }
  /// How many numbers the member holds (3 for arrays, else 1).
  [[nodiscard]] std::size_t entries() const {
    return std::holds_alternative<std::array<double, 3> T::*>(member) ||
                   std::holds_alternative<std::array<std::uint8_t, 3> T::*>(member)
               ? 3
               : 1;
  }
  [[nodiscard]] bool is_flag() const { return std::holds_alternative<bool T::*>(member); }
  [[nodiscard]] bool is_seed() const { return std::holds_alternative<std::uint64_t T::*>(member); }
};

/// Throws std::invalid_argument "plant parameter 'KEY' = V is outside MIN..MAX UNIT" for the
/// first value of `t` outside its row's range (or not finite). `what` starts the message,
/// `prefix` the key (a nested table: "motor.").
template <class T>
void validate_params(std::span<const Param<T>> table, const T& t, std::string_view what,
                     std::string_view prefix = "") {
  for (const Param<T>& p : table) {
    if (p.is_flag() || p.is_seed()) continue;
    for (std::size_t i = 0; i < p.entries(); ++i) {
      const double v = p.file_value(t, i);
      if (std::isfinite(v) && v >= p.min && v <= p.max) continue;
      std::ostringstream m;
      m << what << " '" << prefix << p.key << "'";
      if (p.entries() > 1) m << " entry " << i + 1;
      m << " = " << v << " is outside " << p.min << ".." << p.max;
      if (!p.unit.empty()) m << ' ' << p.unit;
      throw std::invalid_argument(m.str());
    }
  }
}

}  // namespace hil::plants
