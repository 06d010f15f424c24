// SPDX-License-Identifier: MIT
// The compiled parts of fmt and toml++, built into libhil_preload.so from Debian's own headers
// (libfmt-dev and libtomlplusplus-dev ship them as shared libraries only), so that the preload,
// with libstdc++ and libgcc linked in statically and hidden, needs no C++ shared library: a C
// controller then loads no libstdc++.so at all, and its start under the preload is ~1 ms
// shorter (the dynamic loader's work for libstdc++, libfmt and libtomlplusplus: docs/campaigns.md
// "Performance"). Nothing here is exported: hidden visibility (below) and --exclude-libs keep a
// C++ controller's own libstdc++, fmt and toml++ apart from these copies.

// toml++: the implementation of the functions its headers declare (its documented way of
// building the library into a program: define TOML_IMPLEMENTATION in one translation unit).
// Defined here, hidden: not a shared library's exports (which would take a C++ controller's own
// fmt or toml++ calls). As the library is built: not header-only, whatever the target's flags say.
#undef FMT_SHARED
#undef TOML_SHARED_LIB
#define TOML_SHARED_LIB 0
#undef TOML_HEADER_ONLY
#define TOML_HEADER_ONLY 0
#define TOML_IMPLEMENTATION
#include <toml++/toml.h>

// fmt: what its headers leave to the library (format-inl.h), and the templates the library
// instantiates for char, float and double.
#include <fmt/format-inl.h>

namespace fmt {
inline namespace v9 {
namespace detail {
template FMT_API auto dragonbox::to_decimal(float x) noexcept -> dragonbox::decimal_fp<float>;
template FMT_API auto dragonbox::to_decimal(double x) noexcept -> dragonbox::decimal_fp<double>;
template FMT_API auto thousands_sep_impl(locale_ref) -> thousands_sep_result<char>;
template FMT_API auto decimal_point_impl(locale_ref) -> char;
}  // namespace detail
}  // namespace v9
}  // namespace fmt
