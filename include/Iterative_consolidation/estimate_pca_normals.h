// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Unoriented PCA normals (thesis Appendix B, ALGORITHMS.md section 2.2).
#ifndef ICON_ESTIMATE_PCA_NORMALS_H
#define ICON_ESTIMATE_PCA_NORMALS_H

#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/normal_estimation.h>
#include <Iterative_consolidation/internal/operator_input.h>
#include <Iterative_consolidation/internal/options.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/types.h>
#include <Iterative_consolidation/internal/validation.h>
#include <Iterative_consolidation/named_parameters.h>

#include <CGAL/tags.h>

#include <cmath>
#include <cstddef>
#include <string>

namespace ICon {

/// \ingroup PkgIconNormals
/// \brief Estimates an unoriented unit normal for every point by principal component analysis
/// (thesis Appendix B; the meaning of `CGAL::pca_estimate_normals`).
///
/// The neighbourhood of p is its k nearest neighbours plus p itself (k + 1 points, as CGAL), or,
/// with `neighbor_radius`, the points within that radius (at most k + 1 of them, the nearest, when
/// k > 0; the 3 nearest points when the ball holds fewer than 3). With xbar their centroid, the
/// normal is the eigenvector of the smallest eigenvalue of C = sum (x_i - xbar)(x_i - xbar)^T, i.e.
/// the normal of the least-squares plane (y - xbar) . v0 = 0. The sign is a fixed convention (the
/// largest component is positive), not an orientation: call `orient_normals()` for that.
/// A degenerate neighbourhood (all neighbours coincide, or lie on a line) gets a deterministic
/// normal, never NaN. The points are never reordered; the result is bit-identical for every
/// ConcurrencyTag and thread count.
///
/// \tparam ConcurrencyTag `CGAL::Sequential_tag`, `CGAL::Parallel_tag` or `CGAL::Parallel_if_available_tag`.
/// \param points the input points; normals are written through `normal_map`.
/// \param k number of neighbours (>= 2; with `neighbor_radius`, the cap on a ball, 0 = no cap).
/// \param np named parameters:
///   - `point_map`: point of an element; default `CGAL::Identity_property_map` (as CGAL).
///   - `normal_map`: where the normals are written; required (except for ranges that carry one,
///     such as `CGAL::Point_set_3`).
///   - `geom_traits`: kernel; default: deduced from the point type.
///   - `neighbor_radius`: radius of a ball neighbourhood, positive; default: not given (the k nearest
///     neighbours).
///   - `callback`: `std::function<bool(double)>`, progress in [0, 1]; returning false cancels.
///     Default: none.
/// \throws ICon::Invalid_input before anything is modified when the range is empty, has fewer than
///   k + 1 points (3 with a radius), k < 2 without a radius, a coordinate is not finite, all points
///   coincide, the points are collinear, the extent is outside [1e-140, 1e150], `neighbor_radius` is
///   not positive and finite, or the range (a `CGAL::Point_set_3`) has no normal map.
/// \throws ICon::Operation_cancelled when the callback cancels; the normals are then unchanged.
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange,
          typename NamedParameters = parameters::Default_named_parameters>
void estimate_pca_normals(PointRange& points, unsigned int k,
                          const NamedParameters& np = parameters::default_values()) {
  using namespace internal;
  constexpr const char* fn = "estimate_pca_normals";
  using Access = Point_range_access<PointRange, NamedParameters>;
  static_assert(Access::may_have_normals(), "estimate_pca_normals needs a normal_map");
  Access access(points, np);
  constexpr bool use_radius = is_given<NamedParameters, CGAL::internal_np::neighbor_radius_t>();
  const double radius =
      real_option(fn, "neighbor_radius", np, CGAL::internal_np::neighbor_radius, 0.0, positive_reals());
  Progress progress(np);

  require(use_radius || k >= 2, fn, "k must be at least 2, got " + std::to_string(k));
  const Operator_input in = read_operator_input(
      fn, access, Input_requirements{use_radius ? std::size_t(3) : std::size_t(k) + 1, 1, true, true},
      Normal_use::NONE);
  if (!access.has_normals()) throw_invalid(fn, "the point set has no normal map to write the normals to");
  report_or_throw(progress, 0.0, fn);

  const Sorted_input sorted(in, ConcurrencyTag());
  Vec3_array normals(sorted.points.size());
  if (use_radius) {
    Uniform_grid grid(sorted.points.data(), sorted.points.size(), radius);
    pca_normals_in_ball<ConcurrencyTag>(sorted.points, grid, sorted.tree, radius, k, normals);
    report_or_throw(progress, 1.0, fn);
  } else {
    const bool done = for_each_chunk(
        sorted.points.size(), [&](double f) { return progress.report(f); },
        [&](std::size_t first, std::size_t last) {
          pca_normals_in_range<ConcurrencyTag>(sorted.points, sorted.tree, k, normals, sorted.permutation.identity,
                                               first, last);
        });
    if (!done) throw_cancelled(fn);
  }
  access.write_normals(sorted.permutation.scatter(normals));
}

}  // namespace ICon

#endif  // ICON_ESTIMATE_PCA_NORMALS_H
