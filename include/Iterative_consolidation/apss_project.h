// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Projection onto the Algebraic Point Set Surface of an oriented point set (Guennebaud & Gross
// 2007; thesis section 3.3; ALGORITHMS.md 4.3-4.6, decision 4). Manual:
// doc/Iterative_consolidation/apss.md. Engine: internal/apss_engine.h.
#ifndef ICON_APSS_PROJECT_H
#define ICON_APSS_PROJECT_H

#include <Iterative_consolidation/config.h>
#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/named_parameters.h>
#include <Iterative_consolidation/internal/apss_engine.h>
#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/operator_input.h>
#include <Iterative_consolidation/internal/options.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/spacing.h>
#include <Iterative_consolidation/internal/validation.h>

#include <CGAL/tags.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace ICon {

namespace internal {

/// Options of apss_project(), read from the named parameters and validated.
struct Apss_project_options {
  double h = 0.0;
  Apss_projection_settings projection;
};

/// Reads and validates number_of_iterations, projection_tolerance and a given neighbor_radius
/// (before the set-up; the default h needs the points: derive_apss_support()).
template <typename NamedParameters>
Apss_project_options read_apss_project_options(const char* fn, const NamedParameters& np) {
  Apss_project_options o;
  o.projection.max_steps =
      static_cast<unsigned>(count_option(fn, "number_of_iterations", np, CGAL::internal_np::number_of_iterations,
                                         apss_default_max_projection_steps, 1, max_iterations));
  o.projection.tolerance = real_option(fn, "projection_tolerance", np, ICon::internal_np::projection_tolerance,
                                       apss_default_projection_tolerance, Real_range{0.0, HUGE_VAL, false, true});
  o.h = real_option(fn, "neighbor_radius", np, CGAL::internal_np::neighbor_radius, 0.0, positive_reals());
  return o;
}

/// The default support h = 2 L_avg of `local_points` (order-independent estimate).
template <typename ConcurrencyTag>
double derive_apss_support(const char* fn, const Vec3_array& local_points) {
  const double h =
      support_over_l_avg * order_independent_mean_knn_spacing<ConcurrencyTag>(local_points, l_avg_neighbors);
  require(std::isfinite(h) && h > 0.0, fn,
          "cannot derive neighbor_radius (the points have no distinct neighbours): give neighbor_radius");
  return h;
}

/// The set-up both apss_project() overloads share: the options, the oriented points (validated,
/// in a local frame) and the support h (given, or derived from the points).
struct Apss_project_input {
  Apss_project_options options;
  Operator_input input;
};

template <typename ConcurrencyTag, typename Access, typename NamedParameters>
Apss_project_input read_apss_project_input(const char* fn, const Access& access, const NamedParameters& np) {
  static_assert(Access::may_have_normals(), "apss_project needs oriented normals: give a normal_map");
  Apss_project_input r;
  r.options = read_apss_project_options(fn, np);
  r.input =
      read_operator_input(fn, access, Input_requirements{apss_min_fit_points, 1, true, false}, Normal_use::REQUIRED);
  if constexpr (!is_given<NamedParameters, CGAL::internal_np::neighbor_radius_t>())
    r.options.h = derive_apss_support<ConcurrencyTag>(fn, r.input.points);
  return r;
}

/// Projects the local `queries` onto the APSS of `in` (apss_project_all), reporting to the
/// `callback` of `np`; a cancel throws ICon::Operation_cancelled before anything is returned.
template <typename ConcurrencyTag, typename NamedParameters>
void project_onto_apss(const char* fn, const Apss_project_input& in, const Vec3_array& queries,
                       const NamedParameters& np, Vec3_array& out_points, Vec3_array& out_normals,
                       std::vector<std::uint8_t>& defined) {
  Progress progress(np);
  report_or_throw(progress, 0.0, fn);
  Apss_surface surface;
  surface.build<ConcurrencyTag>(in.input.points, in.input.normals, in.options.h);
  if (!apss_project_all<ConcurrencyTag>(surface, queries, in.options.projection, out_points, out_normals, defined,
                                        [&](double f) { return progress.report(f); }))
    throw_cancelled(fn);
}

}  // namespace internal

/// \ingroup PkgIconRef
/// \brief Projects every point of `points` onto the APSS of `points` itself (smoothing), in place:
/// positions and normals are overwritten.
///
/// The surface is defined by the input as given (all projections read the unmodified points:
/// Jacobi). For each point q: x_0 = q; fit the algebraic sphere at x_k from the oriented points
/// within h (closed form of ALGORITHMS.md 4.3, weights (1 - r^2/h^2)^4, Eq. 3.9); x_{k+1} = the
/// orthogonal projection of q onto that sphere; stop when |x_{k+1} - x_k| < projection_tolerance * h
/// or after number_of_iterations fits. The new normal is the unit gradient of the last sphere, so
/// it keeps the orientation of the input normals. A point with fewer than 3 points within h keeps
/// its position and normal. The result is bit-identical for every ConcurrencyTag, thread count and
/// order of the points.
///
/// \tparam ConcurrencyTag `CGAL::Sequential_tag`, `CGAL::Parallel_tag` or `CGAL::Parallel_if_available_tag`.
/// \param points oriented points (read and written through the maps).
/// \param np named parameters, all optional:
///  - `point_map`, `normal_map`, `geom_traits`: as in CGAL; oriented normals are required (not
///    necessarily unit; zero or non-finite normals are refused).
///  - `neighbor_radius` (default 2 L_avg, L_avg the mean distance from a point to its 20 nearest
///    points: about 35 points per ball on a uniform sampling, the thesis' support): h.
///  - `number_of_iterations` (default 16): maximum number of fits per point, >= 1.
///  - `projection_tolerance` (default 1e-3): the iteration stops when a move is below this times h.
///  - `callback` (default none): progress in [0, 1] from the calling thread; returning false
///    cancels: the points are left unchanged and ICon::Operation_cancelled is thrown.
/// \returns the number of points that had fewer than 3 points within h (left unchanged).
/// \throws ICon::Invalid_input before anything is modified when: fewer than 3 points, a
///   coordinate or normal is not finite, a normal is zero, the range has no normals, the points
///   coincide, or an option is out of range.
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange,
          typename NamedParameters = parameters::Default_named_parameters>
std::size_t apss_project(PointRange& points, const NamedParameters& np = parameters::default_values()) {
  using namespace internal;
  const char* fn = "apss_project";
  const Point_range_access<PointRange, NamedParameters> access(points, np);
  const Apss_project_input setup = read_apss_project_input<ConcurrencyTag>(fn, access, np);
  const Operator_input& in = setup.input;
  Vec3_array out_points, out_normals;
  std::vector<std::uint8_t> defined;
  project_onto_apss<ConcurrencyTag>(fn, setup, in.points, np, out_points, out_normals, defined);
  // Unprojected points keep the caller's position and normal (read back unchanged).
  Vec3_array world_points, world_normals;
  access.read_points(world_points);
  access.read_normals(world_normals);
  std::size_t undefined = 0;
  for (std::size_t i = 0; i < out_points.size(); ++i) {
    if (defined[i]) {
      world_points[i] = in.frame.to_world(out_points[i]);
      world_normals[i] = out_normals[i];
    } else {
      ++undefined;
    }
  }
  access.write_points(world_points);
  access.write_normals(world_normals);
  return undefined;
}

/// \ingroup PkgIconRef
/// \brief Projects `queries` onto the APSS of the oriented `points` and writes the projected points
/// with their unit normals to `output` (in the order of `queries`); `points` is not modified.
///
/// Same iteration as the in-place overload, starting at each query. A query with fewer than 3
/// points within h is written unchanged with a zero normal. Bit-identical for every ConcurrencyTag,
/// thread count, and order of `points`.
///
/// \tparam QueryRange a range of the `Point_3` of `geom_traits`.
/// \tparam OutputIterator accepts `std::pair<Point_3, Vector_3>`.
/// \param np named parameters of `points`: as the in-place overload (`point_map`, `normal_map`,
///   `geom_traits`, `neighbor_radius`, `number_of_iterations`, `projection_tolerance`, `callback`:
///   on cancel nothing is written and ICon::Operation_cancelled is thrown).
/// \returns the output iterator past the last pair written.
/// \throws ICon::Invalid_input before anything is written: as the in-place overload, or a query
///   coordinate is not finite.
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange, typename QueryRange,
          typename OutputIterator, typename NamedParameters = parameters::Default_named_parameters>
OutputIterator apss_project(PointRange& points, const QueryRange& queries, OutputIterator output,
                            const NamedParameters& np = parameters::default_values()) {
  using namespace internal;
  const char* fn = "apss_project";
  using Access = Point_range_access<PointRange, NamedParameters>;
  const Access access(points, np);
  const Apss_project_input setup = read_apss_project_input<ConcurrencyTag>(fn, access, np);
  const Operator_input& in = setup.input;
  Vec3_array qs;
  for (const auto& q : queries) qs.emplace_back(CGAL::to_double(q.x()), CGAL::to_double(q.y()), CGAL::to_double(q.z()));
  check_finite(fn, qs, "query");
  to_local(in.frame, qs);
  Vec3_array out_points, out_normals;
  std::vector<std::uint8_t> defined;
  project_onto_apss<ConcurrencyTag>(fn, setup, qs, np, out_points, out_normals, defined);
  for (std::size_t i = 0; i < qs.size(); ++i)
    *output++ = std::make_pair(Access::to_point(in.frame.to_world(out_points[i])), Access::to_vector(out_normals[i]));
  return output;
}

}  // namespace ICon

#endif  // ICON_APSS_PROJECT_H
