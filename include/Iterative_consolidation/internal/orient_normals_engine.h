// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The two orientation policies of ICon::orient_normals() on local arrays (ALGORITHMS.md section 7):
// Hoppe's MST with the sign post-pass, and the priority-driven propagation of [HLZ*09] with
// thin-feature detection. Nothing here validates (the public function does).

#ifndef ICON_INTERNAL_ORIENT_NORMALS_ENGINE_H
#define ICON_INTERNAL_ORIENT_NORMALS_ENGINE_H

#include <Iterative_consolidation/Orientation_policy.h>
#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/normal_estimation.h>
#include <Iterative_consolidation/internal/orientation_graph.h>
#include <Iterative_consolidation/internal/orientation_outward.h>
#include <Iterative_consolidation/internal/orientation_signs.h>
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/types.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <numeric>
#include <vector>

namespace ICon {
namespace internal {

/// The PCA normals (and surface variations, when `surface_variation` is given) of the
/// neighbourhoods of a kNN graph: point i and its g.k nearest other points, i first, the
/// neighbourhood pca_normals() builds with k = g.k from its own queries, so the orientation reuses
/// the graph's one kNN pass instead of two more (measured in benchmarks.md, "Normals").
template <class ConcurrencyTag>
void pca_normals_on_graph(const Vec3_array& points, const Knn_graph& g, Vec3_array& normals,
                          std::vector<double>* surface_variation = nullptr) {
  normals.resize(g.n);
  if (surface_variation) surface_variation->resize(g.n);
  for_each_index<ConcurrencyTag>(
      g.n,
      [&](std::size_t i) {
        const Index* row = g.knn.data() + i * g.k;
        const Plane_normal pn = pca_plane(
            points, points[i], g.k + 1, [&](std::size_t q) { return q == 0 ? Index(i) : row[q - 1]; },
            [](std::size_t) { return true; });
        normals[i] = pn.normal;
        if (surface_variation) (*surface_variation)[i] = pn.surface_variation;
      },
      normal_block_size);
}

/// One OAPCA pass (orientation_aware_pca_normals()) on the neighbourhoods of a kNN graph.
template <class ConcurrencyTag>
void orientation_aware_pca_normals_on_graph(const Vec3_array& points, const Knn_graph& g, Vec3_array& normals) {
  const Vec3_array old = normals;
  for_each_index<ConcurrencyTag>(
      g.n,
      [&](std::size_t i) {
        const Index* row = g.knn.data() + i * g.k;
        normals[i] = orientation_aware_normal(points, old, i, g.k + 1,
                                              [&](std::size_t q) { return q == 0 ? Index(i) : row[q - 1]; });
      },
      normal_block_size);
}

/// MST policy: edge cost 1 - |n_a . n_b| + sheet_penalty * s_ab (s_ab: edge_steepness), so that the
/// tree goes around a thin part rather than across it. Measured (normals.md, "Post-pass"): with 1,
/// no test shape is behind CGAL's mst_orient_normals; with 0.5 or 2 the cow is (by 5 / 2 points).
constexpr double sheet_penalty = 1.0;

/// Thin-feature detection (PRIORITY_PROPAGATION, detect_thin_features): both height clusters hold
/// at least `thin_min_points` points and their means are more than `thin_min_gap` times the
/// neighbourhood radius apart.
constexpr double thin_min_gap = 0.05;
/// Default number of rounds of PRIORITY_PROPAGATION (option number_of_iterations).
constexpr std::size_t priority_default_rounds = 1;
constexpr std::size_t thin_min_points = 3;

/// Hoppe MST orientation on local arrays; `normals` are unit, any signs. Returns the report.
///  1. minimum spanning forest under the cost 1 - |n_a . n_b| + sheet_penalty * s_ab (edge_steepness),
///     signs propagated along it (child flipped when n_parent . n_child < 0);
///  2. post-pass with the couplings c_ab = (n_a . n_b)(1 - s_ab)^2: sign relaxation (relax_signs,
///     at most relaxation_rounds Jacobi rounds), subtree flips (flip_subtrees), and when a subtree
///     flipped, relaxation again;
///  3. each component turned outward.
template <class ConcurrencyTag>
Orientation_report orient_normals_mst(const Vec3_array& points, const Kd_tree& tree, std::size_t k, Vec3_array& normals,
                                      Knn_graph* graph_out = nullptr) {
  Knn_graph local;
  Knn_graph& g = graph_out ? *graph_out : local;
  build_knn_graph<ConcurrencyTag>(points, tree, k, g);
  const std::size_t m = g.edge_a.size();
  std::vector<std::uint32_t> key(m);
  for_each_index<ConcurrencyTag>(m, [&](std::size_t e) {
    const Index a = g.edge_a[e], b = g.edge_b[e];
    key[e] = weight_key(1.0 - std::abs(normals[a].dot(normals[b])) +
                        sheet_penalty * edge_steepness(points[a], points[b], normals[a], normals[b]));
  });
  std::vector<Index> tree_edges, component;
  spanning_forest(g, key, tree_edges, component);
  propagate_on_forest(g, tree_edges, component, normals,
                      [&](Index, Index u, Index v) { return normals[u].dot(normals[v]) < 0.0; });
  // Post-pass: sign relaxation, subtree flips, relaxation again when a subtree flipped.
  {
    Signed_graph sg;
    build_signed_graph_from_knn<ConcurrencyTag>(
        g, [&](Index a, Index b) { return relaxation_coupling(points[a], points[b], normals[a], normals[b]); }, sg);
    std::vector<signed char> sign(g.n, 1);
    relax_signs<ConcurrencyTag>(sg, sign, relaxation_rounds);
    if (flip_subtrees(g, sg, tree_edges, component, sign, subtree_flip_passes, std::max<std::size_t>(g.k, 1)) > 0)
      relax_signs<ConcurrencyTag>(sg, sign, relaxation_rounds);
    for (std::size_t i = 0; i < g.n; ++i)
      if (sign[i] < 0) normals[i] = -normals[i];
  }
  Orientation_report rep;
  rep.number_of_ambiguous_components = orient_components_outward(points, g, component, normals);
  for (std::size_t i = 0; i < g.n; ++i) rep.number_of_components += (component[i] == Index(i));
  return rep;
}

/// Thin-feature detection of point i (PRIORITY_PROPAGATION): the heights t_j = n_i . (p_j - p_i) of
/// its k neighbours and itself (t = 0) are split in two clusters by the best 1-D two-means cut. The
/// neighbourhood straddles two facing sheets ("slab") when the within-cluster variance is at most
/// `thin_bimodality` of the total (a Gaussian height profile, i.e. noise, leaves 36%), both clusters
/// hold at least `thin_min_points` points, and their means are more than `thin_min_gap` times the
/// neighbourhood radius apart.
constexpr double thin_bimodality = 0.12;

struct Thin_cut {
  bool slab = false;
  bool self_above = false;  // is p_i in the upper cluster
  // Does p_i lie on its sheet: is it closer to the mean height of its own cluster than to the cut?
  // False for a point *between* the sheets (the rim of a closed plate), whose cluster is a coin
  // toss: chains of such points would otherwise join the two sheets by safe edges.
  bool on_sheet = false;
  double cut = 0.0;  // heights > cut are in the upper cluster
  // Is a neighbour at height t (along n_i) on the other sheet?
  bool other(double t) const { return slab && ((t > cut) != self_above); }
};

template <class ConcurrencyTag>
void detect_thin_features(const Vec3_array& points, const Knn_graph& g, const Vec3_array& normals,
                          std::vector<Thin_cut>& cuts) {
  const std::size_t n = g.n, k = g.k;
  cuts.assign(n, Thin_cut());
  for_each_block<ConcurrencyTag>(n, normal_block_size, [&](std::size_t b, std::size_t e) {
    std::vector<double> h, prefix;
    h.reserve(k + 1);
    prefix.reserve(k + 2);
    for (std::size_t i = b; i < e; ++i) {
      h.clear();
      h.push_back(0.0);
      for (std::size_t r = 0; r < k; ++r) h.push_back(normals[i].dot(points[g.knn[i * k + r]] - points[i]));
      std::sort(h.begin(), h.end());
      const std::size_t m = h.size();
      double mean = 0.0;
      for (double t : h) mean += t;
      mean /= double(m);
      double total = 0.0;
      for (double t : h) total += (t - mean) * (t - mean);
      if (!(total > 0.0)) continue;
      prefix.assign(1, 0.0);
      for (double t : h) prefix.push_back(prefix.back() + (t - mean));
      // Two-means on sorted values: maximise the between-cluster sum of squares over the cut.
      double best = -1.0;
      std::size_t at = 0;
      for (std::size_t c = thin_min_points; c + thin_min_points <= m; ++c) {
        const double s = prefix[c];  // sum of (t - mean) over the lower c values
        const double between = s * s / double(c) + s * s / double(m - c);
        if (between > best) {
          best = between;
          at = c;
        }
      }
      if (best < 0.0) continue;
      const double within = total - best;
      const double lo_mean = mean + prefix[at] / double(at);
      const double hi_mean = mean - prefix[at] / double(m - at);
      const double radius = std::sqrt(g.knn_d2[i * k + k - 1]);
      if (within <= thin_bimodality * total && hi_mean - lo_mean > thin_min_gap * radius) {
        cuts[i].slab = true;
        cuts[i].cut = 0.5 * (h[at - 1] + h[at]);
        cuts[i].self_above = 0.0 > cuts[i].cut;
        cuts[i].on_sheet = std::abs(cuts[i].self_above ? hi_mean : lo_mean) < std::abs(cuts[i].cut);
      }
    }
  });
}

/// Step 6 (patch flips): a subtree is flipped only when its cut's dipole couplings sum below -0.25
/// times their absolute sum and it holds at least 0.5% of the points; at most 32 flips. Measured on
/// simulated scans of CGAL meshes at grids 120-500 and on noisy analytic shapes (normals.md, "Patch
/// flips"): with a margin of 0.1, correct patches of 100-850 points were flipped on a torus with
/// 0.5% noise (at -0.10 to -0.22); with a minimum of k points, 100-350-point subtrees on scans.
constexpr double dipole_flip_margin = 0.25;
constexpr double dipole_flip_min_fraction = 0.005;
constexpr std::size_t dipole_flip_passes = 32;
/// A point counts towards a patch's size when its nearest neighbour is at most this many times the
/// median nearest-neighbour distance away.
constexpr double dipole_flip_dense_ratio = 2.0;
/// Step 6 is skipped when the median surface variation of the neighbourhoods exceeds this (1/3 is
/// isotropic): there the depth noise tilts every short edge out of the tangent plane, and the
/// dipole couplings of same-sheet neighbours turn negative on average (simulated scans with 0.25%
/// depth noise: medians 0.02-0.11 up to 130 000 points, where the pass helped; 0.13 at 190 000 on
/// the cow, where it flipped a correct patch).
constexpr double dipole_flip_max_median_variation = 0.12;

/// The median of a copy of `values` (not empty).
inline double median_of(std::vector<double> values) {
  std::nth_element(values.begin(), values.begin() + std::ptrdiff_t(values.size() / 2), values.end());
  return values[values.size() / 2];
}

/// PRIORITY_PROPAGATION on local arrays (see Orientation_policy). `normals` unit, any signs; on
/// return they are re-estimated by OAPCA and oriented. Per round:
///  1. thin features are detected (detect_thin_features); an edge is *thin* when one end lies on
///     the other sheet of the other end's slab, *safe* when it is not thin and either no slab is
///     near (neither end nor any of their neighbours is a slab) or both ends are slabs that lie on
///     their sheet (Thin_cut::on_sheet: not between the sheets, as the rim of a closed plate is) and
///     see each other on their own sheet (one end's word is not enough: a tilted normal misplaces a
///     few points of the other sheet);
///  2. regions: the spanning forest of the safe edges under the priority cost
///     1 - |n_i . n_j| + sigma_i + sigma_j (sigma: surface variation; confident, flat, agreeing
///     neighbours first), signs propagated inside each region (fronts stop at thin features);
///  3. regions are oriented relative to each other by a vote over all the edges between them
///     (thin edges vote "back to back": each normal points away from the other point; the other
///     edges vote Hoppe's n_i . n_j > 0), along the maximum spanning forest of the vote magnitudes:
///     one wrong edge cannot flip a sheet;
///  4. each connected component is turned outward; one OAPCA pass re-estimates the normals;
///  5. sign relaxation (relax_signs) of the OAPCA normals over the edges that are not thin, with the
///     MST policy's couplings, and each component outward again;
///  6. after the rounds, patch flips: on the minimum spanning forest of all edges under the step-2
///     cost plus the edge steepness, the subtrees of at least dipole_flip_min_fraction of the points
///     whose cut the dipole couplings (dipole_coupling) contradict by a margin are negated
///     (flip_subtrees), and each component outward again. Steps 2-5 leave whole patches flipped
///     where a front crossed a thin part that the slab test does not see (normals.md, "Patch flips").
/// This overload works on a kNN graph of the points (build_knn_graph) and the surface variations
/// of its neighbourhoods (pca_normals_on_graph): no neighbour search of its own.
template <class ConcurrencyTag>
Orientation_report orient_normals_priority(const Vec3_array& points, const Knn_graph& g,
                                           const std::vector<double>& variation, std::size_t rounds,
                                           Vec3_array& normals, Progress* progress = nullptr,
                                           bool* completed = nullptr) {
  const std::size_t n = g.n, m = g.edge_a.size();
  Orientation_report rep;
  std::vector<Thin_cut> cuts;
  std::vector<unsigned char> thin(m), safe(m), near(n);
  std::vector<std::uint32_t> key(m);
  std::vector<Index> tree_edges, region, component;
  for (std::size_t round = 0; round < rounds; ++round) {
    detect_thin_features<ConcurrencyTag>(points, g, normals, cuts);
    for_each_index<ConcurrencyTag>(n, [&](std::size_t i) {
      bool s = cuts[i].slab;
      for (std::size_t r = 0; r < g.k && !s; ++r) s = cuts[g.knn[i * g.k + r]].slab;
      near[i] = s;
    });
    for_each_index<ConcurrencyTag>(m, [&](std::size_t e) {
      const Index a = g.edge_a[e], b = g.edge_b[e];
      const Vec3 d = points[b] - points[a];
      const bool other_ab = cuts[a].other(normals[a].dot(d)), other_ba = cuts[b].other(-normals[b].dot(d));
      thin[e] = other_ab || other_ba;
      safe[e] = !thin[e] &&
                ((!near[a] && !near[b]) || (cuts[a].slab && cuts[b].slab && cuts[a].on_sheet && cuts[b].on_sheet));
      const double cost = (1.0 - std::abs(normals[a].dot(normals[b]))) + variation[a] + variation[b];
      key[e] = safe[e] ? weight_key(cost) : std::numeric_limits<std::uint32_t>::max();
    });
    // 2. Regions: spanning forest of the safe edges only.
    spanning_forest(g, key, tree_edges, region, &safe);
    propagate_on_forest(g, tree_edges, region, normals,
                        [&](Index, Index u, Index v) { return normals[u].dot(normals[v]) < 0.0; });
    // 3. Votes between regions over the unsafe edges.
    struct Vote {
      Index ra, rb;
      double v;
    };
    std::vector<Vote> votes;
    for (std::size_t e = 0; e < m; ++e) {
      if (safe[e]) continue;
      const Index a = g.edge_a[e], b = g.edge_b[e];
      Index ra = region[a], rb = region[b];
      if (ra == rb) continue;
      const double w = std::abs(normals[a].dot(normals[b])) + 1e-3;
      bool wants_flip;
      if (thin[e]) {
        const Vec3 d = points[b] - points[a];
        wants_flip = (normals[a].dot(d) < 0.0) == (normals[b].dot(d) < 0.0);
      } else {
        wants_flip = normals[a].dot(normals[b]) < 0.0;
      }
      if (ra > rb) std::swap(ra, rb);
      votes.push_back(Vote{ra, rb, wants_flip ? -w : w});
    }
    std::sort(votes.begin(), votes.end(),
              [](const Vote& x, const Vote& y) { return x.ra < y.ra || (x.ra == y.ra && x.rb < y.rb); });
    Knn_graph region_graph;
    region_graph.n = n;
    std::vector<double> region_vote;
    for (std::size_t t = 0; t < votes.size();) {
      std::size_t u = t;
      double sum = 0.0;
      while (u < votes.size() && votes[u].ra == votes[t].ra && votes[u].rb == votes[t].rb) sum += votes[u++].v;
      region_graph.edge_a.push_back(votes[t].ra);
      region_graph.edge_b.push_back(votes[t].rb);
      region_vote.push_back(sum);
      t = u;
    }
    {
      std::vector<std::uint32_t> rkey(region_vote.size());
      for (std::size_t e = 0; e < region_vote.size(); ++e) rkey[e] = weight_key(1.0 / (1.0 + std::abs(region_vote[e])));
      std::vector<Index> rtree, rcomp;
      spanning_forest(region_graph, rkey, rtree, rcomp);
      // Region flips, propagated over the region forest. Its nodes are point ids: only the region
      // representatives carry edges, the other points are isolated roots.
      Vec3_array sign(n, Vec3(1.0, 0.0, 0.0));
      propagate_on_forest(region_graph, rtree, rcomp, sign, [&](Index id, Index u, Index v) {
        const double want = region_vote[id] < 0.0 ? -sign[u].x() : sign[u].x();
        return want * sign[v].x() < 0.0;
      });
      for (std::size_t i = 0; i < n; ++i)
        if (sign[region[i]].x() < 0.0) normals[i] = -normals[i];
    }
    // 4. Components of the whole graph, outward; then OAPCA.
    connected_components(g, component);
    rep.number_of_ambiguous_components = orient_components_outward(points, g, component, normals);
    orientation_aware_pca_normals_on_graph<ConcurrencyTag>(points, g, normals);
    // Post-pass on the OAPCA normals: sign relaxation over the edges that are not thin (a thin edge
    // joins facing sheets, whose relative sign Hoppe's rule gets wrong), then outward again.
    {
      std::vector<float> coupling(m);
      for_each_index<ConcurrencyTag>(m, [&](std::size_t e) {
        const Index a = g.edge_a[e], b = g.edge_b[e];
        coupling[e] = thin[e] ? 0.0f : relaxation_coupling(points[a], points[b], normals[a], normals[b]);
      });
      Signed_graph sg;
      build_signed_graph(g, coupling, sg);
      std::vector<signed char> sign(n, 1);
      relax_signs<ConcurrencyTag>(sg, sign, relaxation_rounds);
      for (std::size_t i = 0; i < n; ++i)
        if (sign[i] < 0) normals[i] = -normals[i];
      rep.number_of_ambiguous_components = orient_components_outward(points, g, component, normals);
    }
    if (progress && !progress->report(double(round + 1) / double(rounds + 1))) {
      if (completed) *completed = false;
      return rep;
    }
  }
  // 6. Patch flips by the dipole couplings, on a forest that avoids steep edges: a front that crossed
  // a thin part entered the wrong sheet through one, so the flipped patch hangs below it. Skipped
  // where the depth noise dominates the neighbourhoods (dipole_flip_max_median_variation).
  if (n > 0 && g.k > 0 && median_of(variation) <= dipole_flip_max_median_variation) {
    // The key's top 16 bits (a monotone truncation of the float): a two-pass radix sort.
    for_each_index<ConcurrencyTag>(m, [&](std::size_t e) {
      const Index a = g.edge_a[e], b = g.edge_b[e];
      key[e] = weight_key((1.0 - std::abs(normals[a].dot(normals[b]))) + variation[a] + variation[b] +
                          edge_steepness(points[a], points[b], normals[a], normals[b])) &
               0xFFFF0000u;
    });
    std::vector<Index> flip_tree, flip_component;
    spanning_forest(g, key, flip_tree, flip_component);
    Signed_graph sg;
    build_signed_graph_from_knn<ConcurrencyTag>(
        g,
        [&](Index a, Index b) {
          const double rho = std::sqrt(std::sqrt(g.knn_d2[a * g.k] * g.knn_d2[b * g.k]));
          // Confidence of each end's PCA plane: 1 when flat, 0 at isotropic scatter (variation 1/3).
          const double trust = std::max(0.0, 1.0 - 3.0 * variation[a]) * std::max(0.0, 1.0 - 3.0 * variation[b]);
          return float(trust) * dipole_coupling(points[a], points[b], normals[a], normals[b], rho);
        },
        sg);
    // Only surface points count towards a patch's size: an isolated outlier's normal is arbitrary,
    // and a subtree of outliers is no patch (its nearest neighbour is over twice the median's distance).
    std::vector<double> nearest_d2(n);
    for (std::size_t i = 0; i < n; ++i) nearest_d2[i] = g.knn_d2[i * g.k];
    const double limit = dipole_flip_dense_ratio * dipole_flip_dense_ratio * median_of(nearest_d2);
    std::vector<unsigned char> dense(n);
    for (std::size_t i = 0; i < n; ++i) dense[i] = g.knn_d2[i * g.k] <= limit;
    std::vector<signed char> sign(n, 1);
    const std::size_t min_size = std::max<std::size_t>(g.k, std::size_t(dipole_flip_min_fraction * double(n)));
    rep.number_of_flipped_patches =
        flip_subtrees(g, sg, flip_tree, flip_component, sign, dipole_flip_passes, min_size, dipole_flip_margin, &dense);
    if (rep.number_of_flipped_patches > 0) {
      for (std::size_t i = 0; i < n; ++i)
        if (sign[i] < 0) normals[i] = -normals[i];
      rep.number_of_ambiguous_components = orient_components_outward(points, g, component, normals);
    }
  }
  rep.number_of_components = 0;
  for (std::size_t i = 0; i < g.n; ++i) rep.number_of_components += (component[i] == Index(i));
  rep.number_of_thin_feature_edges = std::size_t(std::count(thin.begin(), thin.end(), 1));
  return rep;
}

/// The subset of a thinned orientation: every f-th point in spatial order (f = max(step, 1)), with
/// its normals and a kd-tree on it.
struct Thinned_subset {
  std::vector<Index> order;   ///< spatial order of all points
  std::vector<Index> subset;  ///< the subset's points, indices into the full set
  Vec3_array points, normals;
  Kd_tree tree;
};

/// Every f-th entry of `order` (f = max(step, 1)): the thinned subset's points.
inline std::vector<Index> thinned_subset_indices(const std::vector<Index>& order, double step) {
  std::vector<Index> subset;
  for (double x = 0.0; std::size_t(x) < order.size(); x += std::max(step, 1.0)) subset.push_back(order[std::size_t(x)]);
  return subset;
}

template <class ConcurrencyTag>
void build_thinned_subset(const Vec3_array& points, const Vec3_array& normals, double step, Thinned_subset& t) {
  t.order = spatial_order<ConcurrencyTag>(points);
  t.subset = thinned_subset_indices(t.order, step);
  t.points.resize(t.subset.size());
  t.normals.resize(t.subset.size());
  for (std::size_t j = 0; j < t.subset.size(); ++j) {
    t.points[j] = points[t.subset[j]];
    t.normals[j] = normals[t.subset[j]];
  }
  t.tree.build<ConcurrencyTag>(t.points.data(), t.points.size());
}

/// Each point takes the sign of its nearest subset point's (oriented) normal; directions unchanged.
template <class ConcurrencyTag>
void take_nearest_subset_signs(const Vec3_array& points, const Thinned_subset& t, Vec3_array& normals) {
  for_each_block<ConcurrencyTag>(points.size(), normal_block_size, [&](std::size_t b, std::size_t e) {
    Knn_buffer buf;
    Knn_chain chain;
    for (std::size_t j = b; j < e; ++j) {
      const std::size_t i = t.order[j];
      chain.knn(t.tree, points[i], 1, buf);
      if (normals[i].dot(t.normals[buf[0].index]) < 0.0) normals[i] = -normals[i];
    }
  });
}

/// Thinning factor of a subset whose k_graph-NN graph spans about sqrt(k_wide / k_graph) times the
/// full set's k_graph-NN graph (see pca_normals_priority_thinned()).
inline double thinning_step(std::size_t k_wide, std::size_t k_graph) {
  return std::sqrt(double(k_wide) / double(std::max<std::size_t>(k_graph, 1)));
}

/// PRIORITY_PROPAGATION of the subset over its own k_graph-NN graph; `variation`: the surface
/// variation of every point of the full set (read at the subset's points only).
template <class ConcurrencyTag>
Orientation_report orient_subset_by_priority(Thinned_subset& t, const std::vector<double>& variation,
                                             std::size_t k_graph, std::size_t rounds, Progress* progress,
                                             bool* completed) {
  std::vector<double> sub_variation(t.subset.size());
  for (std::size_t j = 0; j < t.subset.size(); ++j) sub_variation[j] = variation[t.subset[j]];
  Knn_graph g;
  build_knn_graph<ConcurrencyTag>(t.points, t.tree, k_graph, g);
  return orient_normals_priority<ConcurrencyTag>(t.points, g, sub_variation, rounds, t.normals, progress, completed);
}

/// pca_normals() over `k_wide` neighbours (choose_normal_neighbors(): the depth noise is comparable
/// to the spacing), oriented by PRIORITY_PROPAGATION on a subset thinned so that its `k_graph`-NN
/// graph spans about sqrt(k_wide / k_graph) times the full set's: the orientation's edges must be
/// long enough for the noise not to tilt them out of the tangent plane (on the full set's
/// k_graph-NN graph the couplings were noise and the cow scan of choose_normal_neighbors() stayed
/// 57% outward), and its graph small. The subset is every f-th point in spatial order,
/// f = sqrt(k_wide / k_graph); it is oriented as orient_normals_priority() does (its normals
/// re-estimated over its own graph), then each point takes the sign of its nearest subset point's
/// oriented normal; the directions stay the PCA's. Thinning by k_wide / k_graph (the same reach as
/// the full set's k_wide-NN graph) lost the elk's thin parts (95.6% outward against 99.9%:
/// normals.md, "Neighbourhood size").
///
/// One kNN pass serves the three: the PCA's k_wide + 1 nearest points of a point hold, in
/// (distance, index) order, its nearest subset point and, for a subset point, its k_graph nearest
/// other subset points, exactly when they lie strictly inside the query's last distance (every
/// subset point nearer than that is in the list; ties are then ordered by subset index, as a
/// query on the subset's own tree orders them). Where the list cannot tell (too few subset points
/// in it), the subset's tree answers. The result is that of the three passes, bit for bit (the
/// test "the driver's one-pass PCA ..."). The subset's points are visited first; the subset's
/// orientation, mostly sequential, then runs beside the other points' PCA. Measured on the 200k
/// bench scan, 2 threads (benchmarks.md, session 21): the normal stage 0.86 -> 0.76 s.
/// `variation` receives every point's surface variation. Deterministic for any thread count; with
/// a `progress`, the orientation runs before the other points' PCA, on the calling thread.
template <class ConcurrencyTag>
Orientation_report pca_normals_priority_thinned(const Vec3_array& points, const Kd_tree& tree, std::size_t k_wide,
                                                std::size_t k_graph, std::size_t rounds, Vec3_array& normals,
                                                std::vector<double>& variation, Progress* progress = nullptr,
                                                bool* completed = nullptr) {
  constexpr Index none = std::numeric_limits<Index>::max();
  const std::size_t n = points.size();
  normals.resize(n);
  variation.resize(n);
  Thinned_subset t;
  t.order = spatial_order<ConcurrencyTag>(points);
  t.subset = thinned_subset_indices(t.order, thinning_step(k_wide, k_graph));
  const std::size_t s = t.subset.size();
  std::vector<Index> member(n, none);  // subset index of each point, or none
  t.points.resize(s);
  for (std::size_t j = 0; j < s; ++j) {
    member[t.subset[j]] = Index(j);
    t.points[j] = points[t.subset[j]];
  }
  Knn_graph g;
  g.n = s;
  g.k = s > 0 ? std::min(k_graph, s - 1) : 0;
  g.knn.resize(s * g.k);
  g.knn_d2.resize(s * g.k);
  std::vector<Index> nearest(n, none);  // each point's nearest subset point (none: ask the tree)
  std::vector<unsigned char> row_done(s, 0);
  const std::size_t query = std::min(k_wide + 1, n);
  // Row `self` of the graph: the first g.k subset points of [first, last) other than self itself.
  auto write_row = [&](Index self, auto first, auto last) {
    std::size_t r = 0;
    for (; first != last && r < g.k; ++first) {
      if (first->index == self) continue;
      g.knn[self * g.k + r] = first->index;
      g.knn_d2[self * g.k + r] = first->squared_distance;
      ++r;
    }
    return r;
  };
  // The PCA, nearest subset point and (subset points) graph row of the points which[0..count).
  auto visit = [&](const Index* which, std::size_t count) {
    for_each_block<ConcurrencyTag>(count, normal_block_size, [&](std::size_t b, std::size_t e) {
      Knn_buffer buf;
      buf.reserve(query);
      Knn_chain chain;
      std::vector<Neighbor> row;  // subset points of the list, as (subset index, distance)
      row.reserve(query);
      for (std::size_t j = b; j < e; ++j) {
        const std::size_t i = which[j];
        chain.knn(tree, points[i], query, buf);
        const Plane_normal pn = pca_plane(
            points, points[i], buf.size(), [&](std::size_t q) { return buf[q].index; },
            [](std::size_t) { return true; });
        normals[i] = pn.normal;
        variation[i] = pn.surface_variation;
        // Complete: the list holds every point nearer than its last one (all of them when it is all).
        const double bound =
            buf.size() == n ? std::numeric_limits<double>::infinity() : buf[buf.size() - 1].squared_distance;
        row.clear();
        for (std::size_t q = 0; q < buf.size(); ++q) {
          const Index m = member[buf[q].index];
          if (m == none) continue;
          // Insertion by (distance, subset index): the list is sorted by distance already.
          const Neighbor c{m, buf[q].squared_distance};
          std::size_t r = row.size();
          row.push_back(c);
          for (; r > 0 && neighbor_less(c, row[r - 1]); --r) row[r] = row[r - 1];
          row[r] = c;
        }
        if (!row.empty() && row[0].squared_distance < bound) nearest[i] = row[0].index;
        const Index self = member[i];
        if (self == none) continue;
        const std::size_t r = write_row(self, row.begin(), row.end());
        row_done[self] = r == g.k && (g.k == 0 || g.knn_d2[self * g.k + g.k - 1] < bound);
      }
    });
  };
  // Where a list could not tell (sparse spots of the subset), the subset's own tree answers.
  auto ask_tree = [&](const Index* which, std::size_t count) {
    bool any = false;
    for (std::size_t j = 0; j < count && !any; ++j) {
      const Index self = member[which[j]];
      any = nearest[which[j]] == none || (self != none && !row_done[self]);
    }
    if (!any) return;
    if (t.tree.size() != s) t.tree.build<ConcurrencyTag>(t.points.data(), s);
    for_each_block<ConcurrencyTag>(count, normal_block_size, [&](std::size_t b, std::size_t e) {
      Knn_buffer buf;
      for (std::size_t j = b; j < e; ++j) {
        const std::size_t i = which[j];
        const Index self = member[i];
        if (self != none && !row_done[self]) {
          t.tree.knn(points[i], g.k + 1, buf);
          write_row(self, buf.begin(), buf.end());
        }
        if (nearest[i] == none) {
          t.tree.knn(points[i], 1, buf);
          nearest[i] = buf[0].index;
        }
      }
    });
  };
  // The subset first (its orientation needs its normals and graph only); then its orientation,
  // whose steps are mostly sequential, beside the other points' PCA. A progress is reported from
  // the orientation only, so with one they run one after the other (on the caller's thread).
  std::vector<Index> others;
  others.reserve(n - s);
  for (std::size_t j = 0; j < n; ++j)
    if (member[t.order[j]] == none) others.push_back(t.order[j]);
  visit(t.subset.data(), s);
  ask_tree(t.subset.data(), s);
  build_knn_graph_edges<ConcurrencyTag>(g);
  t.normals.resize(s);
  std::vector<double> sub_variation(s);
  for (std::size_t j = 0; j < s; ++j) {
    t.normals[j] = normals[t.subset[j]];
    sub_variation[j] = variation[t.subset[j]];
  }
  Orientation_report rep;
  auto orient = [&] {
    rep = orient_normals_priority<ConcurrencyTag>(t.points, g, sub_variation, rounds, t.normals, progress, completed);
  };
  auto rest = [&] { visit(others.data(), others.size()); };
  if (progress) {
    orient();
    if (completed && !*completed) return rep;
    rest();
  } else {
    invoke_both<ConcurrencyTag>(orient, rest);
  }
  if (completed && !*completed) return rep;
  ask_tree(others.data(), others.size());
  for_each_index<ConcurrencyTag>(n, [&](std::size_t i) {
    if (normals[i].dot(t.normals[nearest[i]]) < 0.0) normals[i] = -normals[i];
  });
  return rep;
}

/// The thinned orientation of the public orient_normals() (option `orientation_neighbors`): the
/// subset of pca_normals_priority_thinned(), oriented by `policy` over its own k_graph-NN graph
/// (PRIORITY_PROPAGATION: with the surface variations of the subset's points over their k_wide
/// nearest points of the full set, `tree`, as the PCA of that size measures them; MST: as
/// orient_normals_mst()); then every point takes its nearest subset point's sign. Only signs change.
/// The report describes the subset's graph.
template <class ConcurrencyTag>
Orientation_report orient_normals_thinned(const Vec3_array& points, const Kd_tree& tree, std::size_t k_wide,
                                          std::size_t k_graph, Orientation_policy policy, std::size_t rounds,
                                          Vec3_array& normals, Progress* progress = nullptr,
                                          bool* completed = nullptr) {
  Thinned_subset t;
  build_thinned_subset<ConcurrencyTag>(points, normals, thinning_step(k_wide, k_graph), t);
  Orientation_report rep;
  if (policy == Orientation_policy::PRIORITY_PROPAGATION) {
    std::vector<double> variation(points.size(), 0.0);  // written at the subset's points only
    for_each_knn_in_range<ConcurrencyTag>(
        points, tree, k_wide, t.subset, 0, t.subset.size(), [&](std::size_t i, const Knn_buffer& buf) {
          variation[i] = pca_plane(
                             points, points[i], buf.size(), [&](std::size_t q) { return buf[q].index; },
                             [](std::size_t) { return true; })
                             .surface_variation;
        });
    rep = orient_subset_by_priority<ConcurrencyTag>(t, variation, k_graph, rounds, progress, completed);
    if (completed && !*completed) return rep;
  } else {
    rep = orient_normals_mst<ConcurrencyTag>(t.points, t.tree, k_graph, t.normals);
  }
  take_nearest_subset_signs<ConcurrencyTag>(points, t, normals);
  return rep;
}

/// PRIORITY_PROPAGATION with its own kNN graph (k nearest other points, from `tree`).
template <class ConcurrencyTag>
Orientation_report orient_normals_priority(const Vec3_array& points, const Kd_tree& tree, std::size_t k,
                                           std::size_t rounds, Vec3_array& normals, Progress* progress = nullptr,
                                           bool* completed = nullptr) {
  Knn_graph g;
  build_knn_graph<ConcurrencyTag>(points, tree, k, g);
  std::vector<double> variation;
  {
    Vec3_array unused;
    pca_normals_on_graph<ConcurrencyTag>(points, g, unused, &variation);
  }
  return orient_normals_priority<ConcurrencyTag>(points, g, variation, rounds, normals, progress, completed);
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_ORIENT_NORMALS_ENGINE_H
