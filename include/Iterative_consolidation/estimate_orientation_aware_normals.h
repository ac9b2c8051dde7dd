// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Orientation-aware PCA normals, OAPCA (thesis Appendix B, ALGORITHMS.md section 2.2).
#ifndef ICON_ESTIMATE_ORIENTATION_AWARE_NORMALS_H
#define ICON_ESTIMATE_ORIENTATION_AWARE_NORMALS_H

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

#include <cstddef>
#include <string>

namespace ICon {
namespace internal {
/// Default number of OAPCA passes (thesis Appendix B: one pass).
constexpr std::size_t oapca_default_passes = 1;
}  // namespace internal

/// \ingroup PkgIconNormals
/// \brief Re-estimates oriented normals by orientation-aware PCA (OAPCA, thesis Appendix B).
///
/// The normals read through `normal_map` must already be consistently oriented (e.g. by
/// `orient_normals()`). For each point p with normal n, the covariance of PCA is built from p and
/// those of its k nearest neighbours p_i whose normal agrees, n . n_i >= 0; neighbours with
/// n . n_i < 0 (the other side of a thin plate) are left out. The smallest-eigenvalue eigenvector
/// is re-signed to agree with n (an eigenvector has no sign). When fewer than 3 points remain the
/// normal is kept. Each pass is a Jacobi step (it reads the previous pass' normals only), so the
/// result does not depend on the point order or the thread count; `number_of_iterations` passes.
/// The written normals are unit vectors.
///
/// \tparam ConcurrencyTag `CGAL::Sequential_tag`, `CGAL::Parallel_tag` or `CGAL::Parallel_if_available_tag`.
/// \param points the points with their oriented normals (read and written through `normal_map`).
/// \param k number of neighbours (>= 2), the point itself not counted (k + 1 points, as PCA).
/// \param np named parameters:
///   - `point_map`: point of an element; default `CGAL::Identity_property_map`.
///   - `normal_map`: the oriented normals; required (except for ranges that carry one).
///   - `geom_traits`: kernel; default: deduced from the point type.
///   - `number_of_iterations`: number of OAPCA passes, in [1, 1e6]; default 1 (the thesis' single pass).
///   - `callback`: `std::function<bool(double)>`, progress in [0, 1]; returning false cancels.
///     Default: none.
/// \throws ICon::Invalid_input before anything is modified when the range is empty or has fewer
///   than k + 1 points, k < 2, a point or normal is not finite, a normal is zero (or the range, a
///   `CGAL::Point_set_3`, has no normal map), all points coincide, the points are collinear, the
///   extent is outside [1e-140, 1e150], or number_of_iterations is not an integer in [1, 1e6].
/// \throws ICon::Operation_cancelled when the callback cancels; the normals are then unchanged.
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange,
          typename NamedParameters = parameters::Default_named_parameters>
void estimate_orientation_aware_normals(PointRange& points, unsigned int k,
                                        const NamedParameters& np = parameters::default_values()) {
  using namespace internal;
  constexpr const char* fn = "estimate_orientation_aware_normals";
  using Access = Point_range_access<PointRange, NamedParameters>;
  static_assert(Access::may_have_normals(), "estimate_orientation_aware_normals needs a normal_map");
  Access access(points, np);
  const std::size_t passes = count_option(fn, "number_of_iterations", np, CGAL::internal_np::number_of_iterations,
                                          oapca_default_passes, 1, max_iterations);
  Progress progress(np);

  require(k >= 2, fn, "k must be at least 2, got " + std::to_string(k));
  const Operator_input in =
      read_operator_input(fn, access, Input_requirements{std::size_t(k) + 1, 1, true, true}, Normal_use::REQUIRED);
  report_or_throw(progress, 0.0, fn);

  Sorted_input sorted(in, ConcurrencyTag());
  Vec3_array old;
  for (std::size_t pass = 0; pass < passes; ++pass) {
    old = sorted.normals;
    Progress sub(progress, double(pass) / double(passes), double(pass + 1) / double(passes));
    const bool done = for_each_chunk(
        sorted.points.size(), [&](double f) { return sub.report(f); },
        [&](std::size_t first, std::size_t last) {
          orientation_aware_pca_normals_in_range<ConcurrencyTag>(sorted.points, sorted.tree, k, old, sorted.normals,
                                                                 sorted.permutation.identity, first, last);
        });
    if (!done) throw_cancelled(fn);
  }
  access.write_normals(sorted.permutation.scatter(sorted.normals));
}

}  // namespace ICon

#endif  // ICON_ESTIMATE_ORIENTATION_AWARE_NORMALS_H
