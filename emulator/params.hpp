// SPDX-License-Identifier: MIT
// Reading a parameter table (plants/param_table.hpp) from a scenario table, and describing it for
// `hil types` and docs/types.md: the one reader of plant parameters and device options.
#pragma once

#include <climits>
#include <cmath>
#include <span>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "emulator/scenario.hpp"
#include "plants/param_table.hpp"

namespace hil::emulator {

using plants::Param;

// GCC 12 warns (-Warray-bounds) on the array alternative's access for a struct without array
// members although that alternative is never the member held; the warning is a false positive.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Warray-bounds"
/// Reads row `p` from `o` (key prefix + p.key) into `t`; absent keys keep t's value, which is the
/// default. Errors name the file, line and key (ScenarioError).
template <class T>
void read_param(Options& o, const Param<T>& p, T& t, const std::string& prefix = "") {
  const std::string key = prefix + std::string(p.key);
  std::visit(
      [&](auto m) {
        auto& v = t.*m;
        using V = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<V, double>) {
          v = o.number(key, p.file_value(t), p.min, p.max) * p.mul / p.div;
        } else if constexpr (std::is_same_v<V, bool>) {
          v = o.boolean(key, v);
        } else if constexpr (std::is_same_v<V, std::uint64_t>) {
          v = static_cast<std::uint64_t>(
              o.integer(key, static_cast<std::int64_t>(v), INT64_MIN, INT64_MAX));
        } else if constexpr (std::is_same_v<V, std::chrono::nanoseconds>) {
          v = std::chrono::microseconds(
              o.integer(key, std::chrono::duration_cast<std::chrono::microseconds>(v).count(),
                        std::llround(p.min), std::llround(p.max)));
        } else if constexpr (std::is_same_v<V, std::array<double, 3>> ||
                             std::is_same_v<V, std::array<std::uint8_t, 3>>) {
          std::vector<double> fallback;
          for (const auto x : v) fallback.push_back(static_cast<double>(x) * p.div / p.mul);
          const auto got = o.numbers(key, fallback, 3);
          for (std::size_t i = 0; i < 3; ++i) {
            const double x = got[i];
            const bool integral = std::is_same_v<V, std::array<std::uint8_t, 3>>;
            if (!(x >= p.min && x <= p.max) || (integral && x != std::floor(x)))
              o.fail(key, fmt::format("entry {} is {}: expected {} in {}..{}", i + 1, x,
                                      integral ? "an integer" : "a number", p.min, p.max));
            v[i] = static_cast<typename V::value_type>(integral ? x : x * p.mul / p.div);
          }
        } else {  // an integer member
          v = static_cast<V>(o.integer(key, static_cast<std::int64_t>(v), std::llround(p.min),
                                       std::llround(p.max)));
        }
      },
      p.member);
}

#pragma GCC diagnostic pop

/// Reads every row of `table`.
template <class T>
void read_params(Options& o, std::span<const Param<T>> table, T& t,
                 const std::string& prefix = "") {
  for (const Param<T>& p : table) read_param(o, p, t, prefix);
}

/// One row of a parameter or option table as `hil types` and docs/types.md show it.
struct ParamDoc {
  std::string key, kind, default_value, range, unit, doc;
};

/// Shortest text that reads back as `v` ("0.001", "1e-06", "4294967295").
inline std::string format_param_number(double v) { return fmt::format("{}", v); }

/// The rows of `table` with the defaults of `defaults`.
template <class T>
std::vector<ParamDoc> describe_params(std::span<const Param<T>> table, const T& defaults,
                                      const std::string& prefix = "") {
  std::vector<ParamDoc> out;
  for (const Param<T>& p : table) {
    ParamDoc d{prefix + std::string(p.key), "number",          "", "",
               std::string(p.unit),         std::string(p.doc)};
    if (p.is_flag()) {
      d.kind = "boolean";
      d.default_value = p.file_value(defaults) != 0.0 ? "true" : "false";
    } else if (p.is_seed()) {
      d.kind = "integer";
      d.default_value = "the run's";
      d.range = "any 64-bit";
    } else {
      const bool real = std::holds_alternative<double T::*>(p.member) ||
                        std::holds_alternative<std::array<double, 3> T::*>(p.member);
      if (p.entries() > 1)
        d.kind = real ? "3 numbers" : "3 integers";
      else if (!real)
        d.kind = "integer";
      std::string def;
      for (std::size_t i = 0; i < p.entries(); ++i)
        def += (i ? ", " : "") + format_param_number(p.file_value(defaults, i));
      d.default_value = p.entries() > 1 ? "[" + def + "]" : def;
      d.range = format_param_number(p.min) + ".." + format_param_number(p.max);
    }
    out.push_back(std::move(d));
  }
  return out;
}

/// One list of rows from several tables' rows, in order.
template <class... More>
std::vector<ParamDoc> join_docs(std::vector<ParamDoc> first, const More&... more) {
  (first.insert(first.end(), more.begin(), more.end()), ...);
  return first;
}

}  // namespace hil::emulator
