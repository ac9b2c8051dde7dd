// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The iterative consolidation driver (thesis Algorithm 1, sections 3.1 and 3.5; ALGORITHMS.md
// section 6). Engine: internal/consolidation_engine.h. Manual: doc/Iterative_consolidation/consolidation.md.
#ifndef ICON_ITERATIVE_CONSOLIDATION_DRIVER_H
#define ICON_ITERATIVE_CONSOLIDATION_DRIVER_H

#include <Iterative_consolidation/config.h>
#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/Orientation_policy.h>
#include <Iterative_consolidation/named_parameters.h>
#include <Iterative_consolidation/select_upsampled_points.h>
#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/consolidation_engine.h>
#include <Iterative_consolidation/internal/normal_estimation.h>
#include <Iterative_consolidation/internal/operator_input.h>
#include <Iterative_consolidation/internal/options.h>
#include <Iterative_consolidation/internal/orient_normals_engine.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/point_removal.h>
#include <Iterative_consolidation/internal/random.h>
#include <Iterative_consolidation/internal/validation.h>

#include <CGAL/tags.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

namespace ICon {

namespace internal {

/// The driver's normals of an input without normals (points in spatial order, `tree` on them):
/// PCA over k neighbours, k = `requested` (clamped to n - 1) or, when 0, choose_normal_neighbors();
/// oriented by `policy` (1 round). Up to 18 neighbours the priority propagation runs on the PCA's
/// own kNN graph (one kNN pass for the PCA, the propagation and its OAPCA pass); above, on a thinned
/// subset (pca_normals_priority_thinned). The MST policy orients over min(k, 18) neighbours.
/// Returns k. Deterministic for any thread count.
template <class ConcurrencyTag>
std::size_t estimate_consolidation_normals(const Vec3_array& points, const Kd_tree& tree, Orientation_policy policy,
                                           std::size_t requested, Vec3_array& normals) {
  const std::size_t n = points.size();
  const std::size_t k =
      requested > 0 ? std::min(requested, n - 1) : choose_normal_neighbors<ConcurrencyTag>(points, tree);
  if (policy == Orientation_policy::PRIORITY_PROPAGATION && k <= consolidation_normal_neighbors) {
    Knn_graph graph;
    build_knn_graph<ConcurrencyTag>(points, tree, k, graph);
    std::vector<double> variation;
    pca_normals_on_graph<ConcurrencyTag>(points, graph, normals, &variation);
    orient_normals_priority<ConcurrencyTag>(points, graph, variation, consolidation_orientation_rounds, normals);
  } else if (policy == Orientation_policy::PRIORITY_PROPAGATION) {
    std::vector<double> variation;
    pca_normals_priority_thinned<ConcurrencyTag>(points, tree, k, consolidation_normal_neighbors,
                                                 consolidation_orientation_rounds, normals, variation);
  } else {
    pca_normals<ConcurrencyTag>(points, tree, k, normals);
    orient_normals_mst<ConcurrencyTag>(points, tree, std::min(k, consolidation_normal_neighbors), normals);
  }
  return k;
}

}  // namespace internal

/// \ingroup PkgIconRef
/// \brief Consolidates `points` in place (thesis Algorithm 1): input outliers are removed,
/// up-sampled points that fill the holes are appended, and an oriented unit normal is written for
/// every point (context points excepted, see `point_is_context_map`). Returns the per-iteration report.
///
/// Stages (ALGORITHMS.md 6.1; each composes an operator's engine): normals (the input's, when
/// every one is finite and non-zero, else PCA over 18 neighbours and MST orientation, as
/// estimate_pca_normals() + orient_normals() with the priority policy); X0 = a seeded random subset of the points; per
/// iteration: OAWLOP (or WLOP) relaxation of the alive particles against the current points P, at
/// iteration 0 mean-shift removal of particle outliers, APSS repulsion of the alive particles,
/// up-sampling of the alive particles to the input's spacing (earlier particles as neighbours
/// only), at iteration 0 removal of the input points far from the up-sampled set (sample noise),
/// selection of the up-sampled points where P lacks samples and that lie near P's tangent plane
/// there, which join P. The next iteration
/// draws `m_i = 2 m |P^i| / |P^0|` alive particles from the points just added; the earlier
/// particles become static. Termination: ALGORITHMS.md 6.3. After the loop, the points of small
/// connected components are removed (`min_component_fraction`), the rim extension fills the
/// strips along the scan's rims (`number_of_rim_extension_steps`), the sparse regions are
/// densified and the rims they show extended (`densify_sparse_regions`), and the holes that remain
/// are closed by a watertight implicit where it is safe to (`close_holes`).
///
/// \tparam ConcurrencyTag `CGAL::Sequential_tag`, `CGAL::Parallel_tag` or
///         `CGAL::Parallel_if_available_tag`; the result is bit-identical for all of them, for
///         any number of threads and from run to run.
/// \tparam PointRange a `CGAL::Point_set_3` (its own point and normal properties; a normal property
///         is added when missing), or a container with `erase(iterator, end())` and
///         `push_back(value)` (e.g. `std::vector`) whose value type is default-constructible and
///         has a `point_map` and a `normal_map` that can be `put` on a value not (yet) in the
///         container (the maps of pairs, tuples and user structs are). New elements are
///         value-initialised, then their point and normal are written through the maps; other
///         members keep their value-initialised state.
///
/// \param points the point set; modified only when the function returns normally: the kept input
///        points first, in their order (removed ones erased), then the appended points.
/// \param np named parameters, all optional:
///  - `point_map`, `normal_map`, `geom_traits`: as in CGAL (a `normal_map` is required for
///    containers other than `CGAL::Point_set_3`).
///  - `select_percentage` (default 5): percentage of the input drawn as initial particles, in (0, 100].
///  - `number_of_iterations` (default 35, CGAL's): WLOP iterations per outer iteration, in [1, 1e6].
///  - `orientation_aware` (default `true`): OAWLOP (Eq. 3.4) or plain WLOP relaxation.
///  - `min_component_fraction` (default 0.01): after the loop, the points (input and added) of the
///    connected components of the graph linking points closer than 3 times the target spacing
///    that hold fewer than this fraction of the input points are removed (outlier clusters,
///    isolated outliers and the points added around them; never the largest component, never
///    anchors or context points, nor a point within 2 target spacings of the tangent plane of its
///    6 nearest points outside the small components), in [0, 1) (0: no removal). A separate part
///    of the scanned object with fewer points is removed too: lower it (or 0) for scenes of
///    several objects. The same components, found at iteration 0, block that iteration's
///    selection: no up-sampled point whose nearest point of P lies in one is added.
///  - `remove_particle_outliers` (default `true`): mean-shift removal at iteration 0 (factor
///    `mean_shift_factor`, default 3).
///  - `remove_sample_noise` (default `true`): removal, at iteration 0, of the input points farther
///    than `threshold_distance` from the up-sampled set (anchors exempt; a point on a flat sheet of
///    its 18 nearest points stays). After the loop, the removed points that a chain of points, each
///    link at most 2 target spacings, joins to the remaining points are given back (counted in
///    `Consolidation_report::restored_noise_points`): the up-sampled particle surface stops short
///    of thin parts' tips, whose samples continue the surface (ours; consolidation.md, "Thin
///    parts' tips are given back"). The loop runs without them; they are not centres of the rim
///    extension or the densification.
///  - `threshold_distance` (default: 3h/8 of iteration 0, measured; the thesis uses h): the
///    distance of the sample-noise removal.
///  - `number_of_repulsion_passes` (default 2): APSS repulsion passes per iteration, in [0, 1000].
///  - `maximum_number_of_iterations` (default 6): the iteration cap, in [1, 1000].
///  - `termination_drop_ratio` (default 0.4): stop when the number of new points drops by less
///    than this fraction, in [0, 1] (0: never by this rule).
///  - `termination_min_new_fraction` (default 1e-3): stop when an iteration adds at most
///    max(1, this * |P0|) points, in [0, 1].
///  - `selection_radius` (default 1.5 times the target spacing, measured with the projection
///    below; `select_upsampled_points` keeps 2): an up-sampled point joins P when no point of P is
///    closer than this.
///  - `project_added_points` (default `true`): each selected point is projected onto the APSS of
///    P (the input and the points added so far, support 2 L_avg of P; `apss_project`'s surface),
///    and takes that surface's normal, so that it continues the scanned surface into the gap
///    rather than lying on the smoother particle surface (ours, not in the thesis; measured in
///    consolidation.md). A point where that surface is undefined (fewer than 3 points of P within
///    the support) is not added (counted in `Consolidation_iteration::unsupported_points`).
///    `false`: the thesis' merge, unprojected, every selected point added.
///  - `number_of_rim_extension_steps` (default 3): after the loop, fronts of the rim extension
///    (ours, not in the thesis; consolidation.md, "Rim extension"), in [0, 100]. A rim point of
///    the input (its nearest points leave an angle wider than 120 degrees around it in its tangent
///    plane: the up-sampling's boundary rule) adds one point a `selection_radius` away across that
///    gap, projected onto the APSS of P (with twice the support where that surface is undefined),
///    unless a point of P (or of the front) is closer than 0.9 times that radius, an anchor or
///    context point is its nearest point, another new point lies within the target spacing, or the
///    gap has no far side (no point of its 128 nearest beyond the candidate, within 60 degrees of
///    the gap's direction); the APSS normal goes with it. Each further step grows the front by one
///    more point. It fills the narrow occluded strips along the scan's rims that the particle
///    surface does not reach; the far-side test keeps open borders from growing (measured in
///    consolidation.md). 0: none.
///  - `rim_interpolation_reach` (default: h, the WLOP support of the last iteration; a length, in
///    [0, inf)): the rim extension's interpolation across holes (ours; consolidation.md,
///    "Interpolation across the hole"). The first front also casts a ray into the gap of each rim
///    point whose own candidate passed the tests but perhaps the far-side test (a hole wider than
///    it sees), candidates 2, 3, ... selection radii along it up to this reach; these, and the
///    candidates with no APSS of P under them, are placed on one algebraic sphere fitted to the
///    points of P around the candidate (those within the smallest radius at which they surround it,
///    leaving no angular gap wider than 135 degrees in its tangent plane, with 1.5 times that
///    radius as support), and kept only when that sphere explains their normals (weighted mean
///    1 - cos of the misfit at most 0.05) or, where it does not (a tube, a saddle), a quadratic
///    height field over the rim point's tangent plane fitted to the same points does (misfit at
///    most 0.025; consolidation.md, "Tubes and saddles: the quadratic fallback"), and the fit
///    moves the candidate by at most one selection radius.
///    An open border, with nothing on its far side, never surrounds a candidate. 0: no
///    interpolation (the rim extension as before: one step per front).
///  - `fill_pockets` (default `true`): the rim extension also fills pockets (ours; consolidation.md,
///    "Pockets"): a centre (an input point; in the later fronts, a point of the front before) that is
///    not a rim point, whose widest gap's two ends lie with it on a circle (in its tangent plane) of
///    radius at least `selection_radius` and at most four times it, proposes that circle's centre; kept when the candidate's own nearest points (its
///    orientation, not above their tangential distance) surround it, leaving no angular gap wider
///    than 135 degrees, then under the tests of the rim extension's candidates but the far-side test
///    (projection, normal, move, clearance, separation). It fills the holes of one to a few
///    selection radii, most of whose border points are not rim points (counted in
///    `Consolidation_report::rim_pocket_points`). Needs `number_of_rim_extension_steps` > 0.
///  - `densify_sparse_regions` (default `true`): the last stage (ours; consolidation.md,
///    "Densification of the sparse regions"): the points themselves (the input's, the selected and
///    the rim extension's) are up-sampled to the target spacing as `upsample_point_set` does, with
///    the points whose 10th nearest neighbour is at least 3 target spacings away as centres
///    (context points never); a new point is added when no point is closer than one target
///    spacing, its nearest point is not an anchor or context point, the APSS of the points is
///    defined there (it is projected onto it and takes its normal), and, projected, none of its 8
///    nearest points is an anchor or context point and at most 5 of them are the rim extension's.
///    It fills the areas the scan samples sparsely (grazing views), which the particles are too
///    few to span (counted in `Consolidation_report::densified_points`). Then the rims that the
///    densified regions show are extended once more (the rim extension with the same settings,
///    when `number_of_rim_extension_steps` > 0): its centres are the input points and the densified
///    points that their projection moved by at most 0.1 target spacings and that have at most 5 rim
///    points among their 16 nearest, and only those among the 16 nearest points of a rim point or of
///    such a densified point (counted in
///    `Consolidation_report::densified_rim_points`; consolidation.md, "The rims of the densified
///    regions"). `false` switches both off.
///  - `close_holes` (default `true`): the last stage (ours; consolidation.md, "Closing the
///    remaining holes"): the points (thinned on a grid to at most `hole_closure_max_points`) define
///    a Poisson implicit function (solved once; discretised as `CGAL::Poisson_reconstruction_function`
///    is, in our code so that it depends on the points only, not on addresses); its
///    zero set, walked on a grid of the thinning's cell size within the reach (the last iteration's
///    h, at least 8% of the points' bounding-box diagonal, so that the reach does not shrink as
///    the scan gets denser; option `hole_closure_reach`) of the points, is cut where no point lies
///    within 1.5 target spacings: the holes' surfaces.
///    One is kept when it is a disk (a bridge between two close sheets, or the closure of an open
///    border wider than twice the reach, is an annulus), lies on average neither far behind nor far
///    in front of the tangent planes of its 8 nearest points (mean elevation between -0.5 and 0.5:
///    a sheet across a crevice's mouth, a bulge over a gap) and has no anchor or context point among
///    them; its samples, moved onto the zero set, with the implicit's gradient as normal, are added
///    at least one target spacing apart and 1.5 from the points, unless one lies in front of the
///    tangent planes of more than 60% of the points within 4 target spacings (counted in
///    `Consolidation_report::closed_hole_points`, the holes in `closed_holes`). The implicit costs
///    about 30 microseconds per point of its input (about 0.3 s at the default), whatever the
///    input's size; the whole stage took 0.68-0.69 s on a 200k-point scan and 0.86-0.92 s on a 1M
///    one (session 28's bench scans).
///  - `hole_closure_max_points` (default 10 000, at least 100): the size of the implicit's input;
///    more resolves narrower holes and costs proportionally more.
///  - `hole_closure_reach` (default 0: the larger of the last iteration's h and 8% of the
///    bounding-box diagonal of the points; a length in [0, inf)): how far from the points a closing
///    surface may lie, which bounds the holes closed (one wider than twice the reach is an annulus
///    within it, not added); reported in `Consolidation_report::hole_closure_reach`; fixed from
///    outside for a tiled run (the diagonal is the tile's and its context's).
///  - `target_spacing` (default: the input's mean positive nearest-neighbour distance): spacing of
///    the up-sampling; fixed from outside for a tiled run.
///  - `neighbor_radius` (default: L_avg of the particles, recomputed each iteration): WLOP ball
///    radius R, h = 2R; fixed from outside for a tiled run.
///  - `point_is_constrained_map` (default: none): anchors (section 3.5): never removed, no point
///    is inserted next to them, and the particles nearest to them stay static.
///  - `point_is_context_map` (default: none): a readable property map from the element to `bool`
///    marking context-only points (a tile's halo, DESIGN.md section 12; the static and handle
///    regions of a deformation). A context point takes part in every sum: the WLOP / OAWLOP data
///    term, the normal estimation and orientation neighbourhoods (its own normal is used, or
///    estimated, as any other), the default target spacing, and the selection's nearest-point test;
///    but it is never a particle (X0 is drawn from the other points, and `select_percentage`, `m_i`
///    and the termination rule count only the other points), never removed as sample noise, an
///    up-sampled point whose nearest point of P is a context point is not kept (it belongs to the
///    neighbouring tile), and the context point itself comes back bit-identical (its point and
///    normal are not written; a normal property that a `CGAL::Point_set_3` gets from this call
///    holds CGAL's default there). At least 24 particles must come from the other points.
///  - `number_of_neighbors` (default 0: chosen from the data): k of the PCA normal estimation when
///    the input has no normals, an integer in [0, 1000]. 0 chooses it by the noise
///    (ours; normals.md, "Neighbourhood size"): the first of 18, 27, 40, 60, 90 whose neighbourhoods
///    have a median surface variation of at most 0.07 (18 on the scans of the tests; 60-90 where
///    the depth noise is comparable to the spacing). Above 18 the orientation runs on a subset
///    thinned by sqrt(k / 18) in spatial order with 18 neighbours, and each point takes the sign of
///    its nearest subset point (the MST policy orients over min(k, 18) neighbours). The value used
///    is `Consolidation_report::normal_neighbors`.
///  - `orientation_policy` (default `ICon::Orientation_policy::PRIORITY_PROPAGATION`): how the
///    estimated normals are oriented when the input has none (as in orient_normals(), 1 round);
///    `MINIMUM_SPANNING_TREE` is the MST policy.
///  - `random_seed` (default a fixed seed): seed of the particle subsets.
///  - `callback` (default none): `std::function<bool(double)>` called from the calling thread with
///    the overall progress in [0, 1]; returning `false` cancels.
///
/// \throws ICon::Invalid_input before anything is modified: fewer than 32 points, a non-finite
///   coordinate, all points coincident, an option outside its range, too few particles
///   (select_percentage of the points that are not context below 24).
/// \throws ICon::Operation_cancelled when the callback cancels; `points` is then unchanged.
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange,
          typename NamedParameters = parameters::Default_named_parameters>
Consolidation_report iterative_consolidation(PointRange& points,
                                             const NamedParameters& np = parameters::default_values()) {
  using namespace internal;
  using Clock = std::chrono::steady_clock;
  const char* fn = "iterative_consolidation";
  const auto t0 = Clock::now();
  using Access = Point_range_access<PointRange, NamedParameters>;
  constexpr bool is_ps3 = is_point_set_3<std::remove_const_t<PointRange>>::value;
  static_assert(is_ps3 || normal_map_given<NamedParameters>(),
                "iterative_consolidation writes normals: give a normal_map (or use CGAL::Point_set_3)");
  constexpr bool has_anchors = is_given<NamedParameters, CGAL::internal_np::point_is_constrained_t>();
  constexpr bool has_context = is_given<NamedParameters, ICon::internal_np::point_is_context_map_t>();

  // ---- options
  Consolidation_settings s;
  s.select_percentage = real_option(fn, "select_percentage", np, CGAL::internal_np::select_percentage,
                                    consolidation_default_select_percentage, Real_range{0.0, 100.0, true, false});
  s.wlop_iterations = unsigned(count_option(fn, "number_of_iterations", np, CGAL::internal_np::number_of_iterations,
                                            wlop_default_iterations, 1, max_iterations));
  s.orientation_aware = value_option(np, ICon::internal_np::orientation_aware, true);
  s.remove_particle_outliers = value_option(np, ICon::internal_np::remove_particle_outliers, true);
  s.mean_shift_factor = real_option(fn, "mean_shift_factor", np, ICon::internal_np::mean_shift_factor,
                                    mean_shift_default_factor, positive_reals());
  s.min_component_fraction =
      real_option(fn, "min_component_fraction", np, ICon::internal_np::min_component_fraction,
                  consolidation_default_min_component_fraction, Real_range{0.0, 1.0, false, true});
  s.remove_sample_noise = value_option(np, ICon::internal_np::remove_sample_noise, true);
  s.repulsion_passes =
      unsigned(count_option(fn, "number_of_repulsion_passes", np, ICon::internal_np::number_of_repulsion_passes,
                            apss_default_repulsion_passes, 0, 1000));
  s.max_iterations =
      count_option(fn, "maximum_number_of_iterations", np, ICon::internal_np::maximum_number_of_iterations,
                   consolidation_default_max_iterations, 1, 1000);
  s.drop_ratio = real_option(fn, "termination_drop_ratio", np, ICon::internal_np::termination_drop_ratio,
                             consolidation_default_drop_ratio, Real_range{0.0, 1.0});
  s.min_new_fraction =
      real_option(fn, "termination_min_new_fraction", np, ICon::internal_np::termination_min_new_fraction,
                  consolidation_default_min_new_fraction, Real_range{0.0, 1.0});
  s.selection_radius =
      real_option(fn, "selection_radius", np, ICon::internal_np::selection_radius, 0.0, positive_reals());
  s.project_added_points =
      value_option(np, ICon::internal_np::project_added_points, consolidation_default_project_added_points);
  s.rim_extension_steps =
      unsigned(count_option(fn, "number_of_rim_extension_steps", np, ICon::internal_np::number_of_rim_extension_steps,
                            consolidation_default_rim_extension_steps, 0, 100));
  s.rim_interpolation_reach = real_option(fn, "rim_interpolation_reach", np, ICon::internal_np::rim_interpolation_reach,
                                          -1.0, non_negative_reals());
  s.hole_closure_reach =
      real_option(fn, "hole_closure_reach", np, ICon::internal_np::hole_closure_reach, 0.0, non_negative_reals());
  s.fill_pockets = value_option(np, ICon::internal_np::fill_pockets, consolidation_default_fill_pockets);
  s.densify_sparse_regions =
      value_option(np, ICon::internal_np::densify_sparse_regions, consolidation_default_densify_sparse_regions);
  s.close_holes = value_option(np, ICon::internal_np::close_holes, consolidation_default_close_holes);
  s.hole_closure_max_implicit_points =
      count_option(fn, "hole_closure_max_points", np, ICon::internal_np::hole_closure_max_points,
                   hole_closure_default_max_implicit_points, hole_closure_min_points, std::size_t(1) << 26);
  s.spacing = real_option(fn, "target_spacing", np, ICon::internal_np::target_spacing, 0.0, positive_reals());
  s.radius = real_option(fn, "neighbor_radius", np, CGAL::internal_np::neighbor_radius, 0.0, positive_reals());
  s.noise_threshold =
      real_option(fn, "threshold_distance", np, CGAL::internal_np::threshold_distance, 0.0, positive_reals());
  s.seed = random_seed(np);
  const std::size_t normal_neighbors =
      count_option(fn, "number_of_neighbors", np, ICon::internal_np::number_of_neighbors, 0, 0, 1000);
  const Orientation_policy policy =
      value_option(np, ICon::internal_np::orientation_policy, consolidation_default_orientation_policy);
  require(policy == Orientation_policy::MINIMUM_SPANNING_TREE || policy == Orientation_policy::PRIORITY_PROPAGATION, fn,
          "orientation_policy is not an Orientation_policy value");

  // ---- read and validate everything before computing
  Access access(points, np);
  Operator_input in = read_operator_input(fn, access, Input_requirements{32, 32, true, true}, Normal_use::NONE);
  const std::size_t N = in.points.size();
  Consolidation_data d;
  std::size_t n_context = 0;
  if constexpr (has_context) {
    const auto cmap = parameters::get_parameter(np, ICon::internal_np::point_is_context_map);
    d.context.reserve(N);
    for (auto it = std::begin(points); it != std::end(points); ++it) {
      d.context.push_back(bool(get(cmap, *it)) ? 1 : 0);
      n_context += d.context.back();
    }
  }
  const std::size_t n_owned = N - n_context;
  const std::size_t m = static_cast<std::size_t>(double(n_owned) * (s.select_percentage / 100.0));
  require(m >= consolidation_min_particles, fn,
          "select_percentage " + std::to_string(s.select_percentage) + " of " + std::to_string(n_owned) +
              " points that are not context gives " + std::to_string(m) + " particles, fewer than " +
              std::to_string(consolidation_min_particles));
  d.points = in.points;
  // Input normals: used when there are normals and every one is finite and non-zero.
  bool use_input_normals = false;
  if (access.has_normals()) {
    Vec3_array normals;
    access.read_normals(normals);
    bool valid = true;
    for (const Vec3& n : normals) valid = valid && n.allFinite() && n.squaredNorm() > 0.0;
    if (valid) {
      validate_and_normalize_normals(fn, normals);
      d.normals = std::move(normals);
      use_input_normals = true;
    }
  }
  if constexpr (has_anchors) {
    const auto amap = parameters::get_parameter(np, CGAL::internal_np::point_is_constrained);
    d.anchor.reserve(N);
    for (auto it = std::begin(points); it != std::end(points); ++it) d.anchor.push_back(bool(get(amap, *it)) ? 1 : 0);
  }

  Progress progress(np);
  report_or_throw(progress, 0.0, fn);
  Consolidation_report rep;
  rep.input_normals_used = use_input_normals;

  // ---- normals (PCA + MST orientation) when the input has none
  if (!use_input_normals) {
    const auto tn = Clock::now();
    const Sorted_input sorted(in, ConcurrencyTag());
    Vec3_array normals;
    rep.normal_neighbors =
        estimate_consolidation_normals<ConcurrencyTag>(sorted.points, sorted.tree, policy, normal_neighbors, normals);
    d.normals = sorted.permutation.scatter(normals);
    rep.time_normals = seconds_between(tn, Clock::now());
  }
  report_or_throw(progress, 0.1, fn);

  // ---- the loop (on copies: a cancel leaves the caller's data unchanged)
  Progress sub(progress, 0.1, 0.97);
  if (!consolidate_points<ConcurrencyTag>(d, s, rep, sub)) throw_cancelled(fn);
  report_or_throw(progress, 0.97, fn);

  // ---- write back: remove, write the kept points' normals, append
  // (context points are never removed, and their normal is not written: they come back as they were)
  auto first_removed = stable_partition_by_flags(points, d.removed);
  Vec3_array kept_normals;
  std::vector<std::uint8_t> kept_context;
  for (std::size_t i = 0; i < N; ++i)
    if (!d.removed[i]) {
      kept_normals.push_back(d.normals[i]);
      kept_context.push_back(d.context.empty() ? 0 : d.context[i]);
    }
  if constexpr (is_ps3) {
    points.remove(first_removed, points.end());
    points.collect_garbage();
    if (!points.has_normal_map()) points.add_normal_map();
    std::size_t i = 0;
    for (auto it = points.begin(); it != points.end(); ++it, ++i)
      if (!kept_context[i]) points.normal(*it) = Access::to_vector(kept_normals[i]);
    for (std::size_t k = 0; k < d.added_points.size(); ++k)
      points.insert(Access::to_point(in.frame.to_world(d.added_points[k])), Access::to_vector(d.added_normals[k]));
  } else {
    points.erase(first_removed, points.end());
    Access out(points, np);
    std::size_t i = 0;
    for (auto it = std::begin(points); it != std::end(points); ++it, ++i)
      if (!kept_context[i]) put(out.normal_map, *it, Access::to_vector(kept_normals[i]));
    using Value = typename std::iterator_traits<decltype(std::begin(points))>::value_type;
    for (std::size_t k = 0; k < d.added_points.size(); ++k) {
      Value v{};
      put(out.point_map, v, Access::to_point(in.frame.to_world(d.added_points[k])));
      put(out.normal_map, v, Access::to_vector(d.added_normals[k]));
      points.push_back(v);
    }
  }
  rep.output_points = static_cast<std::size_t>(std::distance(std::begin(points), std::end(points)));
  rep.time_total = seconds_between(t0, Clock::now());
  progress.report(1.0);
  return rep;
}

}  // namespace ICon

#endif  // ICON_ITERATIVE_CONSOLIDATION_DRIVER_H
