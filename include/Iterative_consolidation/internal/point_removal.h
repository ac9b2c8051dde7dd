// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The two ways a removal operator hands its verdict back (DESIGN.md section 4): a stable partition
// of the caller's range, kept elements first in their order, returning the first removed element
// (as CGAL::remove_outliers; `range.erase(it, range.end())` or `point_set.remove(it, end)` then
// deletes them), or, when the caller gives an `outlier_map`, one flag written per element and the
// range left as it is.
#ifndef ICON_INTERNAL_POINT_REMOVAL_H
#define ICON_INTERNAL_POINT_REMOVAL_H

#include <cstddef>
#include <cstdint>
#include <iterator>
#include <utility>
#include <vector>

#include <boost/property_map/property_map.hpp>

namespace ICon {
namespace internal {

/// Moves the elements with `remove[i] == 0` (i = position in the range) to the front, in their
/// order, followed by the removed ones in their order; returns the iterator to the first removed
/// element (end() when none). Elements are moved as values (for CGAL::Point_set_3, its indices).
template <typename PointRange>
auto stable_partition_by_flags(PointRange& range, const std::vector<std::uint8_t>& remove)
    -> decltype(std::begin(range)) {
  using Iterator = decltype(std::begin(range));
  using Value = typename std::iterator_traits<Iterator>::value_type;
  std::size_t removed = 0;
  for (std::uint8_t f : remove) removed += f != 0;
  if (removed == 0) return std::end(range);
  std::vector<Value> moved;
  moved.reserve(removed);
  // Kept elements slide forward in place (each written at or before its own position).
  Iterator write = std::begin(range);
  std::size_t i = 0;
  for (Iterator it = std::begin(range); it != std::end(range); ++it, ++i) {
    if (remove[i]) {
      moved.push_back(std::move(*it));
    } else {
      if (write != it) *write = std::move(*it);
      ++write;
    }
  }
  Iterator first_removed = write;
  for (Value& v : moved) *write++ = std::move(v);
  return first_removed;
}

/// Writes `flags[i]` (as bool) for every element i of `range` through `map` (key: the range's
/// value type, as CGAL's point_is_constrained_map).
template <typename PointRange, typename FlagMap>
void write_flags(PointRange& range, FlagMap map, const std::vector<std::uint8_t>& flags) {
  std::size_t i = 0;
  for (auto it = std::begin(range); it != std::end(range); ++it, ++i) put(map, *it, flags[i] != 0);
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_POINT_REMOVAL_H
