// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Consistent orientation of the normals of a whole point cloud (ALGORITHMS.md section 7).
#ifndef ICON_ORIENT_NORMALS_H
#define ICON_ORIENT_NORMALS_H

#include <Iterative_consolidation/Orientation_policy.h>
#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/named_parameters.h>
#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/operator_input.h>
#include <Iterative_consolidation/internal/options.h>
#include <Iterative_consolidation/internal/orient_normals_engine.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/validation.h>

#include <CGAL/tags.h>

#include <cstddef>
#include <limits>
#include <string>

namespace ICon {

/// \ingroup PkgIconNormals
/// \brief Orients the normals of `points` consistently, outward on closed surfaces
/// (ALGORITHMS.md section 7; Hoppe et al. 1992, [HLZ*09]).
///
/// The normals read through `normal_map` (unoriented, e.g. from `estimate_pca_normals()`) are
/// re-signed so that neighbours agree. The neighbour graph is the *symmetrised* graph of the k
/// nearest neighbours ({i, j} is an edge when either is among the other's k nearest), so the
/// result does not depend on the order of the points (CGAL's `mst_orient_normals` keeps an edge
/// only when j is in kNN(i) and j > i). Every connected component of the graph is oriented on its
/// own and turned outward: by the divergence theorem, outward normals of a closed surface satisfy
/// sum_i a_i n_i . (p_i - c) = 3 V > 0 (a_i: area of sample i); a component for which this sum is
/// not decisive (an open sheet) is turned away from the centroid of the whole cloud, and failing
/// that so that its highest point's normal points up. The points are never reordered.
///
/// Policies (option `orientation_policy`):
/// - `Orientation_policy::MINIMUM_SPANNING_TREE` (default): minimum spanning forest (Kruskal) under
///   the cost 1 - |n_i . n_j| + s_ij, s_ij = min(|n_i . u|, |n_j . u|) for the edge direction u (edges
///   that jump between facing sheets cost more); a child is flipped when n_parent . n_child < 0. Then
///   a sign post-pass: point i flips when sum_j c_ij s_i s_j < 0, c_ij = (n_i . n_j)(1 - s_ij)^2
///   (Jacobi rounds), and a whole subtree of the spanning tree flips when the graph edges leaving it
///   disagree with it (in sum). Only signs change.
///   Default because it is as reliable as the alternative on closed, noisy shapes, several times
///   faster, and does not change normal directions (doc/Iterative_consolidation/normals.md).
/// - `Orientation_policy::PRIORITY_PROPAGATION`: priority-driven propagation in the spirit of
///   [HLZ*09] (internal::orient_normals_priority): thin features are detected from a two-means split
///   of each neighbourhood's height profile; fronts propagate by priority (cost
///   1 - |n_i . n_j| + sigma_i + sigma_j, sigma the surface variation) inside regions and stop at thin
///   features; regions are then oriented relative to each other by a vote over all the edges between
///   them (across a thin feature: "normals point away from each other"); each round ends with one
///   orientation-aware PCA pass, which changes normal directions too, and the same sign relaxation
///   as the MST policy (over the edges that are not thin); `number_of_iterations` rounds.
///   Keeps the two sheets of a slab outward on both sides and orients thin parts (legs, antlers) that
///   defeat the MST, and a closed plate up to about half the neighbourhood radius thick; slower, and
///   unreliable on a closed plate 0.75-1 radius thick (normals.md, "Which policy is the default").
///
/// \tparam ConcurrencyTag `CGAL::Sequential_tag`, `CGAL::Parallel_tag` or
///   `CGAL::Parallel_if_available_tag`; the result is bit-identical for all of them.
/// \param points the points, with normals (read and written through `normal_map`).
/// \param k number of neighbours of the graph (>= 2; CGAL's `mst_orient_normals` parameter).
/// \param np named parameters:
///   - `point_map`: point of an element; default: `CGAL::Identity_property_map` (as CGAL).
///   - `normal_map`: normal of an element; required (default only for ranges that carry one, as
///     `CGAL::Point_set_3`).
///   - `geom_traits`: kernel; default: deduced from the point type.
///   - `orientation_policy`: an `ICon::Orientation_policy`; default `MINIMUM_SPANNING_TREE`.
///   - `number_of_iterations`: rounds (propagation + OAPCA) of PRIORITY_PROPAGATION, in [1, 1e6];
///     default 1 (later
///     rounds re-propagate from the OAPCA normals; on a closed thin plate they can reconnect the two
///     faces through the rim); ignored by the MST policy.
///   - `orientation_neighbors`: m in [2, 2^32 - 1], the thinned orientation for wide neighbourhoods;
///     default: not given (no thinning). When m < k, the graph is not the k-NN graph of the whole
///     set: a subset, every f-th point in spatial order with f = sqrt(k / m), is oriented by the
///     policy over its own m-NN graph (PRIORITY_PROPAGATION with the surface variations of the
///     subset's points over their k nearest points), and every point takes the sign of its nearest
///     subset point's normal. Only signs change, for both policies, and the report describes the
///     subset's graph. Meant for normals estimated over many neighbours because the depth noise is
///     comparable to the spacing (k = `estimate_normal_neighbors()`, 60-90 on such scans), where
///     the k-NN graph costs 4-9 times the 18-NN graph and the whole set's 18-NN graph can orient
///     worse (its short edges are tilted by the noise: on the cow below, not on the elk). Measured
///     on a 273k-point cow scan, k = 90, outward inliers and time, k-NN graph / 18-NN graph /
///     thinned with m = 18: MST 98.99% 5.9 s / 98.12% 1.4 s / 99.00% 0.7 s; PRIORITY_PROPAGATION
///     99.53% 9.3 s / 98.11% 1.5 s / 99.09% 2.0 s (doc/Iterative_consolidation/normals.md,
///     "Thinned orientation"). The driver orients
///     this way above 18 neighbours (priority policy). Ignored when m >= k.
///   - `flip_orientation`: `bool`, negate every normal at the end (the user's inside/outside
///     choice); default `false`.
///   - `callback`: `std::function<bool(double)>`, progress in [0, 1]; returning false cancels.
///     Default: none.
/// \returns an `Orientation_report` (components, ambiguous components, thin-feature edges).
/// \throws ICon::Invalid_input before anything is modified when: the range is empty or has fewer than
///   k + 1 points, k < 2, a point or normal is not finite, a normal is zero (or the range, a
///   `CGAL::Point_set_3`, has no normal map), all points coincide, the points are collinear, the
///   extent is outside [1e-140, 1e150], `number_of_iterations` is not an integer in [1, 1e6], or
///   `orientation_neighbors` is not an integer in [2, 2^32 - 1].
/// \throws ICon::Operation_cancelled when the callback cancels; the normals are then unchanged.
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange,
          typename NamedParameters = parameters::Default_named_parameters>
Orientation_report orient_normals(PointRange& points, unsigned int k,
                                  const NamedParameters& np = parameters::default_values()) {
  using namespace internal;
  constexpr const char* fn = "orient_normals";
  using Access = Point_range_access<PointRange, NamedParameters>;
  static_assert(Access::may_have_normals(), "orient_normals needs a normal_map");
  Access access(points, np);
  const Orientation_policy policy =
      value_option(np, internal_np::orientation_policy, Orientation_policy::MINIMUM_SPANNING_TREE);
  const std::size_t rounds = count_option(fn, "number_of_iterations", np, CGAL::internal_np::number_of_iterations,
                                          priority_default_rounds, 1, max_iterations);
  const std::size_t graph_k = count_option(fn, "orientation_neighbors", np, internal_np::orientation_neighbors, 0, 2,
                                           std::numeric_limits<Index>::max());
  const bool thinned = graph_k > 0 && graph_k < k;
  const bool flip = value_option(np, internal_np::flip_orientation, false);
  Progress progress(np);

  require(k >= 2, fn, "k must be at least 2, got " + std::to_string(k));
  const Operator_input in =
      read_operator_input(fn, access, Input_requirements{std::size_t(k) + 1, 1, true, true}, Normal_use::REQUIRED);
  report_or_throw(progress, 0.0, fn);

  Sorted_input sorted(in, ConcurrencyTag());
  Orientation_report rep;
  if (thinned) {
    Progress sub(progress, 0.0, 0.95);
    bool completed = true;
    rep = orient_normals_thinned<ConcurrencyTag>(sorted.points, sorted.tree, k, graph_k, policy, rounds, sorted.normals,
                                                 &sub, &completed);
    if (!completed) throw_cancelled(fn);
  } else if (policy == Orientation_policy::PRIORITY_PROPAGATION) {
    Progress sub(progress, 0.0, 0.95);
    bool completed = true;
    rep = orient_normals_priority<ConcurrencyTag>(sorted.points, sorted.tree, k, rounds, sorted.normals, &sub,
                                                  &completed);
    if (!completed) throw_cancelled(fn);
  } else {
    rep = orient_normals_mst<ConcurrencyTag>(sorted.points, sorted.tree, k, sorted.normals);
  }
  Vec3_array normals = sorted.permutation.scatter(sorted.normals);
  if (thinned || policy == Orientation_policy::MINIMUM_SPANNING_TREE) {  // only signs change: the user's vectors
    Vec3_array original;
    access.read_normals(original);
    for (std::size_t i = 0; i < normals.size(); ++i)
      normals[i] = normals[i].dot(original[i]) < 0.0 ? Vec3(-original[i]) : original[i];
  }
  if (flip)
    for (Vec3& v : normals) v = -v;
  report_or_throw(progress, 1.0, fn);
  access.write_normals(normals);
  return rep;
}

}  // namespace ICon

#endif  // ICON_ORIENT_NORMALS_H
