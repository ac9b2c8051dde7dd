// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Mean-shift particle outlier removal (thesis section 3.2.3, Algorithm 3; ALGORITHMS.md section 3,
// erratum E11) on local arrays. ICon::remove_outliers_by_mean_shift() and the iterative driver both
// call it: the driver passes its particle array with a flag per particle (only flagged particles are
// tested; every particle is a neighbour).
//
// For each tested point x_i (positions frozen: every query reads the unmodified set X, Jacobi):
//   y^0 = x_i;  y^t = (1/k) sum_{x in kNN_k(y^{t-1}, X)} x   for t = 1..T   (flat-kernel kNN mean)
//   dbar_i = (1/k) sum_{x in kNN_k(y^T, X)} |x - y^T|
//   outlier_i  <=>  |y^T - x_i| > s * dbar_i
// kNN_k(y, X) is the k nearest points of X to y by (squared distance, index), x_i itself included
// when it is among them (the kd-tree's natural semantics: at t = 1 x_i is its own nearest point).
// The sums run in that (distance, index) order, so every value is a deterministic function of the
// point array: bit-identical for any ConcurrencyTag and thread count, and equal to a brute-force
// evaluation that sorts all points by (squared_distance, index).
//
// Speed: one kd-tree query of kc = mean_shift_candidate_factor_percent / 100 * k points around x_i gives a
// candidate set C of radius R (its kc-th distance). Every later query at y (|y - x_i| = delta) is
// answered from C when its k-th nearest candidate lies strictly within R - delta (with a relative
// rounding margin): no point outside C can then be closer than it, so the k nearest of C are the k
// nearest of X, the same points in the same order as the tree's answer. Otherwise the query goes
// to the tree (Kd_tree::knn_within_bound, bounded by the previous query). Exact either way.
#ifndef ICON_INTERNAL_MEAN_SHIFT_ENGINE_H
#define ICON_INTERNAL_MEAN_SHIFT_ENGINE_H

#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/thread_buffers.h>
#include <Iterative_consolidation/internal/types.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace ICon {
namespace internal {

/// T: mean-shift steps per point (thesis section 3.2.3: "the number of iteration m = 3"; E11).
constexpr unsigned mean_shift_default_iterations = 3;
/// s: a point is an outlier when its total shift exceeds s times the mean distance to its k nearest
/// points at its final position (thesis section 3.2.3: "the distance factor s = 3").
constexpr double mean_shift_default_factor = 3.0;
/// k: neighbours of each mean-shift step (unspecified in the thesis, E11; ALGORITHMS.md decision 3).
constexpr std::size_t mean_shift_default_neighbors = 20;
/// Candidates gathered around x_i by its one kd-tree query, in percent of k. Measured on a 200k
/// noisy sphere with 1% outliers (doc/Iterative_consolidation/benchmarks.md, "Outlier removal"):
/// with 2k, 93% of the later queries are answered from the candidates; 1.25k, 1.5k, 1.75k and 2.5k
/// were not faster.
constexpr std::size_t mean_shift_candidate_factor_percent = 200;
/// Relative rounding margin of the candidate test (distances are within a few ulps of exact; 1e-9
/// as knn_bound_from() in neighbor_search.h). A sufficient test: a larger margin only sends more
/// queries to the tree.
constexpr double mean_shift_candidate_margin = 1e-9;

struct Mean_shift_settings {
  std::size_t k = mean_shift_default_neighbors;
  unsigned iterations = mean_shift_default_iterations;
  double factor = mean_shift_default_factor;
  std::size_t candidate_factor_percent = mean_shift_candidate_factor_percent;
};

/// Per-point results of mean_shift_outliers(); entries of untested points are 0.
struct Mean_shift_result {
  std::vector<std::uint8_t> outlier;  ///< 1 when |y^T - x_i| > s * dbar_i
  std::vector<double> shift;          ///< |y^T - x_i|
  std::vector<double> mean_distance;  ///< dbar_i at y^T
  std::size_t tree_queries = 0;       ///< kNN queries that fell back to the tree (statistics)
  std::size_t queries = 0;            ///< all kNN queries after the first of each point
};

/// A candidate re-ranked for a query y: squared distance to y, global index (the tie rule), and its
/// slot in the per-thread candidate arrays.
struct Mean_shift_candidate {
  double squared_distance;
  Index index;
  Index slot;
};

/// Per-thread scratch of the engine (no allocation per point once warm).
struct Mean_shift_buffers {
  Knn_chain chain;  // candidate queries in leaf order: each bounded by the previous (exact)
  Knn_buffer candidates, knn;
  std::vector<Vec3> positions;    // candidate positions, fetched once per point
  std::vector<double> distances;  // their squared distances to the current query
  std::vector<Mean_shift_candidate> ranked;
  std::size_t tree_queries = 0;  // of the current point
};

/// What a step needs of kNN_k(y): the mean of the k positions and of their distances to y (summed
/// in (distance, index) order), and the k-th squared distance (the bound of the next query).
struct Mean_shift_knn_summary {
  Vec3 mean = Vec3::Zero();
  double mean_distance = 0.0;
  double kth_squared_distance = 0.0;
};

/// kNN_k(y) from the candidates of x (the kc nearest of x, kc-th squared distance `r2`, `complete`
/// when they are all of X) when that is exact, else from the tree bounded by the previous query
/// (`prev`, `prev_d2`).
inline Mean_shift_knn_summary mean_shift_knn(const Kd_tree& tree, const Vec3_array& points, const Vec3& x,
                                             const Vec3& y, std::size_t k, double r2, bool complete, const Vec3& prev,
                                             double prev_d2, bool with_distances, Mean_shift_buffers& buf) {
  Mean_shift_knn_summary out;
  const std::size_t m = buf.candidates.size();
  const std::size_t kk = std::min(k, m);
  std::vector<Mean_shift_candidate>& sel = buf.ranked;
  sel.resize(kk);
  const Vec3* pos = buf.positions.data();
  // Squared distances first, in a loop that vectorises (== squared_distance(pos[j], y)).
  double* d2 = buf.distances.data();
  {
    const double qx = y.x(), qy = y.y(), qz = y.z();
    for (std::size_t j = 0; j < m; ++j) {
      const double dx = pos[j].x() - qx, dy = pos[j].y() - qy, dz = pos[j].z() - qz;
      d2[j] = dx * dx + dy * dy + dz * dz;
    }
  }
  // The k best by (distance to y, index), kept sorted by insertion: the candidates come sorted by
  // distance to x and y is near x, so the order barely changes (few, predictable shifts) and most
  // of the candidates beyond the k-th are rejected by one comparison.
  auto less = [](const Mean_shift_candidate& a, const Mean_shift_candidate& b) {
    return a.squared_distance < b.squared_distance || (a.squared_distance == b.squared_distance && a.index < b.index);
  };
  std::size_t kept = 0;
  for (std::size_t j = 0; j < m; ++j) {
    const Mean_shift_candidate v{d2[j], buf.candidates[j].index, Index(j)};
    std::size_t l;
    if (kept < kk) {
      l = kept++;
    } else {
      if (!less(v, sel[kk - 1])) continue;
      l = kk - 1;
    }
    for (; l > 0 && less(v, sel[l - 1]); --l) sel[l] = sel[l - 1];
    sel[l] = v;
  }
  const double dk2 = sel[kk - 1].squared_distance;
  bool exact = complete;
  if (!exact) {
    const double delta = std::sqrt(squared_distance(x, y));
    const double lhs = (std::sqrt(dk2) + delta) * (1.0 + mean_shift_candidate_margin);
    exact = lhs < std::sqrt(r2) * (1.0 - mean_shift_candidate_margin);
  }
  if (exact) {
    Vec3 sum = Vec3::Zero();
    double dsum = 0.0;
    for (std::size_t j = 0; j < kk; ++j) {
      sum += pos[sel[j].slot];
      if (with_distances) dsum += std::sqrt(sel[j].squared_distance);
    }
    out.mean = sum / double(kk);
    out.mean_distance = dsum / double(kk);
    out.kth_squared_distance = dk2;
    return out;
  }
  ++buf.tree_queries;
  tree.knn_within_bound(y, k, knn_bound_from(prev, prev_d2, y), buf.knn);
  Vec3 sum = Vec3::Zero();
  double dsum = 0.0;
  for (const Neighbor& q : buf.knn) {
    sum += points[q.index];
    if (with_distances) dsum += std::sqrt(q.squared_distance);
  }
  out.mean = sum / double(buf.knn.size());
  out.mean_distance = dsum / double(buf.knn.size());
  out.kth_squared_distance = buf.knn[buf.knn.size() - 1].squared_distance;
  return out;
}

/// Runs Algorithm 3 on `points` (local coordinates) with `tree` built on them. `test` (null: all)
/// flags the points to test; every point is a neighbour. Results in `result` (sized to the points).
/// Progress is reported from the calling thread between chunks of points; returns false when the
/// callback cancelled (the result is then incomplete and must be discarded).
/// Preconditions (validated by the callers): finite points, 1 <= k < points.size(), T >= 1.
template <typename ConcurrencyTag>
bool mean_shift_outliers(const Vec3_array& points, const Kd_tree& tree, const std::uint8_t* test,
                         const Mean_shift_settings& s, Mean_shift_result& result, Progress& progress) {
  const std::size_t n = points.size();
  result.outlier.assign(n, 0);
  result.shift.assign(n, 0.0);
  result.mean_distance.assign(n, 0.0);
  result.tree_queries = result.queries = 0;
  const std::size_t k = s.k;
  const std::size_t kc = std::min(n, std::max(k, (s.candidate_factor_percent * k + 99) / 100));
  const std::vector<Index>& order = tree.indices_in_leaf_order();  // spatial order: cache locality
  Per_thread<Mean_shift_buffers> buffers;
  std::vector<std::uint8_t> fallbacks(n, 0);  // tree queries per point (statistics)

  auto process = [&](std::size_t j) {
    const std::size_t i = order[j];
    if (test != nullptr && !test[i]) return;
    Mean_shift_buffers& buf = buffers.local();
    buf.tree_queries = 0;
    const Vec3& x = points[i];
    buf.chain.knn(tree, x, kc, buf.candidates);
    const Knn_buffer& cand = buf.candidates;
    const std::size_t m = cand.size();
    buf.positions.resize(m);
    buf.distances.resize(m);
    for (std::size_t c = 0; c < m; ++c) buf.positions[c] = points[cand[c].index];
    const bool complete = m == n;
    const double r2 = cand[m - 1].squared_distance;
    // kNN(y^0 = x): the first k candidates.
    const std::size_t kk = std::min(k, m);
    Mean_shift_knn_summary nb;
    for (std::size_t c = 0; c < kk; ++c) nb.mean += buf.positions[c];
    nb.mean /= double(kk);
    nb.kth_squared_distance = cand[kk - 1].squared_distance;
    // y^t = mean of kNN(y^{t-1}); the last query also gives dbar at y^T.
    Vec3 y = x;
    for (unsigned t = 1; t <= s.iterations; ++t) {
      const Vec3 y_next = nb.mean;
      nb = mean_shift_knn(tree, points, x, y_next, k, r2, complete, y, nb.kth_squared_distance, t == s.iterations, buf);
      y = y_next;
    }
    const double dbar = nb.mean_distance;
    const double shift = std::sqrt(squared_distance(y, x));
    result.shift[i] = shift;
    result.mean_distance[i] = dbar;
    result.outlier[i] = shift > s.factor * dbar ? 1 : 0;
    fallbacks[i] = std::uint8_t(std::min<std::size_t>(buf.tree_queries, 255));
  };

  // Chunks of points between progress reports (from this thread only).
  if (!progress.report(0.0)) return false;
  const bool done = for_each_chunk(
      n, [&](double f) { return progress.report(f); },
      [&](std::size_t first, std::size_t last) {
        for_each_index<ConcurrencyTag>(
            last - first, [&](std::size_t j) { process(first + j); }, 64);
      });
  if (!done) return false;
  for (std::size_t i = 0; i < n; ++i) {
    result.tree_queries += fallbacks[i];
    if (test == nullptr || test[i]) result.queries += s.iterations;
  }
  return true;
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_MEAN_SHIFT_ENGINE_H
