// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Interpolatory sqrt(3)-like up-sampling on PN triangles with adaptive stopping (thesis section
// 3.4.1 after [GBP05], errata E7, E8; ALGORITHMS.md sections 5.1-5.4, decision 5).
// Manual: doc/Iterative_consolidation/upsampling.md. Engine: internal/refinement_engine.h.
#ifndef ICON_UPSAMPLE_POINT_SET_H
#define ICON_UPSAMPLE_POINT_SET_H

#include <Iterative_consolidation/config.h>
#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/named_parameters.h>
#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/operator_input.h>
#include <Iterative_consolidation/internal/options.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/refinement_engine.h>
#include <Iterative_consolidation/internal/spacing.h>
#include <Iterative_consolidation/internal/validation.h>

#include <CGAL/tags.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <type_traits>
#include <utility>

namespace ICon {
namespace internal {

/// Count mode: rounds of refinement with a shrinking target until the total count is reached.
constexpr unsigned upsample_count_rounds = 16;
/// Smallest shrink of the target between two rounds of count mode (the area estimate
/// target ~ 1 / sqrt(count) may be optimistic on holes; this bounds the number of rounds).
constexpr double upsample_count_min_shrink = 0.8;
/// Hard cap on the new points when only a spacing is given: this many times the input count
/// (a target far below the input spacing would otherwise exhaust memory).
constexpr std::size_t upsample_max_growth = 1000;

}  // namespace internal

/// \ingroup PkgIconRef
/// \brief Interpolatory up-sampling: inserts new oriented points where the local density of
/// `points` is too low, on the smooth surface the points and their normals define (curved PN
/// triangles), and writes only the new points to `output`. The input is neither moved nor
/// reordered (the scheme is interpolatory).
///
/// Passes of a sqrt(3)-like refinement: around every refinable centre, a one-ring of its
/// `number_of_neighbors` nearest points in the tangent plane (pruned to a Gabriel-like ring), a
/// fan of triangles, a new point at each triangle's PN centroid
/// `q* = V - (1/6) sum_i ((V - P_i) . N_i) N_i` with the PN normal (ALGORITHMS.md 5.2); triangles
/// shared by several fans are inserted once; new points are centres in the next pass. A centre is
/// refinable while its nearest neighbour is at least the target spacing away (thesis T-3.18); the
/// run stops when none is. A fan never spans more than 120 degrees between two consecutive ring
/// points (open boundaries do not grow); a fan with such a gap is rebuilt from 8 * k neighbours,
/// so that holes of a radius up to about 4 spacings are spanned from their rim and filled.
///
/// \tparam ConcurrencyTag `CGAL::Sequential_tag`, `CGAL::Parallel_tag` or
///         `CGAL::Parallel_if_available_tag`; the output is bit-identical for all and for any
///         number of threads.
/// \tparam OutputIterator accepts `std::pair<Point_3, Vector_3>` (new point, unit oriented normal),
///         `Point_3` and `Vector_3` of `geom_traits`.
///
/// \param points the oriented input points (read only), e.g. the particles of WLOP/OAWLOP.
/// \param output receives the new points, in order of insertion (pass by pass, the largest gaps
///        first within a pass).
/// \param np named parameters, all optional except the normals:
///  - `point_map`, `geom_traits`: as in CGAL.
///  - `normal_map` (required; a `CGAL::Point_set_3` must have a normal property): oriented normals,
///    non-zero (not necessarily unit).
///  - `target_spacing` (default: the mean positive nearest-neighbour distance of `points`,
///    thesis Eq. 3.18 with erratum E8, duplicates ignored): centres whose nearest neighbour is
///    closer than this are not refined. New points are at least half of it from any other point.
///  - `number_of_output_points` (default: not used): instead of a spacing, the total number of
///    points wanted, input included (as CGAL's `edge_aware_upsample_point_set`), larger than the
///    input size. The target spacing is then lowered in rounds until the count is reached; the last
///    pass is truncated, keeping its largest gaps first. Exclusive with `target_spacing`.
///  - `number_of_neighbors` (default 16, ALGORITHMS.md 5.1): k of the one-ring candidates, in [3, 64]
///    (fans with a gap are rebuilt from 8 k).
///  - `particle_is_static_map` (default: no static point): a readable property map whose key is the
///    range's value type (as for WLOP) and whose value converts to `bool`. Static points are never centres (no
///    refinement around them) but are neighbours of the others (adaptive up-sampling, thesis
///    3.4.1: only the alive particles and the points inserted from them are centres).
///  - `callback` (default none): `std::function<bool(double)>` called from the calling thread after
///    each pass with the progress in [0, 1]; returning `false` stops, writes nothing to `output` and
///    throws `ICon::Operation_cancelled`.
///
/// \returns the output iterator past the last new point.
/// \throws ICon::Invalid_input before anything is written when: fewer than 3 points or fewer than 3
/// distinct points, a non-finite coordinate, no normals (a `Point_set_3` without normal property),
/// a zero or non-finite normal, `target_spacing` not positive and finite, `number_of_output_points`
/// not above the input size (or given with `target_spacing`), `number_of_neighbors` outside [3, 64].
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange, typename OutputIterator,
          typename NamedParameters = parameters::Default_named_parameters>
OutputIterator upsample_point_set(PointRange& points, OutputIterator output,
                                  const NamedParameters& np = parameters::default_values()) {
  using namespace internal;
  const char* fn = "upsample_point_set";
  using Access = Point_range_access<PointRange, NamedParameters>;
  constexpr bool spacing_given = is_given<NamedParameters, ICon::internal_np::target_spacing_t>();
  constexpr bool count_given = is_given<NamedParameters, CGAL::internal_np::number_of_output_points_t>();
  constexpr bool has_static = is_given<NamedParameters, ICon::internal_np::particle_is_static_map_t>();

  // ---- options
  Refinement_settings s;
  s.neighbors = count_option(fn, "number_of_neighbors", np, ICon::internal_np::number_of_neighbors,
                             refinement_default_neighbors, refinement_min_neighbors, refinement_max_neighbors);
  s.gap_neighbors = refinement_gap_neighbors_factor * s.neighbors;
  const double given_spacing =
      real_option(fn, "target_spacing", np, ICon::internal_np::target_spacing, 0.0, positive_reals());
  const std::size_t requested =
      count_option(fn, "number_of_output_points", np, CGAL::internal_np::number_of_output_points, std::size_t(0),
                   std::size_t(1), std::size_t(1) << 40);
  require(!(spacing_given && count_given), fn, "give either target_spacing or number_of_output_points, not both");

  // ---- read and validate everything before computing
  Access access(points, np);
  Operator_input in = read_operator_input(fn, access, Input_requirements{3, 3, true, false}, Normal_use::REQUIRED);
  const std::size_t N = in.points.size();
  require(!count_given || requested > N, fn,
          "number_of_output_points (" + std::to_string(requested) + ") must exceed the input size (" +
              std::to_string(N) + ")");
  Refinement_state st;
  st.points = std::move(in.points);
  st.normals = std::move(in.normals);
  st.can_be_centre.assign(N, 1);
  if constexpr (has_static) {
    const auto static_map = parameters::get_parameter(np, ICon::internal_np::particle_is_static_map);
    std::size_t i = 0;
    for (auto it = std::begin(points); it != std::end(points); ++it, ++i)
      st.can_be_centre[i] = bool(get(static_map, *it)) ? 0 : 1;
  }
  st.original_count = N;
  const Local_frame& frame = in.frame;

  // ---- default spacing
  Kd_tree tree;
  tree.build<ConcurrencyTag>(st.points.data(), N);
  const double p_min = nearest_neighbor_stats<ConcurrencyTag>(st.points, tree).mean;
  require(p_min > 0.0 && std::isfinite(p_min), fn, "the nearest-neighbour spacing of the points is zero");

  // ---- compute
  Progress progress(np);
  if (!count_given) {
    s.target_spacing = spacing_given ? given_spacing : p_min;
    s.max_new_points = upsample_max_growth * N;
    const Refinement_report r = refine_points<ConcurrencyTag>(st, s, progress);
    if (r.cancelled) throw_cancelled(fn);
  } else {
    const std::size_t wanted = std::size_t(requested);
    s.max_new_points = wanted - N;
    // Area estimate: the count grows as 1 / spacing^2.
    s.target_spacing = p_min * std::sqrt(double(N) / double(wanted));
    for (unsigned round = 0; round < upsample_count_rounds; ++round) {
      Progress sub(progress, double(round) / upsample_count_rounds, double(round + 1) / upsample_count_rounds);
      const Refinement_report r = refine_points<ConcurrencyTag>(st, s, sub);
      if (r.cancelled) throw_cancelled(fn);
      if (st.points.size() >= wanted) break;
      const double shrink = std::sqrt(double(st.points.size()) / double(wanted));
      s.target_spacing *= std::min(upsample_count_min_shrink, shrink);
    }
  }

  // ---- output
  for (std::size_t i = N; i < st.points.size(); ++i)
    *output++ = std::make_pair(Access::to_point(frame.to_world(st.points[i])), Access::to_vector(st.normals[i]));
  return output;
}

}  // namespace ICon

#endif  // ICON_UPSAMPLE_POINT_SET_H
