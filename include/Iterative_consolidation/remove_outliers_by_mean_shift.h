// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Mean-shift outlier removal (thesis section 3.2.3, Algorithm 3; ALGORITHMS.md section 3, decision 3,
// erratum E11). Manual: doc/Iterative_consolidation/outliers.md.
#ifndef ICON_REMOVE_OUTLIERS_BY_MEAN_SHIFT_H
#define ICON_REMOVE_OUTLIERS_BY_MEAN_SHIFT_H

#include <Iterative_consolidation/config.h>
#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/named_parameters.h>
#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/mean_shift_engine.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/operator_input.h>
#include <Iterative_consolidation/internal/options.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/point_removal.h>
#include <Iterative_consolidation/internal/validation.h>

#include <CGAL/tags.h>

#include <cmath>
#include <cstddef>
#include <iterator>
#include <string>

namespace ICon {

/// \ingroup PkgIconRef
/// \brief Finds the outliers of `points` by mean shift (thesis Algorithm 3) and removes them by
/// partitioning the range, as `CGAL::remove_outliers()` does, or flags them through `outlier_map`.
///
/// For each point x_i, with positions frozen (every query reads the unmodified set, Jacobi):
/// `y^0 = x_i`, `y^t = (1/k) sum_{x in kNN_k(y^{t-1})} x` for t = 1..T (flat-kernel kNN mean), then
/// `dbar_i = (1/k) sum_{x in kNN_k(y^T)} |x - y^T|`, and x_i is an outlier when
/// `|y^T - x_i| > s * dbar_i` (strictly): its total shift over the T steps exceeds s times the mean
/// distance to its k nearest points at its final position. kNN_k(y) is the k nearest points of the
/// whole range to y by distance (ties: see below), x_i itself included when it is among them (so at t = 1 the
/// mean is over x_i and its k - 1 nearest other points). An isolated outlier jumps onto the surface
/// in one step, where dbar is a local spacing, and is flagged; a surface or boundary point drifts by
/// less than about one dbar and is kept; a cluster of about k/2 or more outliers holds its own mean
/// and is kept (the structural noise the thesis leaves to the sample-noise removal).
/// The result is bit-identical for every ConcurrencyTag and thread count. (The points are processed
/// in a spatial order, so exact distance ties are broken by spatial rank, which does not depend on
/// the input order either.)
///
/// \tparam ConcurrencyTag `CGAL::Sequential_tag`, `CGAL::Parallel_tag` or
///         `CGAL::Parallel_if_available_tag`.
/// \tparam PointRange a range whose value type is the key type of `point_map` (and of `outlier_map`).
///
/// \param points the points. Without `outlier_map` the range is partitioned: the kept points first,
///        in their order, then the outliers, in their order (stable); nothing else is changed.
/// \param k the number of neighbours of every query, at least 2 and smaller than the number of
///        points. The thesis leaves it unspecified (E11); 20 is the project's value (ALGORITHMS.md
///        decision 3) and what the driver uses.
/// \param np named parameters (`ICon::parameters::...`, chainable), all optional:
///  - `point_map`, `geom_traits`: as in CGAL.
///  - `number_of_iterations` (default 3, the thesis' value): T, the number of mean-shift steps, an
///    integer in [1, 1000000].
///  - `mean_shift_factor` (default 3, the thesis' value): s, positive and finite; a smaller s removes
///    more.
///  - `outlier_map` (default none): a writable property map, key the range's value type, value
///    `bool`. When given, `true` is written for every outlier and `false` for every other point, and
///    the range is not reordered.
///  - `callback` (default none): `std::function<bool(double)>` called from the calling thread with
///    the progress in [0, 1]; returning `false` cancels: nothing is moved or written and
///    `ICon::Operation_cancelled` is thrown.
///
/// \returns the iterator to the first removed point (`points.end()` when none is removed, and
///          always when `outlier_map` is given).
/// \throws ICon::Invalid_input before anything is modified when: the range is empty, has at most k
///         points, k < 2, a coordinate is NaN or infinite, all points coincide,
///         `number_of_iterations` is not an integer in [1, 1000000], or `mean_shift_factor` is not positive and
///         finite.
/// \throws ICon::Operation_cancelled when the callback returned false (the range is unchanged).
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange,
          typename NamedParameters = parameters::Default_named_parameters>
auto remove_outliers_by_mean_shift(PointRange& points, unsigned int k,
                                   const NamedParameters& np = parameters::default_values())
    -> decltype(std::begin(points)) {
  using namespace internal;
  const char* fn = "remove_outliers_by_mean_shift";
  constexpr bool has_outlier_map = is_given<NamedParameters, ICon::internal_np::outlier_map_t>();

  // ---- options (counts range-checked before any conversion: a -1 is refused, not wrapped)
  Mean_shift_settings s;
  s.iterations =
      static_cast<unsigned>(count_option(fn, "number_of_iterations", np, CGAL::internal_np::number_of_iterations,
                                         mean_shift_default_iterations, 1, max_iterations));
  s.factor = real_option(fn, "mean_shift_factor", np, ICon::internal_np::mean_shift_factor, mean_shift_default_factor,
                         positive_reals());

  // ---- read and validate everything before computing (local frame)
  using Access = Point_range_access<PointRange, NamedParameters>;
  Access access(points, np);
  const Operator_input in = read_operator_input(fn, access, Input_requirements{1, 1, true, false}, Normal_use::NONE);
  require(k >= 2, fn, "k must be at least 2, got " + std::to_string(k));
  require(std::size_t(k) < in.points.size(), fn,
          "k (" + std::to_string(k) + ") must be smaller than the number of points (" +
              std::to_string(in.points.size()) + ")");
  s.k = k;

  // ---- compute on the points in spatial order, flags scattered back to range order
  Progress progress(np);
  const Sorted_input sorted(in, ConcurrencyTag());
  Mean_shift_result result;
  if (!mean_shift_outliers<ConcurrencyTag>(sorted.points, sorted.tree, nullptr, s, result, progress))
    throw_cancelled(fn);
  const std::vector<std::uint8_t> outlier = sorted.permutation.scatter(result.outlier);

  // ---- hand back
  if constexpr (has_outlier_map) {
    write_flags(points, parameters::get_parameter(np, ICon::internal_np::outlier_map), outlier);
    return std::end(points);
  } else {
    return stable_partition_by_flags(points, outlier);
  }
}

}  // namespace ICon

#endif  // ICON_REMOVE_OUTLIERS_BY_MEAN_SHIFT_H
