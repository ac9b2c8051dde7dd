// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The iterative consolidation driver on local arrays (thesis Algorithm 1, sections 3.1 and 3.5;
// ALGORITHMS.md section 6, decisions 6-8). It owns only the loop and its bookkeeping and composes
// the operators' engines:
//   Wlop_reference + wlop_relax          (wlop_engine.h)            OAWLOP / WLOP relaxation
//   mean_shift_outliers                  (mean_shift_engine.h)      particle outliers, i = 0
//   apss_repulse_particles               (apss_repulsion_engine.h)  APSS repulsion of alive particles
//   refine_points                        (refinement_engine.h)      up-sampling, statics as neighbours
//   points_far_from                      (far_point_engine.h)       sample-noise removal, i = 0
//   select_far_from_input                (refinement_engine.h)      selection of up-sampled points
//   Apss_surface + apss_project_all      (apss_engine.h)            projection of the selected points onto P
//   small_component_flags, unflag_near_tangent_plane (this file)  small-component removal, after the loop
//   extend_rims                          (rim_extension_engine.h)   rim extension, after the loop
//   densify_sparse_regions               (this file: refine_points,  densification of the sparse
//                                         select_far_from_input,     regions
//                                         apss_project_all)
//   close_holes                          (hole_closure_engine.h)    closure of the remaining holes, last
//
// Loop (ALGORITHMS.md 6.1):
//   m = floor(rho |P0|); X = seeded random subset of P (alive, with P's normals); i = 0
//   loop: R = L_avg(X) (or the fixed radius), h = 2R; relax the alive particles of X against P;
//         i = 0: mean-shift removal of particle outliers, anchors = particles whose nearest point
//         of P is an anchor (permanently static);
//         APSS repulsion of the alive particles; Y = refine(X) to the spacing of P0 (statics are
//         neighbours, never centres); i = 0: remove the (non-anchor) input points farther than
//         3h/8 from Y; P^{i+1} = the points of Y farther than the selection radius from P
//         whose nearest point of P is not an anchor and which lies within 30 degrees of the
//         tangent plane of P there (elevation guard), projected onto the APSS of P (ours); P = P u P^{i+1};
//         stop (section 6.3) when i + 1 >= max_iterations, |P^{i+1}| <= max(1, tau |P0|), or
//         (|P^i| - |P^{i+1}|) / |P^i| < drop (|P^0| = |P0|, so iteration 0 always goes on);
//         else every particle becomes static and m_i = round(2 m |P^{i+1}| / |P0|) new alive
//         particles (at least consolidation_min_new_particles, at most |P^{i+1}|) are drawn from
//         P^{i+1} with their normals.
//   iteration 0 (ours): the points of P in the small components below block the selection;
//   after the loop (ours, not in the thesis): remove the points of P (input points that are not
//   anchors or context, and added points) in the connected components of the graph "closer than 3
//   spacings" with fewer than min_component_fraction |P0| points, never the largest component
//   (outlier clusters, isolated outliers, and the points added around them), except the points
//   within 2 spacings of the tangent plane of their 6 nearest points outside the small components;
//   then (ours) the rim extension: each input rim point whose gap has a far side adds one point a
//   selection radius across it, on the APSS of P (number_of_rim_extension_steps fronts); the first
//   front's rays reach further into wider holes, on spheres interpolating the scan around them
//   (rim_interpolation_reach, default the last iteration's h); an input point that is not a rim
//   point but borders an empty circle wider than the selection radius adds that circle's centre
//   (fill_pockets); last (ours), P itself is up-sampled where its points are sparse at the scale of
//   several spacings, new points on the APSS of P (densify_sparse_regions).
// Context points (Consolidation_data::context, DESIGN.md section 12): part of P in every sum (the WLOP
// reference, the spacing, the selection's and the elevation guard's neighbours), never drawn as
// particles, never removed, and an up-sampled point whose nearest point of P is a context point is
// not selected (as for anchors); |P0| in m, m_i and the termination rule counts the other points.
// Everything works on copies: a cancel returns false and the caller's data are untouched.
// Deterministic: every engine is bit-identical for any ConcurrencyTag and thread count, and the
// random subsets come from one seeded generator.
#ifndef ICON_INTERNAL_CONSOLIDATION_ENGINE_H
#define ICON_INTERNAL_CONSOLIDATION_ENGINE_H

#include <Iterative_consolidation/Orientation_policy.h>
#include <Iterative_consolidation/internal/apss_engine.h>
#include <Iterative_consolidation/internal/apss_repulsion_engine.h>
#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/far_point_engine.h>
#include <Iterative_consolidation/internal/hole_closure_engine.h>
#include <Iterative_consolidation/internal/mean_shift_engine.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/normal_estimation.h>
#include <Iterative_consolidation/internal/random.h>
#include <Iterative_consolidation/internal/refinement_engine.h>
#include <Iterative_consolidation/internal/rim_extension_engine.h>
#include <Iterative_consolidation/internal/spacing.h>
#include <Iterative_consolidation/internal/spatial_order.h>
#include <Iterative_consolidation/internal/types.h>
#include <Iterative_consolidation/internal/wlop_engine.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace ICon {

/// \ingroup PkgIconRef
/// Why iterative_consolidation() stopped (ALGORITHMS.md 6.3).
enum class Consolidation_termination {
  MAXIMUM_ITERATIONS,  ///< the iteration cap was reached
  FEW_NEW_POINTS,      ///< the last iteration added at most max(1, tau |P0|) points
  SLOW_DECREASE        ///< the number of new points dropped by less than the drop ratio (40%)
};

/// \ingroup PkgIconRef
/// What one iteration of iterative_consolidation() did; times in seconds (wall clock).
struct Consolidation_iteration {
  std::size_t alive_particles = 0;    ///< particles that moved (after outlier removal)
  std::size_t static_particles = 0;   ///< particles that only took part in the sums (incl. anchors)
  std::size_t removed_particles = 0;  ///< particle outliers removed by mean shift (iteration 0)
  /// Particles kept as neighbours but not up-sampling centres: fewer input points within h/2 than
  /// 5% of the particles' median (iteration 0, with the particle outlier removal).
  std::size_t unsupported_particles = 0;
  std::size_t upsampled_points = 0;      ///< points inserted by the up-sampling
  std::size_t selected_points = 0;       ///< up-sampled points added to P (|P^{i+1}|)
  std::size_t unsupported_points = 0;    ///< selected points not added: no APSS of P there (projection)
  std::size_t removed_input_points = 0;  ///< input points removed as sample noise (iteration 0)
  double h = 0.0;                        ///< WLOP support h = 2 * neighbor_radius of this iteration
  /// Stage times; time_selection includes the projection of the selected points.
  double time_wlop = 0.0, time_particle_outliers = 0.0, time_repulsion = 0.0, time_upsampling = 0.0,
         time_sample_noise = 0.0, time_selection = 0.0, time_total = 0.0;
};

/// \ingroup PkgIconRef
/// The report of iterative_consolidation().
struct Consolidation_report {
  std::vector<Consolidation_iteration> iterations;
  std::size_t input_points = 0;              ///< |P0| (context points included)
  std::size_t context_points = 0;            ///< context-only points among them (never moved, removed or output)
  std::size_t removed_input_points = 0;      ///< input points removed (sample noise, small components)
  std::size_t removed_component_points = 0;  ///< of them, removed after the loop as small components
  std::size_t restored_noise_points = 0;     ///< noise points given back (tips); components may still take some
  std::size_t added_points = 0;              ///< up-sampled points appended (rim extension included)
  std::size_t rim_extension_points = 0;      ///< of them, added by the rim extension after the loop
  std::size_t rim_interpolated_points = 0;   ///< of those, placed by its interpolation across the hole
  std::size_t rim_pocket_points = 0;         ///< of those, centres of pockets (empty circles, no rim)
  std::size_t densified_points = 0;          ///< of them, added by the densification of the sparse regions
  std::size_t densified_rim_points = 0;      ///< of them, added by the rim extension of the densified regions
  std::size_t closed_hole_points = 0;        ///< of them, added by the closure of the remaining holes
  std::size_t closed_holes = 0;              ///< holes closed (components of the implicit's surface kept)
  std::size_t output_points = 0;             ///< the container's size afterwards
  double noise_threshold = 0.0;              ///< distance of the sample-noise removal
  double spacing = 0.0;                      ///< target spacing of the up-sampling (P0's mean NN distance)
  double selection_radius = 0.0;             ///< radius of the selection of up-sampled points
  double rim_interpolation_reach = 0.0;      ///< reach of the rim extension's interpolation (0: none)
  double hole_closure_reach = 0.0;           ///< reach of the hole closure (0: the stage did not run)
  bool input_normals_used = false;           ///< false: normals were estimated (PCA) and oriented
  std::size_t normal_neighbors = 0;          ///< k of that PCA estimation (0 when the input's normals were used)
  Consolidation_termination termination = Consolidation_termination::MAXIMUM_ITERATIONS;
  double time_normals = 0.0;        ///< normal estimation and orientation (0 when given)
  double time_rim_extension = 0.0;  ///< the rim extension after the loop
  double time_densification = 0.0;  ///< the densification of the sparse regions and its rim extension
  double time_hole_closure = 0.0;   ///< the closure of the remaining holes, the last stage
  double time_total = 0.0;
};

namespace internal {

/// Default percentage of the input drawn as initial particles: rho = 5% (ALGORITHMS.md 6.1, Table 5.1,
/// CGAL's WLOP default).
constexpr double consolidation_default_select_percentage = 5.0;
/// Default iteration cap (the thesis reports 6 iterations on its 205k-point scan, section 5).
constexpr std::size_t consolidation_default_max_iterations = 6;
/// Termination (ALGORITHMS.md 6.3): stop when the number of new points drops by less than this
/// fraction from one iteration to the next (the thesis' 40%).
constexpr double consolidation_default_drop_ratio = 0.4;
/// Termination: stop when an iteration adds at most this fraction of |P0| (tau_abs, ALGORITHMS.md 6.3).
constexpr double consolidation_default_min_new_fraction = 1e-3;
/// m_i is at least this many particles (ALGORITHMS.md 6.2 guard m_min).
constexpr std::size_t consolidation_min_new_particles = 10;
/// Unsupported particles (ours, iteration 0 with the particle outlier removal): a particle with
/// fewer than consolidation_centre_support_over_median times the particles' median count of input
/// points within h/2 (consolidation_centre_support_radius_over_h) stays a neighbour of the
/// up-sampling but is never its centre. Where uniform outliers are dense, a particle among them has
/// other outlier particles as its 20 nearest, its mean shift stays small and the mean-shift removal
/// keeps it; each such particle has 1-2 input points within h/2, a particle on the surface at least
/// 15 (median about 200) on the six test scans. As centres they grew sheets far from the surface
/// for 17 of the 1M bench scan's 20 up-sampling passes, which the selection then discarded
/// (consolidation.md, "Outlier particles that the mean shift keeps"). Removing them instead moved
/// the neighbours of particles near holes and cost recovered hole area (elk, knot1). The median is
/// taken over at most consolidation_centre_support_sample particles, every (n / sample)-th one.
constexpr double consolidation_centre_support_over_median = 0.05;
constexpr double consolidation_centre_support_radius_over_h = 0.5;
constexpr std::size_t consolidation_centre_support_sample = 1024;
constexpr std::size_t consolidation_centre_support_max_neighbors = 512;

/// Clears can_be_centre[i] for the particles X[i] that consolidation_centre_support_* calls
/// unsupported by the input points in `tree` (ball of radius r); returns how many it cleared.
template <class ConcurrencyTag>
std::size_t exclude_unsupported_centres(const Vec3_array& X, const Kd_tree& tree, double r,
                                        std::vector<std::uint8_t>& can_be_centre) {
  const std::size_t n = X.size();
  if (n == 0 || tree.empty() || !(r > 0.0)) return 0;
  const double r2 = r * r;
  Per_thread<Knn_buffer> bufs;
  // Median count over an index-strided sample (deterministic), counts capped at the k searched.
  const std::size_t stride = std::max<std::size_t>(1, n / consolidation_centre_support_sample);
  const std::size_t samples = (n + stride - 1) / stride;
  const std::size_t k_cap = std::min(consolidation_centre_support_max_neighbors, tree.size());
  std::vector<std::size_t> counts(samples);
  for_each_index<ConcurrencyTag>(samples, [&](std::size_t j) {
    Knn_buffer& b = bufs.local();
    tree.knn(X[j * stride], k_cap, b);
    std::size_t c = 0;
    for (const Neighbor& q : b) c += q.squared_distance < r2;
    counts[j] = c;
  });
  std::nth_element(counts.begin(), counts.begin() + std::ptrdiff_t(samples / 2), counts.end());
  const double median = double(counts[samples / 2]);
  const std::size_t need = std::size_t(std::ceil(consolidation_centre_support_over_median * median));
  if (need == 0) return 0;
  const auto centres = [&] { return n - std::size_t(std::count(can_be_centre.begin(), can_be_centre.end(), 0)); };
  const std::size_t centres_before = centres();
  for_each_index<ConcurrencyTag>(n, [&](std::size_t i) {
    if (!can_be_centre[i]) return;
    Knn_buffer& b = bufs.local();
    tree.knn(X[i], need, b);
    if (b.size() < need || !(b[need - 1].squared_distance < r2)) can_be_centre[i] = 0;
  });
  return centres_before - centres();
}

/// Fewest initial particles: L_avg is a mean over 20 neighbours (thesis section 6.2), and the
/// mean-shift kNN uses k = 20.
constexpr std::size_t consolidation_min_particles = 24;
/// k of the PCA normals and of the MST orientation when the input has no normals (the demo's
/// and CGAL's examples' 18).
constexpr std::size_t consolidation_normal_neighbors = 18;
/// Default sample-noise removal distance over h of iteration 0 (measured on the test suite's cow and
/// bear scans, doc/Iterative_consolidation/consolidation.md): the thesis' h (section 3.4.3) keeps a
/// quarter of the outliers (0.6% of the output farther than 1% of the diagonal from the mesh);
/// 3h/8 keeps every inlier and 4-6% of the outliers (0.18% and 0.19% of the output far); 0.3 h
/// starts removing inliers (36 on the cow) where the up-sampled set does not reach (thin parts), and
/// h/4 removes hundreds, which costs completeness.
constexpr double consolidation_noise_threshold_over_h = 0.375;
/// Sample-noise exemption (ours): a point farther than the threshold from the up-sampled set is kept
/// when its consolidation_sheet_neighbors nearest other points of P form a sheet it lies on: their
/// surface variation at most consolidation_sheet_max_variation, the point within
/// consolidation_sheet_max_height_over_spacing spacings of their plane, and the farthest of them
/// within consolidation_sheet_max_radius_over_spacing spacings. Uniform outliers lie at least 2%
/// of the diagonal (3 spacings of the tests' scans) off the surface; a few points of an outlier
/// cluster pass (18 of its points look like a flattened cap), which the small-component removal
/// takes after the loop. The up-sampled particle surface does not reach a thin part's tip (the
/// README demo's cow horns: 82 inliers removed; consolidation.md, "Sheet samples are not noise").
constexpr std::size_t consolidation_sheet_neighbors = 18;
constexpr double consolidation_sheet_max_variation = 0.1;
constexpr double consolidation_sheet_max_height_over_spacing = 1.0;
constexpr double consolidation_sheet_max_radius_over_spacing = 4.0;

/// Clears far[i] for the points that consolidation_sheet_* describes as samples of a sheet.
template <class ConcurrencyTag>
void keep_sheet_samples(const Vec3_array& P, const Kd_tree& tree, double spacing, std::vector<std::uint8_t>& far) {
  Per_thread<Knn_buffer> bufs;
  for_each_index<ConcurrencyTag>(P.size(), [&](std::size_t i) {
    if (!far[i]) return;
    Knn_buffer& b = bufs.local();
    tree.knn(P[i], consolidation_sheet_neighbors + 1, b);
    if (b.size() < 4) return;
    const double r = consolidation_sheet_max_radius_over_spacing * spacing;
    if (!(b[b.size() - 1].squared_distance <= r * r)) return;
    Vec3 c = Vec3::Zero();
    std::size_t m = 0;
    for (const Neighbor& q : b)
      if (q.index != Index(i)) {
        c += P[q.index] - P[i];
        ++m;
      }
    c /= double(m);
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const Neighbor& q : b)
      if (q.index != Index(i)) {
        const Vec3 d = (P[q.index] - P[i]) - c;
        cov.noalias() += d * d.transpose();
      }
    const Plane_normal pn = normal_of_covariance(cov);
    if (pn.surface_variation <= consolidation_sheet_max_variation &&
        std::abs(c.dot(pn.normal)) <= consolidation_sheet_max_height_over_spacing * spacing)
      far[i] = 0;
  });
}

/// Sample-noise give-back (ours): after the loop, a point the sample-noise removal took is given back
/// when a chain of points joins it to P, each link at most consolidation_chain_link_over_spacing
/// target spacings (looked for among the consolidation_chain_neighbors nearest points). The loop
/// runs without these points, as before (measured: keeping them in the loop made its later
/// iterations grow the elk's holes off the surface). The up-sampled particle surface
/// stops short of the tips of thin parts (the cow's tail and horns, the elk's legs and antlers),
/// whose samples are then farther than the threshold from it yet continue the scanned surface at its
/// spacing: on the tests' cow scan, of the 79 points that only the sample-noise removal took (the
/// others go with their outlier clusters anyway), 76 were such inliers (within 0.6% of the diagonal
/// from the mesh; their 6th nearest neighbour within 2.8 spacings), 3 outliers more than 5% of the
/// diagonal away (their nearest neighbour 9 spacings or more away). A uniform outlier is farther than a link from every point; an outlier
/// cluster joins only when it nearly touches the surface.
constexpr double consolidation_chain_link_over_spacing = 2.0;
constexpr std::size_t consolidation_chain_neighbors = 16;

/// Clears far[i] for the points joined to a point that is not far (consolidation_chain_*). Rounds
/// of joins from the state at the round's start, so the result is the chains' closure whatever
/// the order or the threads.
template <class ConcurrencyTag>
void keep_chained_samples(const Vec3_array& P, const Kd_tree& tree, double spacing, std::vector<std::uint8_t>& far) {
  std::vector<Index> pending;
  for (std::size_t i = 0; i < P.size(); ++i)
    if (far[i]) pending.push_back(Index(i));
  if (pending.size() == P.size()) return;  // nothing to join to
  const double link = consolidation_chain_link_over_spacing * spacing;
  Per_thread<Knn_buffer> bufs;
  std::vector<std::uint8_t> joins;
  while (!pending.empty()) {
    joins.assign(pending.size(), 0);
    for_each_index<ConcurrencyTag>(pending.size(), [&](std::size_t k) {
      Knn_buffer& b = bufs.local();
      tree.knn(P[pending[k]], consolidation_chain_neighbors, b);
      for (const Neighbor& q : b)
        if (q.squared_distance <= link * link && !far[q.index]) {
          joins[k] = 1;
          break;
        }
    });
    std::size_t w = 0;
    for (std::size_t k = 0; k < pending.size(); ++k) {
      if (joins[k])
        far[pending[k]] = 0;
      else
        pending[w++] = pending[k];
    }
    if (w == pending.size()) break;
    pending.resize(w);
  }
}

/// Selection guard (ours, not in the thesis): an up-sampled point q far from P (selection radius)
/// fills a hole only when it lies near the tangent plane of P around the hole's border: with c
/// the centroid and nbar the mean normal of its consolidation_elevation_neighbors nearest points of
/// P, q is rejected when |(q - c) . nbar| > consolidation_max_elevation_sine * |q - c| (more than
/// 30 degrees out of that plane). Without it, the points of the up-sampled particle surface that
/// lie above or below P by more than the selection radius (where WLOP smooths a curved part) are
/// selected too: measured on the cow scan (doc/Iterative_consolidation/consolidation.md), 46% of the
/// selected points were then farther than 1% of the diagonal from the mesh.
constexpr double consolidation_max_elevation_sine = 0.5;
constexpr std::size_t consolidation_elevation_neighbors = 6;
/// Projection of the selected points onto the APSS of P (ours, not in the thesis): a selected
/// point lies on the up-sampled *particle* surface, which WLOP smooths, so it sits above or below
/// the scanned surface where that bends; projected onto the APSS of P (the input and the points
/// added so far, support h = support_over_l_avg L_avg of P), it continues the scan's own surface
/// into the gap. Measured on the end-to-end scans (cow, bear, homer, triceratops; grid 160; seeds
/// default, 1 and 2; selection radius 1.25 spacings; doc/Iterative_consolidation/consolidation.md,
/// "Projection of the added points"): the added points' mean distance to the mesh fell from 0.43 /
/// 0.22 / 0.29 / 0.30% of the diagonal to 0.19 / 0.069 / 0.25 / 0.14% (default seed), and the
/// added points farther than 1% from 136 to 52 over the 12 runs.
constexpr bool consolidation_default_project_added_points = true;
/// Default selection radius of the driver over the target spacing (P0's mean NN distance), with the
/// projection above. The operator select_upsampled_points keeps 2 (its points are not projected:
/// a smaller radius merges smoothed particle-surface points where the scan has samples). A smaller
/// radius fills more of the scan's missed area but also the ordinary gaps of an irregular sampling.
/// Measured over the same 12 runs, the recovered fraction of the missed area averaged 21.7% with
/// radius 2 unprojected (the former default), and with the projection 25.6% (1.75), 27.2% (1.5),
/// 29.8% (1.25), points farther than 1% of the diagonal at most 0.099% of the output with 1.5; on
/// CGAL's sphere_20k.xyz (21000 points, a complete random sampling) the driver added 33 / 191 / 768
/// / 2242 points with radius 2 / 1.75 / 1.5 / 1.25.
constexpr double consolidation_default_selection_radius_over_spacing = 1.5;
/// Default orientation of the estimated normals when the input has none: PRIORITY_PROPAGATION
/// (normals.md), measured on the test suite's cow scan (grid 220, 0.25% noise, 2% outliers +
/// clusters): the driver's output was 98.92% outward with the MST policy (344 kept input points
/// flipped, most on the horns, a thin part the tree crosses, and 48 of 220 added points), 99.22%
/// with this one (232 input points flipped); the bear stays at 100%.
constexpr Orientation_policy consolidation_default_orientation_policy = Orientation_policy::PRIORITY_PROPAGATION;
/// Rounds (propagation + OAPCA) of the priority policy: 1, orient_normals()'s default.
constexpr std::size_t consolidation_orientation_rounds = 1;
/// Small-component removal (ours, not in the thesis; doc/Iterative_consolidation/consolidation.md,
/// "Far points"): after the loop, the points of P (input and added) in the connected components of
/// the graph linking points closer than consolidation_component_link_over_spacing * spacing that
/// hold fewer than this fraction of |P0| are removed (never the largest component; anchors and
/// context points are kept). Measured on the end-to-end scans of the cow, bear, triceratops and
/// homer (grid 160, 2% uniform outliers at least 2% of the diagonal from the mesh, 3 clusters of 30
/// points): without it, kept uniform outliers and whole kept clusters (bear, triceratops: 30 points
/// each) were 69-96% of the output's points farther than 1% of the diagonal (0.135-0.395% of the
/// output); the clusters (0.11-0.20% of a scan) are the largest components after the object's, so 1%
/// (also the evaluation's pipeline_min_component_fraction) leaves a margin of 5; with it, 0-0.063%
/// of the output is far and at most 1 point within 1% of the mesh is removed.
/// The same components, found at iteration 0 after the sample-noise removal, also block that
/// iteration's selection (no up-sampled point whose nearest point of P lies in one is kept): the
/// particles that the mean shift keeps among dense outliers are up-sampled into the empty space
/// around them. Measured on the 1M-point bear scan of benchmarks.md ("End to end", 2% outliers):
/// iteration 0 selected 99 663 points, 98 959 of them with no point of P within the APSS support,
/// and the driver ran 5 iterations; with the blocking (714 points of P blocked) it selected 776 and
/// stopped after 1 iteration. On the four end-to-end scans (3 seeds) the output is unchanged except
/// the homer's and the triceratops' with the default seed, which gain recovered area (30.6 -> 32.7%,
/// 29.8 -> 32.6%) and lose far points (0.094 -> 0.040% on the homer).
constexpr double consolidation_default_min_component_fraction = 0.01;
/// Link length of the small-component graph over the target spacing (P0's mean nearest-neighbour
/// distance). Measured on the raw scans above: components at 3 spacings separate every cluster and
/// all but 0-1 uniform outliers, with 0-6 inliers (isolated grazing samples) in small components; at
/// 2.5 spacings 1-17 inliers, at 2 spacings 11-46; at 4 spacings no inlier, but 8-28 uniform outliers
/// stay linked to the object.
constexpr double consolidation_component_link_over_spacing = 3.0;
/// A point of a small component within this many target spacings of the tangent plane of its
/// consolidation_elevation_neighbors nearest points outside the small components is kept (an
/// isolated sample of the surface, e.g. a grazing sample in a hole). Measured: on the cow scan at
/// grid 200 the removal without it took 2 inliers and the completeness at 1% fell from 0.9934 to
/// 0.9924; with it every inlier is kept on the four end-to-end scans and the completeness equals
/// the run without removal. Outliers lie at least 3.6 spacings from the mesh there; the inliers'
/// distance to the plane of their 6 nearest points is at most 2.0 spacings.
constexpr double consolidation_component_plane_tolerance_over_spacing = 2.0;
/// Rim extension after the loop (ours, not in the thesis; internal/rim_extension_engine.h,
/// doc/Iterative_consolidation/consolidation.md, "Rim extension"): fronts of one point per rim
/// point of the input, each a selection radius from its rim point across its gap, on the APSS of
/// P, where the gap has a far side. Measured on the end-to-end scans (cow, bear, homer,
/// triceratops; grid 160; default seed): one front took the recovered fraction of the missed
/// area from 34.6 / 36.6 / 32.7 / 32.6% to 71.6 / 57.0 / 43.0 / 64.4%, the points farther than 1%
/// of the diagonal at 0.083 / 0.000 / 0.039 / 0.000% of the output (0.078 / 0 / 0.040 / 0 before),
/// nothing past the border of the open half bear. Three fronts, with the projection's fallback to
/// twice the support where the APSS of P is undefined (rim_extension_wide_support_factor; without
/// it the third front's candidates were almost all undefined), over 12 runs (4 scans x 3 seeds):
/// recovered 53.9% -> 60.9% on average (bear 57.0 -> 70.9%, homer 43.0 -> 50.3% with the default
/// seed), the worst far fraction 0.099% -> 0.130% of the output (cow: the fronts drift off where
/// the hidden surface bends away), the open half bear's farthest point 0.85% -> 0.96% of the
/// diagonal (an added point; the requirement is 1%). Fronts 4-6 added at most 7 points.
constexpr unsigned consolidation_default_rim_extension_steps = 3;
/// Whether the rim extension also fills pockets (ours; rim_extension_engine.h): holes of one to a
/// few selection radii, narrower than the rim rule sees, get their centre. Measured on the
/// end-to-end scans (consolidation.md, "Pockets"), default seed: recovered area cow 75.1 -> 79.2%,
/// bear 81.8 -> 85.2%, triceratops 74.5 -> 78.8%, homer 51.9 -> 55.9%, far points unchanged.
constexpr bool consolidation_default_fill_pockets = true;
/// Densification of the sparse regions, the last stage (ours, not in the thesis; consolidation.md,
/// "Densification of the sparse regions"): P itself (the input, the selected points and the rim
/// extension's) is up-sampled to the target spacing, and the new points farther than
/// consolidation_densification_radius_over_spacing spacings from P, projected onto the APSS of P,
/// are added. It fills the areas the scan samples sparsely (grazing views), which the particles,
/// a twentieth of the points, are too few to span. Measured on the end-to-end scans (grid 160,
/// default seed): recovered area cow 79.2 -> 81.0%, bear 85.2 -> 90.4%, triceratops 78.8 -> 80.0%,
/// homer 55.9 -> 57.8%, elk 61.9 -> 65.1%, knot1 40.1 -> 44.0%, far points at most 0.155%; no
/// held-out scan (seeds 2 and 3, grid 220, diplodocus and fandisk too) lost recovered area.
constexpr bool consolidation_default_densify_sparse_regions = true;
/// The last stage (ours; consolidation.md "Closing the remaining holes"): the holes that the local
/// stages leave are closed by the zero set of CGAL's Poisson implicit of P (thinned to
/// hole_closure_default_max_implicit_points), where that surface is a disk within the reach (the
/// last iteration's h, at least consolidation_closure_min_reach_over_diagonal of the diagonal) in
/// front of the points around it (hole_closure_engine.h).
constexpr bool consolidation_default_close_holes = true;
/// The closure's reach (how far from P a closing surface may lie, which bounds the holes it closes:
/// a hole wider than twice the reach is an annulus within it) is the last iteration's h, and at
/// least this fraction of P's bounding-box diagonal (ours). h follows the particles' spacing, so
/// on its own it shrinks as the scan gets denser while the holes keep their size: on the tests'
/// scans (grid 160) h is 8.4-9.7% of the diagonal, at grid 400 3.5-3.8%, and there the bear's
/// largest hole (an annulus within h) stayed open: recovered area 50.7% against 99.6% at grid 160.
/// With the floor: 97.4% (consolidation.md, "The closure's reach on denser scans"); the 18 grid-160
/// scans of the six development meshes, seeds 1-3, are the same bit for bit; over grids 220-400 the
/// recovered area gains 4.1 points on average, but two scans of grid 300 lose 8.2 and 14.8.
constexpr double consolidation_closure_min_reach_over_diagonal = 0.08;
/// A point of P is a centre of the densification only when its
/// consolidation_densification_centre_neighbors-th nearest neighbour is at least
/// consolidation_densification_centre_radius_over_spacing target spacings away (the refinement's
/// own rule, a nearest neighbour at least one spacing away, still applies; the new points are
/// centres by that rule alone). On a dense scan whose depth noise exceeds the spacing most points
/// have a nearest neighbour beyond the spacing, in the noise's small gaps, and densifying those
/// costs time and adds points where nothing is missing. Measured (consolidation.md): on the 200k
/// bench scan the refinement's rule alone added 25 742 points in 1.06 s, 10 neighbours within 3
/// spacings 3 788 in 0.22 s; recovered area on the six end-to-end scans 70.1% against 69.7% on
/// average.
constexpr std::size_t consolidation_densification_centre_neighbors = 10;
constexpr double consolidation_densification_centre_radius_over_spacing = 3.0;
/// A densified point is kept when no point of P is closer than this many target spacings (the
/// loop's selection takes 1.5; here 1.25 lost 0.4 points of recovered area on average, 0.75 gained
/// 0.3 with more points).
constexpr double consolidation_densification_radius_over_spacing = 1.0;
/// A densified point is kept when at most consolidation_densification_max_extrapolated of its
/// consolidation_densification_support_neighbors nearest points of P are the rim extension's
/// (extrapolated beyond the scan): its far points came from densifying the driver's added points
/// (on knot1 51 of 1 947 densified points were farther than 1% of the diagonal, all with six or
/// more added points among their 8 nearest); counting only the rim extension's keeps the areas the
/// loop's selected points fill (bear 87.5% with all added points counted, 90.4% with these).
constexpr std::size_t consolidation_densification_support_neighbors = 8;
constexpr std::size_t consolidation_densification_max_extrapolated = 5;
/// After the densification, the rims that it makes visible are extended again (the rim extension
/// with the loop's settings; ours, consolidation.md "The rims of the densified regions"): a
/// densified region has the target spacing and a sharp rim where the scan's sparse samples had
/// none. The centres are the input points and the densified points that are firmly on the surface,
/// and only those among the consolidation_densified_rim_neighbors nearest points of a rim point or
/// a firm densified point (the points that a front may start from or next to; elsewhere nothing
/// has changed since the first rim extension). A densified point is firm when its projection onto
/// the APSS of P moved it by at most consolidation_densified_rim_max_move_over_spacing target
/// spacings and at most consolidation_densified_rim_max_extrapolated of its
/// consolidation_densified_rim_neighbors nearest points of P are the rim extension's. Measured on
/// the end-to-end scans (dumps of the densified points with their distance to the mesh): those
/// 0.5% of the diagonal or more from the mesh had a median move of 0.11-0.21 spacings against
/// 0.03-0.04 for those within 0.25%, and 5-7 rim points among their 16 nearest against 1-4;
/// extended from, they gave knot1 0.298% of far points, gated 0.190%. On the 1M bench scan only 412 of 148 397 densified points are firm (its
/// depth noise exceeds its spacing): the centres, near rim points and firm densified points only,
/// are a few tens of thousands there.
constexpr std::size_t consolidation_densified_rim_neighbors = 16;
constexpr double consolidation_densified_rim_max_move_over_spacing = 0.1;
constexpr std::size_t consolidation_densified_rim_max_extrapolated = 5;

/// Cap on the points one up-sampling may insert, as a multiple of |P0| (memory guard only).
constexpr std::size_t consolidation_max_growth = 64;

struct Consolidation_settings {
  double select_percentage = consolidation_default_select_percentage;
  unsigned wlop_iterations = wlop_default_iterations;
  bool orientation_aware = true;
  bool remove_particle_outliers = true;
  double mean_shift_factor = mean_shift_default_factor;
  bool remove_sample_noise = true;
  unsigned repulsion_passes = apss_default_repulsion_passes;
  std::size_t max_iterations = consolidation_default_max_iterations;
  double drop_ratio = consolidation_default_drop_ratio;
  double min_new_fraction = consolidation_default_min_new_fraction;
  double radius = 0.0;            ///< fixed WLOP ball radius R (h = 2R); 0: L_avg of the particles, per iteration
  double spacing = 0.0;           ///< fixed target spacing of the up-sampling; 0: P0's mean NN distance
  double selection_radius = 0.0;  ///< 0: consolidation_default_selection_radius_over_spacing * spacing
  bool project_added_points = consolidation_default_project_added_points;
  unsigned rim_extension_steps = consolidation_default_rim_extension_steps;  ///< 0: no rim extension
  /// Reach of the rim extension's interpolation across holes; < 0: the last iteration's h; 0: none.
  double rim_interpolation_reach = -1.0;
  bool fill_pockets = consolidation_default_fill_pockets;  ///< the rim extension's pockets
  bool densify_sparse_regions = consolidation_default_densify_sparse_regions;
  bool close_holes = consolidation_default_close_holes;  ///< the last stage
  std::size_t hole_closure_max_implicit_points = hole_closure_default_max_implicit_points;
  /// The closure's reach; 0: the last iteration's h, at least
  /// consolidation_closure_min_reach_over_diagonal of P's bounding-box diagonal.
  double hole_closure_reach = 0.0;
  double noise_threshold = 0.0;  ///< sample-noise removal distance; 0: 3h/8 of iteration 0
  double max_elevation_sine = consolidation_max_elevation_sine;                  ///< >= 1: no elevation guard
  double min_component_fraction = consolidation_default_min_component_fraction;  ///< 0: no component removal
  std::uint64_t seed = 0;
};

/// The driver's data in local coordinates. In: points, unit oriented normals, anchor flags (empty:
/// none). Out: `removed` (per input point), the appended points and their normals, the report.
struct Consolidation_data {
  Vec3_array points, normals;
  std::vector<std::uint8_t> anchor;
  /// Context-only flags (empty: none): in every sum (WLOP reference, neighbourhoods, spacing), never
  /// a particle, never removed, and an up-sampled point whose nearest point of P is one is not kept.
  std::vector<std::uint8_t> context;
  std::vector<std::uint8_t> removed;
  Vec3_array added_points, added_normals;
};

inline double seconds_between(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

/// Connected components of the graph linking the points closer than `link` (inclusive): `small[i]`
/// = 1 when point i lies in a component with fewer than `min_size` points that is not the largest
/// one (the one of smallest least index on a tie). Lock-free union-find over a uniform grid, one
/// ball query per point in parallel: a root is linked under the smaller of two roots by a
/// compare-and-swap that succeeds only while it is still a root, so every component ends with its
/// least index as root, whatever the order of the unions. The components (a partition of the
/// points) and hence the flags depend only on the points: the same for any tag and thread count.
/// O(n + ball sizes).
template <typename ConcurrencyTag>
void small_component_flags(const Vec3_array& points, double link, std::size_t min_size,
                           std::vector<std::uint8_t>& small) {
  const std::size_t n = points.size();
  small.assign(n, 0);
  if (n == 0 || !(link > 0.0) || !std::isfinite(link) || min_size <= 1) return;
  const Uniform_grid grid(points.data(), n, link);
  std::vector<std::atomic<Index>> parent(n);
  for (std::size_t i = 0; i < n; ++i) parent[i].store(Index(i), std::memory_order_relaxed);
  auto find = [&](Index i) {
    // Every link points to a smaller index (unions and halving alike), so there is no cycle.
    for (;;) {
      Index p = parent[i].load(std::memory_order_acquire);
      if (p == i) return i;
      const Index gp = parent[p].load(std::memory_order_acquire);
      if (gp != p) parent[i].compare_exchange_weak(p, gp, std::memory_order_acq_rel);  // path halving
      i = gp;
    }
  };
  auto unite = [&](Index a, Index b) {
    for (;;) {
      a = find(a);
      b = find(b);
      if (a == b) return;
      if (a > b) std::swap(a, b);  // link the larger root b under a
      Index expected = b;
      if (parent[b].compare_exchange_strong(expected, a, std::memory_order_acq_rel)) return;
    }
  };
  for_each_index<ConcurrencyTag>(
      n,
      [&](std::size_t i) {
        grid.for_each_in_ball(points[i], link, [&](Index j, double) {
          if (j > Index(i)) unite(Index(i), j);
        });
      },
      256);
  std::vector<Index> root(n);
  std::vector<std::size_t> sizes(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    root[i] = find(Index(i));
    ++sizes[root[i]];
  }
  // Roots are least indices: the first maximum in index order is the largest component of
  // smallest least index.
  const std::size_t largest = std::size_t(std::max_element(sizes.begin(), sizes.end()) - sizes.begin());
  for (std::size_t i = 0; i < n; ++i) small[i] = root[i] != largest && sizes[root[i]] < min_size ? 1 : 0;
}

/// Clears `flag[k]` (a point of a small component) when `points[k]` lies within `tolerance` of the
/// tangent plane of its consolidation_elevation_neighbors nearest unflagged points: c and nbar their
/// centroid and mean normal, |(p - c) . nbar| <= tolerance |nbar| (an isolated sample of the
/// surface, e.g. in a hole). Points with `(*skip)[k]` set are left as they are. Deterministic: one
/// slot per point, the queries read only the unflagged points.
template <typename ConcurrencyTag>
void unflag_near_tangent_plane(const Vec3_array& points, const Vec3_array& normals,
                               const std::vector<std::uint8_t>* skip, double tolerance,
                               std::vector<std::uint8_t>& flag) {
  bool any = false;  // nothing to test: no tree to build (the common case of a clean scan)
  for (std::size_t k = 0; k < points.size() && !any; ++k) any = flag[k] && !(skip && (*skip)[k]);
  if (!any) return;
  std::vector<std::size_t> rest_index;
  Vec3_array rest;
  for (std::size_t k = 0; k < points.size(); ++k)
    if (!flag[k]) {
      rest_index.push_back(k);
      rest.push_back(points[k]);
    }
  if (rest.empty()) return;
  Kd_tree rest_tree;
  rest_tree.build<ConcurrencyTag>(rest.data(), rest.size());
  std::vector<std::uint8_t> keep(points.size(), 0);
  Per_thread<Knn_buffer> bufs;
  for_each_index<ConcurrencyTag>(points.size(), [&](std::size_t k) {
    if (!flag[k] || (skip && (*skip)[k])) return;
    Knn_buffer& b = bufs.local();
    rest_tree.knn(points[k], consolidation_elevation_neighbors, b);
    Vec3 c = Vec3::Zero(), nbar = Vec3::Zero();
    for (std::size_t j = 0; j < b.size(); ++j) {
      c += rest[b[j].index];
      nbar += normals[rest_index[b[j].index]];
    }
    c /= double(b.size());
    const double len = nbar.norm();
    if (len > 0.0 && std::abs((points[k] - c).dot(nbar)) <= tolerance * len) keep[k] = 1;
  });
  for (std::size_t k = 0; k < points.size(); ++k)
    if (keep[k]) flag[k] = 0;
}

/// Densification of the sparse regions (see consolidation_default_densify_sparse_regions). The
/// points of P with `may_be_centre` set whose consolidation_densification_centre_neighbors-th
/// nearest neighbour is at least consolidation_densification_centre_radius_over_spacing spacings
/// away are the centres of a refinement of P to `spacing` (refinement_engine.h; the other points
/// are neighbours only). A new point is kept when no point of P lies within
/// consolidation_densification_radius_over_spacing spacings and its nearest point of P is not
/// `blocked` (select_far_from_input), when the APSS of P (support `support`) is defined there (it
/// is projected onto it and takes its normal), and when, after the projection, none of its
/// consolidation_densification_support_neighbors nearest points of P is `blocked` and at most
/// consolidation_densification_max_extrapolated of them are `extrapolated`. Appends the kept
/// points to `out_points` / `out_normals` and, when `rim_centre` is given, one flag per kept point:
/// whether it may be a centre of the rim extension of the densified regions (see
/// consolidation_densified_rim_neighbors). False when the progress cancels. Deterministic: the
/// refinement is, and every test writes its own per-point slot.
template <typename ConcurrencyTag>
bool densify_sparse_regions(const Vec3_array& P, const Vec3_array& PN, const std::vector<std::uint8_t>& may_be_centre,
                            const std::vector<std::uint8_t>& blocked, const std::vector<std::uint8_t>& extrapolated,
                            double spacing, double support, Vec3_array& out_points, Vec3_array& out_normals,
                            Progress& progress, std::vector<std::uint8_t>* rim_centre = nullptr) {
  if (P.size() < 3 || !(spacing > 0.0) || !(support > 0.0)) return true;
  Kd_tree tree;
  tree.build<ConcurrencyTag>(P.data(), P.size());
  Refinement_state st;
  st.points = P;
  st.normals = PN;
  st.original_count = P.size();
  st.can_be_centre.assign(P.size(), 0);
  const double radius = consolidation_densification_centre_radius_over_spacing * spacing;
  {
    constexpr std::size_t kc = consolidation_densification_centre_neighbors;
    Per_thread<Knn_buffer> bufs;
    for_each_index<ConcurrencyTag>(P.size(), [&](std::size_t k) {
      if (!may_be_centre[k]) return;
      Knn_buffer& b = bufs.local();
      tree.knn(P[k], kc + 1, b);  // the point itself (or a duplicate of it) and its kc nearest
      if (b.size() == kc + 1 && b[kc].squared_distance >= radius * radius) st.can_be_centre[k] = 1;
    });
  }
  Refinement_settings rf;
  rf.target_spacing = spacing;
  rf.max_new_points = consolidation_max_growth * P.size();
  const Refinement_report rr = refine_points<ConcurrencyTag>(st, rf, progress);
  if (rr.cancelled) return false;
  const Vec3_array up(st.points.begin() + std::ptrdiff_t(st.original_count), st.points.end());
  std::vector<std::uint8_t> keep;
  select_far_from_input<ConcurrencyTag>(up, tree, blocked, consolidation_densification_radius_over_spacing * spacing,
                                        keep);
  Vec3_array selected;
  for (std::size_t k = 0; k < up.size(); ++k)
    if (keep[k]) selected.push_back(up[k]);
  if (selected.empty()) return true;
  Apss_surface surface;
  surface.build<ConcurrencyTag>(P, PN, support);
  Vec3_array projected, projected_normals;
  std::vector<std::uint8_t> defined;
  apss_project_all<ConcurrencyTag>(surface, selected, Apss_projection_settings{}, projected, projected_normals, defined,
                                   [](double) { return true; });
  std::vector<std::uint8_t> firm(selected.size(), 0);
  {
    Per_thread<Knn_buffer> bufs;
    for_each_index<ConcurrencyTag>(selected.size(), [&](std::size_t k) {
      if (!defined[k] || !projected[k].allFinite() || !(projected_normals[k].squaredNorm() > 0.0)) {
        defined[k] = 0;
        return;
      }
      Knn_buffer& b = bufs.local();
      tree.knn(projected[k], consolidation_densification_support_neighbors, b);
      std::size_t count = 0;
      bool near_blocked = false;  // the projection moved it: no blocked point among its nearest either
      for (std::size_t j = 0; j < b.size(); ++j) {
        count += extrapolated[b[j].index] ? 1 : 0;
        near_blocked = near_blocked || blocked[b[j].index];
      }
      if (count > consolidation_densification_max_extrapolated || near_blocked) {
        defined[k] = 0;
        return;
      }
      if (!rim_centre ||
          !((projected[k] - selected[k]).norm() <= consolidation_densified_rim_max_move_over_spacing * spacing))
        return;
      tree.knn(projected[k], consolidation_densified_rim_neighbors, b);
      count = 0;
      for (std::size_t j = 0; j < b.size(); ++j) count += extrapolated[b[j].index] ? 1 : 0;
      firm[k] = count <= consolidation_densified_rim_max_extrapolated ? 1 : 0;
    });
  }
  for (std::size_t k = 0; k < selected.size(); ++k)
    if (defined[k]) {
      out_points.push_back(projected[k]);
      out_normals.push_back(projected_normals[k]);
      if (rim_centre) rim_centre->push_back(firm[k]);
    }
  return progress.report(1.0);
}

/// Runs the loop; false when the progress cancels (then `d`'s outputs are to be discarded).
template <typename ConcurrencyTag>
bool consolidate_points(Consolidation_data& d, const Consolidation_settings& s, Consolidation_report& rep,
                        Progress& progress) {
  using Clock = std::chrono::steady_clock;
  const std::size_t N_all = d.points.size();
  rep.input_points = N_all;
  rep.iterations.clear();

  // P: the current point set; src[k] = input index of P's point k, or npos for added points.
  constexpr std::size_t npos = std::numeric_limits<std::size_t>::max();
  Vec3_array P = d.points, PN = d.normals;
  std::vector<std::uint8_t> PA = d.anchor.empty() ? std::vector<std::uint8_t>(N_all, 0) : d.anchor;
  // PX: the points next to which no up-sampled point is kept and that are never removed (anchors
  // and context points); owned: the indices of the points that are not context (particles come
  // from them, and |P0| in m_i and in the termination rule counts them).
  std::vector<std::uint8_t> PX = PA;
  std::vector<std::size_t> owned;
  owned.reserve(N_all);
  for (std::size_t i = 0; i < N_all; ++i) {
    const bool ctx = !d.context.empty() && d.context[i];
    if (ctx) PX[i] = 1;
    if (!ctx) owned.push_back(i);
  }
  const std::size_t N0 = owned.size();
  rep.context_points = N_all - N0;
  std::vector<std::size_t> src(N_all);
  for (std::size_t i = 0; i < N_all; ++i) src[i] = i;
  // The input points the sample-noise removal took (keep_chained_samples may give some back after
  // the loop), and those it gave back (thin parts' tips): never centres of the rim extension or the
  // densification, which would extrapolate beyond the tip (measured on the cow with a first
  // version that gave them back in the loop: far points 0.112% with them as centres, 0.082% without).
  Vec3_array noise_points, noise_normals;
  std::vector<std::size_t> noise_src;
  std::vector<std::uint8_t> restored_input(N_all, 0);
  auto restored = [&](std::size_t k) { return src[k] != npos && restored_input[src[k]] != 0; };

  Kd_tree tree;
  tree.build<ConcurrencyTag>(P.data(), P.size());
  const double spacing = s.spacing > 0.0 ? s.spacing : nearest_neighbor_stats<ConcurrencyTag>(P, tree).mean;
  const double selection_radius =
      s.selection_radius > 0.0 ? s.selection_radius : consolidation_default_selection_radius_over_spacing * spacing;
  rep.spacing = spacing;
  rep.selection_radius = selection_radius;

  const std::size_t min_component_size = static_cast<std::size_t>(std::ceil(s.min_component_fraction * double(N0)));

  Random rng(s.seed);
  const std::size_t m = static_cast<std::size_t>(double(N0) * (s.select_percentage / 100.0));
  Vec3_array X, XN;
  std::vector<std::uint8_t> XS;  // 1: static (an earlier iteration's particle, or an anchor)
  for (std::size_t k : random_subset(N0, m, rng)) {
    X.push_back(P[owned[k]]);
    XN.push_back(PN[owned[k]]);
  }
  XS.assign(X.size(), 0);

  std::size_t prev_new = N0;
  double last_l_avg_p = 0.0;  // L_avg of P at the last projection (reused by the rim extension)
  const bool any_anchor = std::any_of(PA.begin(), PA.end(), [](std::uint8_t a) { return a != 0; });
  bool tree_is_stale = false;  // `tree` lacks the points the last selection added
  for (std::size_t it = 0;; ++it) {
    const auto t_start = Clock::now();
    Consolidation_iteration ir;
    if (tree_is_stale) {
      tree.build<ConcurrencyTag>(P.data(), P.size());
      tree_is_stale = false;
    }
    // Overall progress: iteration i covers [1 - 2^-i, 1 - 2^-(i+1)] of the loop, or the rest at the cap.
    const double lo = 1.0 - std::ldexp(1.0, -int(it));
    const double hi = it + 1 >= s.max_iterations ? 1.0 : 1.0 - std::ldexp(1.0, -int(it + 1));
    auto stage = [&](double a, double b) { return Progress(progress, lo + (hi - lo) * a, lo + (hi - lo) * b); };

    // ---- WLOP / OAWLOP relaxation of the alive particles against P
    Kd_tree xtree;
    xtree.build<ConcurrencyTag>(X.data(), X.size());
    const double l_avg = mean_knn_spacing<ConcurrencyTag>(X, xtree, l_avg_neighbors);
    Wlop_settings ws;
    ws.radius = s.radius > 0.0 ? s.radius : l_avg;
    ws.iterations = s.wlop_iterations;
    ws.orientation_aware = s.orientation_aware;
    ir.h = ws.support();
    {
      Wlop_reference ref;
      ref.build<ConcurrencyTag>(P, &PN, ws);
      Progress sub = stage(0.0, 0.5);
      if (!wlop_relax<ConcurrencyTag>(ref, X, XN, XS, ws, true, sub)) return false;
    }
    const auto t_wlop = Clock::now();
    ir.time_wlop = seconds_between(t_start, t_wlop);

    // ---- iteration 0: mean-shift particle outliers; anchors
    if (it == 0 && s.remove_particle_outliers && X.size() > mean_shift_default_neighbors) {
      xtree.build<ConcurrencyTag>(X.data(), X.size());
      Mean_shift_settings ms;
      ms.factor = s.mean_shift_factor;
      Mean_shift_result res;
      Progress sub = stage(0.5, 0.55);
      if (!mean_shift_outliers<ConcurrencyTag>(X, xtree, nullptr, ms, res, sub)) return false;
      std::size_t w = 0;
      for (std::size_t i = 0; i < X.size(); ++i) {
        if (res.outlier[i]) continue;
        X[w] = X[i];
        XN[w] = XN[i];
        XS[w] = XS[i];
        ++w;
      }
      ir.removed_particles = X.size() - w;
      X.resize(w);
      XN.resize(w);
      XS.resize(w);
    }
    if (it == 0 && any_anchor) {
      Per_thread<Knn_buffer> bufs;
      for_each_index<ConcurrencyTag>(X.size(), [&](std::size_t i) {
        Knn_buffer& b = bufs.local();
        tree.knn(X[i], 1, b);
        if (!b.empty() && PA[b[0].index]) XS[i] = 1;
      });
    }
    const auto t_ms = Clock::now();
    ir.time_particle_outliers = seconds_between(t_wlop, t_ms);
    for (std::uint8_t f : XS) (f ? ir.static_particles : ir.alive_particles)++;
    if (X.size() < 3) break;  // nothing left to work with (guarded by the caller's checks)

    // ---- APSS repulsion of the alive particles (normals re-estimated, signs from P)
    {
      xtree.build<ConcurrencyTag>(X.data(), X.size());
      Apss_repulsion_settings rs;
      rs.h = ir.h;
      rs.l_avg = mean_knn_spacing<ConcurrencyTag>(X, xtree, l_avg_neighbors);
      rs.passes = s.repulsion_passes;
      if (rs.passes > 0 && rs.l_avg > 0.0) {
        Apss_orientation_reference oref;
        oref.normals = &PN;
        oref.tree = &tree;
        Progress sub = stage(0.55, 0.7);
        if (!apss_repulse_particles<ConcurrencyTag>(X, XN, XS, rs, oref, sub)) return false;
      }
    }
    const auto t_rep = Clock::now();
    ir.time_repulsion = seconds_between(t_ms, t_rep);

    // ---- up-sampling of the alive particles (statics as neighbours)
    Refinement_state st;
    st.points = X;
    st.normals = XN;
    st.can_be_centre.resize(X.size());
    for (std::size_t i = 0; i < X.size(); ++i) st.can_be_centre[i] = XS[i] ? 0 : 1;
    if (it == 0 && s.remove_particle_outliers)
      ir.unsupported_particles = exclude_unsupported_centres<ConcurrencyTag>(
          X, tree, consolidation_centre_support_radius_over_h * ir.h, st.can_be_centre);
    st.original_count = X.size();
    {
      Refinement_settings rf;
      rf.target_spacing = spacing;
      rf.max_new_points = consolidation_max_growth * std::max<std::size_t>(N0, 1);
      Progress sub = stage(0.7, 0.9);
      const Refinement_report rr = refine_points<ConcurrencyTag>(st, rf, sub);
      if (rr.cancelled) return false;
    }
    ir.upsampled_points = st.points.size() - st.original_count;
    const auto t_up = Clock::now();
    ir.time_upsampling = seconds_between(t_rep, t_up);

    // ---- iteration 0: sample-noise removal (input points far from the up-sampled set; anchors exempt)
    if (it == 0 && s.remove_sample_noise) {
      const double threshold =
          s.noise_threshold > 0.0 ? s.noise_threshold : consolidation_noise_threshold_over_h * ir.h;
      rep.noise_threshold = threshold;
      if (std::isfinite(threshold) && threshold > 0.0) {
        const Uniform_grid grid(st.points.data(), st.points.size(), threshold);
        std::vector<std::uint8_t> test(P.size());
        for (std::size_t k = 0; k < P.size(); ++k) test[k] = PX[k] ? 0 : 1;
        const std::vector<Index> order = spatial_order<ConcurrencyTag>(P);
        std::vector<std::uint8_t> far;
        Progress sub = stage(0.9, 0.95);
        if (!points_far_from<ConcurrencyTag>(P, grid, threshold, test.data(), order.data(), far, sub)) return false;
        // A far point that lies on a flat sheet of its nearest points of P is a surface sample the
        // up-sampled set does not reach (a thin part's tip), not noise: it stays (ours).
        keep_sheet_samples<ConcurrencyTag>(P, tree, spacing, far);
        std::size_t w = 0;
        for (std::size_t k = 0; k < P.size(); ++k) {
          if (far[k]) {
            noise_points.push_back(P[k]);
            noise_normals.push_back(PN[k]);
            noise_src.push_back(src[k]);
            continue;
          }
          P[w] = P[k];
          PN[w] = PN[k];
          PA[w] = PA[k];
          PX[w] = PX[k];
          src[w] = src[k];
          ++w;
        }
        ir.removed_input_points = P.size() - w;
        P.resize(w);
        PN.resize(w);
        PA.resize(w);
        PX.resize(w);
        src.resize(w);
        tree.build<ConcurrencyTag>(P.data(), P.size());
      }
    }
    const auto t_noise = Clock::now();
    ir.time_sample_noise = seconds_between(t_up, t_noise);

    // ---- selection of the up-sampled points where P lacks samples; P grows
    Vec3_array up(st.points.begin() + std::ptrdiff_t(st.original_count), st.points.end());
    std::vector<std::uint8_t> keep;
    // Iteration 0: the points of P in small components (the isolated outliers and clusters that the
    // sample-noise removal left) block the selection like anchors: no up-sampled point whose nearest
    // point of P is one is kept (ours; see consolidation_default_min_component_fraction).
    std::vector<std::uint8_t> blocked = PX;
    if (it == 0 && s.min_component_fraction > 0.0) {
      std::vector<std::uint8_t> small;
      small_component_flags<ConcurrencyTag>(P, consolidation_component_link_over_spacing * spacing, min_component_size,
                                            small);
      unflag_near_tangent_plane<ConcurrencyTag>(P, PN, &PX,
                                                consolidation_component_plane_tolerance_over_spacing * spacing, small);
      for (std::size_t k = 0; k < P.size(); ++k)
        if (small[k]) blocked[k] = 1;
    }
    select_far_from_input<ConcurrencyTag>(up, tree, blocked, selection_radius, keep);
    if (s.max_elevation_sine < 1.0) {
      Per_thread<Knn_buffer> bufs;
      for_each_index<ConcurrencyTag>(up.size(), [&](std::size_t k) {
        if (!keep[k]) return;
        Knn_buffer& b = bufs.local();
        tree.knn(up[k], consolidation_elevation_neighbors, b);
        if (b.empty()) return;
        Vec3 c = Vec3::Zero(), nbar = Vec3::Zero();
        for (std::size_t j = 0; j < b.size(); ++j) {
          c += P[b[j].index];
          nbar += PN[b[j].index];
        }
        c /= double(b.size());
        const double len = nbar.norm();
        if (!(len > 0.0)) return;
        const Vec3 d = up[k] - c;
        if (std::abs(d.dot(nbar)) > s.max_elevation_sine * len * d.norm()) keep[k] = 0;
      });
    }
    Vec3_array new_points, new_normals;
    for (std::size_t k = 0; k < up.size(); ++k) {
      if (!keep[k]) continue;
      new_points.push_back(up[k]);
      new_normals.push_back(st.normals[st.original_count + k]);
    }
    // ---- projection of the selected points onto the APSS of P. A point where that surface is
    // undefined (fewer than 3 points of P within the support) is not added: nothing of the scan
    // supports it, and kept at its PN position it was where the far points came from
    // (consolidation.md, "Unsupported points": on the elk 201 of 592 selected points at iteration
    // 0, far points 0.196% -> 0.046% of the output). The rim extension has its own, wider fallback.
    if (s.project_added_points && !new_points.empty()) {
      const double l_avg_p = order_independent_mean_knn_spacing<ConcurrencyTag>(P, l_avg_neighbors, &tree);
      last_l_avg_p = l_avg_p;
      if (l_avg_p > 0.0) {
        Apss_surface surface;
        surface.build<ConcurrencyTag>(P, PN, support_over_l_avg * l_avg_p);
        Vec3_array projected, projected_normals;
        std::vector<std::uint8_t> defined;
        apss_project_all<ConcurrencyTag>(surface, new_points, Apss_projection_settings{}, projected, projected_normals,
                                         defined, [](double) { return true; });
        std::size_t kept = 0;
        for (std::size_t k = 0; k < new_points.size(); ++k) {
          if (!defined[k] || !projected[k].allFinite() || !(projected_normals[k].squaredNorm() > 0.0)) continue;
          new_points[kept] = projected[k];
          new_normals[kept] = projected_normals[k];
          ++kept;
        }
        ir.unsupported_points = new_points.size() - kept;
        new_points.resize(kept);
        new_normals.resize(kept);
      }
    }
    const std::size_t first_new = P.size();
    for (std::size_t k = 0; k < new_points.size(); ++k) {
      P.push_back(new_points[k]);
      PN.push_back(new_normals[k]);
      PA.push_back(0);
      PX.push_back(0);
      src.push_back(npos);
    }
    const std::size_t added = P.size() - first_new;
    ir.selected_points = added;
    tree_is_stale = added > 0;  // rebuilt when the next iteration starts (no later stage reads it)
    const auto t_sel = Clock::now();
    ir.time_selection = seconds_between(t_noise, t_sel);
    ir.time_total = seconds_between(t_start, t_sel);
    rep.iterations.push_back(ir);
    if (!progress.report(hi)) return false;

    // ---- termination (ALGORITHMS.md 6.3)
    if (it + 1 >= s.max_iterations) {
      rep.termination = Consolidation_termination::MAXIMUM_ITERATIONS;
      break;
    }
    if (double(added) <= std::max(1.0, s.min_new_fraction * double(N0))) {
      rep.termination = Consolidation_termination::FEW_NEW_POINTS;
      break;
    }
    if (prev_new > 0 && (double(prev_new) - double(added)) / double(prev_new) < s.drop_ratio) {
      rep.termination = Consolidation_termination::SLOW_DECREASE;
      break;
    }
    prev_new = added;

    // ---- next particles: m_i = round(2 m |P^{i+1}| / |P0|) drawn from the new points, earlier ones static
    std::fill(XS.begin(), XS.end(), std::uint8_t(1));
    const double mi = std::round(2.0 * double(m) * double(added) / double(N0));
    const std::size_t count = std::min(added, std::max(consolidation_min_new_particles, std::size_t(mi)));
    for (std::size_t k : random_subset(added, count, rng)) {
      X.push_back(P[first_new + k]);
      XN.push_back(PN[first_new + k]);
      XS.push_back(0);
    }
  }

  // ---- after the loop: the sample-noise removal's points that a chain of points joins to P are
  // given back (thin parts' tips; keep_chained_samples). The loop ran without them, as before.
  if (!noise_points.empty()) {
    Vec3_array C(P.begin(), P.end());
    C.insert(C.end(), noise_points.begin(), noise_points.end());
    std::vector<std::uint8_t> far(C.size(), 0);
    std::fill(far.begin() + std::ptrdiff_t(P.size()), far.end(), std::uint8_t(1));
    Kd_tree joined_tree;
    joined_tree.build<ConcurrencyTag>(C.data(), C.size());
    keep_chained_samples<ConcurrencyTag>(C, joined_tree, spacing, far);
    const std::size_t n_before = P.size();
    for (std::size_t k = 0; k < noise_points.size(); ++k) {
      if (far[n_before + k]) continue;
      // appended after P's points; kept input points are handed back in the input's order anyway
      P.push_back(noise_points[k]);
      PN.push_back(noise_normals[k]);
      PX.push_back(0);
      src.push_back(noise_src[k]);
      restored_input[noise_src[k]] = 1;
      ++rep.restored_noise_points;
    }
  }

  // ---- after the loop: small connected components of P (outlier clusters, isolated outliers, the
  // points added around them); anchors and context points are never removed (they count in the
  // components' sizes)
  if (s.min_component_fraction > 0.0) {
    std::vector<std::uint8_t> small;
    small_component_flags<ConcurrencyTag>(P, consolidation_component_link_over_spacing * spacing, min_component_size,
                                          small);
    unflag_near_tangent_plane<ConcurrencyTag>(P, PN, &PX,
                                              consolidation_component_plane_tolerance_over_spacing * spacing, small);
    std::size_t w = 0;
    for (std::size_t k = 0; k < P.size(); ++k) {
      if (small[k] && !PX[k]) {
        if (src[k] != npos) ++rep.removed_component_points;
        continue;
      }
      P[w] = P[k];
      PN[w] = PN[k];
      PX[w] = PX[k];
      src[w] = src[k];
      ++w;
    }
    P.resize(w);
    PN.resize(w);
    PX.resize(w);
    src.resize(w);
  }

  // After the loop, added points join P without the loop's flags (PA, PX cover the points before).
  auto append_added = [&](const Vec3_array& points, const Vec3_array& normals) {
    for (std::size_t k = 0; k < points.size(); ++k) {
      P.push_back(points[k]);
      PN.push_back(normals[k]);
      src.push_back(npos);
    }
  };

  // The rim extension's settings, as the loop left them (L_avg of P as the last projection measured
  // it: P has changed by that selection and by the small components since, a mean over 20
  // neighbours that they barely move; measured afresh when no projection ran).
  const double rim_l_avg_p =
      s.rim_extension_steps > 0 && P.size() >= 3
          ? (last_l_avg_p > 0.0 ? last_l_avg_p : order_independent_mean_knn_spacing<ConcurrencyTag>(P, l_avg_neighbors))
          : 0.0;
  Rim_extension_settings rs;
  rs.step = selection_radius;
  rs.min_separation = spacing;
  rs.steps = s.rim_extension_steps;
  rs.pocket_radius = s.fill_pockets ? selection_radius : 0.0;
  rs.interpolation_reach = s.rim_interpolation_reach >= 0.0 ? s.rim_interpolation_reach
                           : rep.iterations.empty()         ? 0.0
                                                            : rep.iterations.back().h;

  // ---- after the loop: rim extension (the input's rim points, not anchors or context points,
  // each add one point across their gap, on the APSS of P; nothing next to a blocked point)
  const std::size_t first_rim = P.size();
  if (rim_l_avg_p > 0.0) {
    const auto t_rim = Clock::now();
    std::vector<std::uint8_t> centre(P.size());
    for (std::size_t k = 0; k < P.size(); ++k) centre[k] = src[k] != npos && !PX[k] && !restored(k) ? 1 : 0;
    rep.rim_interpolation_reach = rs.interpolation_reach;
    Vec3_array rim_points, rim_normals;
    if (!extend_rims<ConcurrencyTag>(
            P, PN, centre, PX, support_over_l_avg * rim_l_avg_p, rs, rim_points, rim_normals,
            [&] { return progress.report(1.0); }, &rep.rim_interpolated_points, &rep.rim_pocket_points))
      return false;
    append_added(rim_points, rim_normals);
    rep.rim_extension_points = rim_points.size();
    rep.time_rim_extension = seconds_between(t_rim, Clock::now());
  }

  // ---- last: densification of the sparse regions (P itself up-sampled where its points are
  // sparse at the scale of several spacings; centres are the points that are not context points,
  // nothing next to an anchor or context point, nothing mostly supported by the rim extension's
  // points), then the rim extension of the densified regions
  if (s.densify_sparse_regions && P.size() >= 3) {
    const auto t_dense = Clock::now();
    const double l_avg_p =
        last_l_avg_p > 0.0 ? last_l_avg_p : order_independent_mean_knn_spacing<ConcurrencyTag>(P, l_avg_neighbors);
    // PX covers the points of P before the rim extension (the points after it are neither anchors
    // nor context points).
    std::vector<std::uint8_t> centre(P.size(), 1), extrapolated(P.size(), 0), blocked = PX;
    blocked.resize(P.size(), 0);
    for (std::size_t k = 0; k < P.size(); ++k) {
      if (k < first_rim) {
        centre[k] = (d.context.empty() || src[k] == npos || !d.context[src[k]]) && !restored(k) ? 1 : 0;
      } else {
        extrapolated[k] = 1;
      }
    }
    Vec3_array dense_points, dense_normals;
    std::vector<std::uint8_t> firm;
    Progress sub(progress, 1.0, 1.0);
    if (!densify_sparse_regions<ConcurrencyTag>(P, PN, centre, blocked, extrapolated, spacing,
                                                support_over_l_avg * l_avg_p, dense_points, dense_normals, sub, &firm))
      return false;
    const std::size_t first_dense = P.size();
    append_added(dense_points, dense_normals);
    rep.densified_points = dense_points.size();

    // The rims the densification made visible: centres the input points and the firm densified
    // points, near a rim point or a firm densified point.
    if (rim_l_avg_p > 0.0 && !dense_points.empty()) {
      Kd_tree dense_tree;
      dense_tree.build<ConcurrencyTag>(P.data(), P.size());
      // Each rim point and firm densified point marks its nearest points (several threads may store
      // 1 into one flag: the same result in any order).
      std::vector<std::atomic<std::uint8_t>> near_new(P.size());
      for (auto& f : near_new) f.store(0, std::memory_order_relaxed);
      Per_thread<Knn_buffer> bufs;
      for_each_index<ConcurrencyTag>(P.size() - first_rim, [&](std::size_t i) {
        const std::size_t k = first_rim + i;
        if (k >= first_dense && !firm[k - first_dense]) return;
        Knn_buffer& b = bufs.local();
        dense_tree.knn(P[k], consolidation_densified_rim_neighbors, b);
        for (std::size_t j = 0; j < b.size(); ++j) near_new[b[j].index].store(1, std::memory_order_relaxed);
      });
      blocked.resize(P.size(), 0);
      std::vector<std::uint8_t> rim_centre(P.size(), 0);
      for (std::size_t k = 0; k < P.size(); ++k) {
        const bool eligible =
            k < first_rim ? src[k] != npos && !restored(k) : k >= first_dense && firm[k - first_dense];
        rim_centre[k] = eligible && !blocked[k] && near_new[k].load(std::memory_order_relaxed) ? 1 : 0;
      }
      Vec3_array rim_points, rim_normals;
      if (!extend_rims<ConcurrencyTag>(P, PN, rim_centre, blocked, support_over_l_avg * rim_l_avg_p, rs, rim_points,
                                       rim_normals, [&] { return progress.report(1.0); }))
        return false;
      append_added(rim_points, rim_normals);
      rep.densified_rim_points = rim_points.size();
    }
    rep.time_densification = seconds_between(t_dense, Clock::now());
  }

  // ---- last: closure of the remaining holes (the zero set of a watertight implicit of P, where it
  // is a disk in front of the points around it; nothing near an anchor or a context point)
  // Its reach is the last iteration's WLOP support h (the interpolation's default reach too), and
  // at least consolidation_closure_min_reach_over_diagonal of P's bounding-box diagonal.
  double closure_reach = rep.iterations.empty() ? 0.0 : rep.iterations.back().h;
  if (s.hole_closure_reach > 0.0) {
    closure_reach = s.hole_closure_reach;  // fixed from outside (a tiled run)
  } else if (closure_reach > 0.0) {
    closure_reach = std::max(closure_reach, consolidation_closure_min_reach_over_diagonal * bounding_box(P).diagonal());
  }
  if (s.close_holes && closure_reach > 0.0 && P.size() >= hole_closure_min_points) {
    const auto t_close = Clock::now();
    std::vector<std::uint8_t> blocked = PX;
    blocked.resize(P.size(), 0);
    Hole_closure_settings hs;
    hs.spacing = spacing;
    hs.reach = closure_reach;
    hs.max_implicit_points = s.hole_closure_max_implicit_points;
    Hole_closure_stats stats;
    Vec3_array closing_points, closing_normals;
    if (!close_holes<ConcurrencyTag>(P, PN, blocked, hs, closing_points, closing_normals, stats,
                                     [&] { return progress.report(1.0); }))
      return false;
    append_added(closing_points, closing_normals);
    rep.closed_hole_points = closing_points.size();
    rep.closed_holes = stats.closed_components;
    rep.hole_closure_reach = closure_reach;
    rep.time_hole_closure = seconds_between(t_close, Clock::now());
  }

  // ---- hand back
  d.removed.assign(N_all, 1);
  d.added_points.clear();
  d.added_normals.clear();
  for (std::size_t k = 0; k < P.size(); ++k) {
    if (src[k] != npos) {
      d.removed[src[k]] = 0;
    } else {
      d.added_points.push_back(P[k]);
      d.added_normals.push_back(PN[k]);
    }
  }
  rep.removed_input_points = rep.removed_component_points;
  for (const auto& ir : rep.iterations) rep.removed_input_points += ir.removed_input_points;
  rep.removed_input_points -= rep.restored_noise_points;
  rep.added_points = d.added_points.size();
  return true;
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_CONSOLIDATION_ENGINE_H
