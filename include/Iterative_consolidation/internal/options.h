// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Reading numeric named options, the same way in every operator (doc/Iterative_consolidation/
// index.md, "Options"): an option that is not given takes its named default constant; a given
// option is checked against its documented range *before* any conversion (a -1 given for a count
// is refused, it never becomes 4294967295) and refused with ICon::Invalid_input otherwise.
// "Not given" is always `is_default_parameter`, never a sentinel value.
#ifndef ICON_INTERNAL_OPTIONS_H
#define ICON_INTERNAL_OPTIONS_H

#include <Iterative_consolidation/internal/validation.h>
#include <Iterative_consolidation/named_parameters.h>

#include <cmath>
#include <cstddef>
#include <sstream>
#include <string>
#include <type_traits>

namespace ICon {
namespace internal {

/// True when the option of tag type `Tag` was given in `NamedParameters`.
template <typename NamedParameters, typename Tag>
constexpr bool is_given() {
  return !parameters::is_default_parameter<NamedParameters, Tag>::value;
}

/// The interval of a real option.
struct Real_range {
  double lo, hi;
  bool lo_open = false, hi_open = false;
  bool contains(double v) const {
    return std::isfinite(v) && (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
  std::string text() const {
    std::ostringstream s;
    s << (lo_open ? '(' : '[') << lo << ", ";
    if (std::isinf(hi))
      s << "inf)";
    else
      s << hi << (hi_open ? ')' : ']');
    return s.str();
  }
};

/// Positive and finite: (0, inf).
inline Real_range positive_reals() {
  return Real_range{0.0, HUGE_VAL, true, true};
}

/// Non-negative and finite: [0, inf).
inline Real_range non_negative_reals() {
  return Real_range{0.0, HUGE_VAL, false, true};
}

/// `value` checked against `range`; throws "ICon::<fn>: <name> must be in <range>, got <value>".
inline double checked_real(const char* fn, const char* name, double value, const Real_range& range) {
  if (!range.contains(value)) {
    std::ostringstream s;
    s.precision(17);
    s << name << " must be a finite number in " << range.text() << ", got " << value;
    throw_invalid(fn, s.str());
  }
  return value;
}

/// `value` (any arithmetic type) checked against [lo, hi] before it is converted to size_t.
template <typename T>
std::size_t checked_count(const char* fn, const char* name, T value, std::size_t lo, std::size_t hi) {
  static_assert(std::is_arithmetic<T>::value, "a count option must be a number");
  const long double v = static_cast<long double>(value);
  if (!(v >= static_cast<long double>(lo) && v <= static_cast<long double>(hi)) || std::floor(v) != v) {
    std::ostringstream s;
    s << name << " must be an integer in [" << lo << ", " << hi << "], got " << v;
    throw_invalid(fn, s.str());
  }
  return static_cast<std::size_t>(value);
}

/// The real option `tag` of `np`, or `fallback` when not given; a given value must lie in `range`.
template <typename NamedParameters, typename TagValue>
double real_option(const char* fn, const char* name, const NamedParameters& np, TagValue tag, double fallback,
                   const Real_range& range) {
  if constexpr (is_given<NamedParameters, TagValue>()) {
    const auto v = parameters::get_parameter(np, tag);
    static_assert(std::is_arithmetic<std::decay_t<decltype(v)>>::value, "this option takes a number");
    return checked_real(fn, name, static_cast<double>(v), range);
  } else {
    (void)fn, (void)name, (void)np, (void)tag, (void)range;
    return fallback;
  }
}

/// The count option `tag` of `np`, or `fallback` when not given; a given value must be an integer
/// in [lo, hi].
template <typename NamedParameters, typename TagValue>
std::size_t count_option(const char* fn, const char* name, const NamedParameters& np, TagValue tag,
                         std::size_t fallback, std::size_t lo, std::size_t hi) {
  if constexpr (is_given<NamedParameters, TagValue>()) {
    return checked_count(fn, name, parameters::get_parameter(np, tag), lo, hi);
  } else {
    (void)fn, (void)name, (void)np, (void)tag, (void)lo, (void)hi;
    return fallback;
  }
}

/// A bool or enum option, or `fallback`.
template <typename T, typename NamedParameters, typename TagValue>
T value_option(const NamedParameters& np, TagValue tag, T fallback) {
  return static_cast<T>(parameters::choose_parameter(parameters::get_parameter(np, tag), fallback));
}

/// Largest accepted iteration count of any operator: far above any useful value, and refuses
/// negative counts converted to unsigned (4294967295).
constexpr std::size_t max_iterations = 1000000;

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_OPTIONS_H
