// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Sample-noise removal: the points far from a reference point set (thesis section 3.4.3;
// ALGORITHMS.md section 5.6, decisions 8). Manual: doc/Iterative_consolidation/outliers.md.
#ifndef ICON_REMOVE_POINTS_FAR_FROM_REFERENCE_H
#define ICON_REMOVE_POINTS_FAR_FROM_REFERENCE_H

#include <Iterative_consolidation/config.h>
#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/named_parameters.h>
#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/far_point_engine.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/operator_input.h>
#include <Iterative_consolidation/internal/options.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/spatial_order.h>
#include <Iterative_consolidation/internal/point_removal.h>
#include <Iterative_consolidation/internal/spacing.h>
#include <Iterative_consolidation/internal/validation.h>

#include <CGAL/tags.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <iterator>
#include <string>
#include <vector>

namespace ICon {

/// \ingroup PkgIconRef
/// \brief Removes the points of `points` that are farther than `threshold_distance` from every point
/// of `reference` (thesis section 3.4.3, "sample noise removal"), by partitioning the range as
/// `CGAL::remove_outliers()` does, or flags them through `outlier_map`.
///
/// A point p is removed when `min_{q in reference} |p - q| > threshold_distance` (strictly: a
/// reference point at exactly the threshold keeps p). In the framework the reference is the
/// up-sampled surface of iteration 0 (a smooth point set interpolating the consolidated particles)
/// and the threshold is the WLOP support h: points of the input that no part of the consolidated
/// surface comes near are noise. Points flagged by `point_is_constrained_map` (anchors, thesis
/// section 3.5) are never removed. The points are never moved; the result does not depend on the
/// ConcurrencyTag or the number of threads.
///
/// \tparam ConcurrencyTag `CGAL::Sequential_tag`, `CGAL::Parallel_tag` or
///         `CGAL::Parallel_if_available_tag`.
/// \param points the points tested. Without `outlier_map` the range is partitioned: the kept points
///        first, in their order, then the removed ones, in their order (stable).
/// \param reference the reference points (read only).
/// \param np named parameters of `points`, all optional:
///  - `point_map`, `geom_traits`: as in CGAL.
///  - `threshold_distance` (default: h = 2 L_avg of the reference, L_avg being the mean distance
///    from a reference point to its 20 nearest reference points; the thesis' h is the same formula
///    on the particles, which the driver passes explicitly): positive and finite.
///  - `point_is_constrained_map` (default: no point is constrained): a readable property map, key
///    the range's value type, value convertible to `bool`; constrained points are kept.
///  - `outlier_map` (default none): a writable property map, key the range's value type, value
///    `bool`. When given, `true` is written for every removed point and `false` for the others, and
///    the range is not reordered.
///  - `callback` (default none): `std::function<bool(double)>` called from the calling thread with
///    the progress in [0, 1]; returning `false` cancels: nothing is moved or written and
///    `ICon::Operation_cancelled` is thrown.
/// \param reference_np named parameters of `reference`: `point_map`, `geom_traits`.
///
/// \returns the iterator to the first removed point (`points.end()` when none is removed, and
///          always when `outlier_map` is given).
/// \throws ICon::Invalid_input before anything is modified when: `points` or `reference` is empty, a
///         coordinate of either is NaN or infinite, `threshold_distance` is not positive and finite,
///         or it is not given and cannot be derived (the reference has fewer than 2 distinct points).
/// \throws ICon::Operation_cancelled when the callback returned false (the range is unchanged).
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange, typename ReferenceRange,
          typename NamedParameters = parameters::Default_named_parameters,
          typename ReferenceNamedParameters = parameters::Default_named_parameters>
auto remove_points_far_from_reference(PointRange& points, const ReferenceRange& reference,
                                      const NamedParameters& np = parameters::default_values(),
                                      const ReferenceNamedParameters& reference_np = parameters::default_values())
    -> decltype(std::begin(points)) {
  using namespace internal;
  const char* fn = "remove_points_far_from_reference";
  constexpr bool has_outlier_map = is_given<NamedParameters, ICon::internal_np::outlier_map_t>();
  constexpr bool has_constraints = is_given<NamedParameters, CGAL::internal_np::point_is_constrained_t>();
  constexpr bool threshold_given = is_given<NamedParameters, CGAL::internal_np::threshold_distance_t>();

  // ---- options
  double threshold =
      real_option(fn, "threshold_distance", np, CGAL::internal_np::threshold_distance, 0.0, positive_reals());

  // ---- read and validate everything before computing; one local frame (the points') for both sets
  using Access = Point_range_access<PointRange, NamedParameters>;
  using Ref_access = Point_range_access<const ReferenceRange, ReferenceNamedParameters>;
  Access access(points, np);
  Ref_access ref_access(reference, reference_np);
  const Operator_input in = read_operator_input(fn, access, Input_requirements{1, 1, false, false}, Normal_use::NONE);
  Vec3_array ref;
  ref_access.read_points(ref);
  require(!ref.empty(), fn, "the reference range is empty");
  check_finite(fn, ref, "reference point");
  to_local(in.frame, ref);
  std::vector<std::uint8_t> test;  // 1: may be removed (not constrained)
  if constexpr (has_constraints) {
    const auto constrained = parameters::get_parameter(np, CGAL::internal_np::point_is_constrained);
    test.reserve(in.points.size());
    for (auto it = std::begin(points); it != std::end(points); ++it)
      test.push_back(bool(get(constrained, *it)) ? 0 : 1);
  }
  if constexpr (!threshold_given) {
    Kd_tree tree;
    tree.build<ConcurrencyTag>(ref.data(), ref.size());
    threshold = support_over_l_avg * mean_knn_spacing<ConcurrencyTag>(ref, tree, l_avg_neighbors);
    require(std::isfinite(threshold) && threshold > 0.0, fn,
            "cannot derive threshold_distance (the reference has fewer than 2 distinct points): give it");
  }

  // ---- compute: the points visited in spatial order (cache locality of the grid queries)
  Progress progress(np);
  const Uniform_grid grid(ref.data(), ref.size(), threshold);
  const std::vector<Index> order = spatial_order<ConcurrencyTag>(in.points);
  std::vector<std::uint8_t> far;
  if (!points_far_from<ConcurrencyTag>(in.points, grid, threshold, test.empty() ? nullptr : test.data(), order.data(),
                                       far, progress))
    throw_cancelled(fn);

  // ---- hand back
  if constexpr (has_outlier_map) {
    write_flags(points, parameters::get_parameter(np, ICon::internal_np::outlier_map), far);
    return std::end(points);
  } else {
    return stable_partition_by_flags(points, far);
  }
}

}  // namespace ICon

#endif  // ICON_REMOVE_POINTS_FAR_FROM_REFERENCE_H
