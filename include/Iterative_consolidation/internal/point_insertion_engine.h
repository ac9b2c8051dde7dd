// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Engine of point insertion after a deformation (thesis section 4.5, Algorithm 5, Eq. 4.2;
// ALGORITHMS.md section 8.4): the symmetrised 6-NN graph of D recorded before the deformation,
// kmd, and the points inserted along the table edges stretched beyond 2 kmd, de-duplicated.
// Public entry points: build_insertion_table.h and insert_points_after_deformation.h.
#ifndef ICON_INTERNAL_POINT_INSERTION_ENGINE_H
#define ICON_INTERNAL_POINT_INSERTION_ENGINE_H

#include <Iterative_consolidation/internal/deformation_engine.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/types.h>

#include <tbb/enumerable_thread_specific.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

namespace ICon {
namespace internal {

/// k of the search table: "the six nearest neighbors" (thesis Eq. 4.2).
constexpr std::size_t insertion_table_neighbors = 6;
/// Largest accepted k: the table has k edges per point of D (memory 8 k bytes per point); 64 is
/// ten times the thesis' 6.
constexpr std::size_t max_insertion_table_neighbors = 64;
/// An edge is stretched when longer than this many kmd (Algorithm 5, line 5); it then receives
/// floor(dis / (insertion_stretch * kmd)) points, which leaves gaps in (kmd, 2 kmd].
constexpr double insertion_stretch = 2.0;
/// An inserted point is rejected when an existing point or an already inserted one lies within
/// this many kmd (ALGORITHMS.md section 8.4 [R]: "reject within 0.5 kmd"). Inserted points on one
/// edge are more than kmd apart, so the rule only removes points of crossing or parallel edges.
constexpr double insertion_duplicate_ratio = 0.5;
/// Inserted points allowed per point of the range: beyond it the deformation is not a "stretch"
/// (an edge 256 kmd long, on average, per point) and the call is refused instead of allocating.
constexpr double insertion_max_points_per_point = 128.0;
/// Below this length (relative to the sum of the two normals' lengths) the interpolated normal is
/// taken as vanishing (opposite endpoint normals) and the nearer endpoint's normal is used.
constexpr double insertion_normal_vanishing = 1e-6;

/// The undirected table: edges (i, j), i < j, positions in the point range, sorted; kmd.
struct Insertion_graph {
  std::vector<std::pair<Index, Index>> edges;
  double kmd = 0.0;
  std::size_t number_of_points = 0;
  std::size_t neighbors = 0;
};

/// Builds the table of D (`points` in local coordinates): each point of D and its `k` nearest
/// other points of the whole range (kd-tree, exact; ties by index), kmd = mean over D of the mean
/// distance to them (Eq. 4.2), and the symmetrised edge set (each undirected edge once, erratum
/// of Algorithm 5). Neighbours are looked up among all points, not only D's, so that the seams
/// D-H and D-S, which stretch like the inside of D, have edges too (measured on the strip
/// stretched by 3 of the tests: with a D-only table the seam D-H keeps a 2.98 kmd gap).
/// Requires at least 1 point in D and 2 points in all.
template <typename ConcurrencyTag>
Insertion_graph build_insertion_graph(const Vec3_array& points, const Role_array& roles, std::size_t k) {
  Insertion_graph g;
  g.number_of_points = points.size();
  std::vector<Index> d_ids;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (roles[i] == role_deform) d_ids.push_back(Index(i));
  const std::size_t m = d_ids.size();
  const std::size_t kk = std::min(k, points.size() - 1);
  g.neighbors = kk;
  Kd_tree tree;
  tree.build<ConcurrencyTag>(points.data(), points.size());
  std::vector<Index> nb(m * kk);
  std::vector<double> mean(m, 0.0);
  tbb::enumerable_thread_specific<Knn_buffer> buffers;
  for_each_index<ConcurrencyTag>(
      m,
      [&](std::size_t a) {
        Knn_buffer& buf = buffers.local();
        tree.knn_excluding(points[d_ids[a]], d_ids[a], kk, buf);
        double s = 0.0;
        for (std::size_t q = 0; q < kk; ++q) {
          nb[a * kk + q] = buf[q].index;
          s += std::sqrt(buf[q].squared_distance);
        }
        mean[a] = s / double(kk);
      },
      deformation_grain);
  g.kmd = deterministic_sum<ConcurrencyTag, double>(m, [&](std::size_t a) { return mean[a]; }) / double(m);
  g.edges.reserve(m * kk);
  for (std::size_t a = 0; a < m; ++a)
    for (std::size_t q = 0; q < kk; ++q) {
      const Index i = d_ids[a], j = nb[a * kk + q];
      g.edges.emplace_back(std::min(i, j), std::max(i, j));
    }
  std::sort(g.edges.begin(), g.edges.end());
  g.edges.erase(std::unique(g.edges.begin(), g.edges.end()), g.edges.end());
  return g;
}

/// Number of points Algorithm 5 inserts on an edge of length `dis`: 0 unless dis > 2 kmd, else
/// floor(dis / (2 kmd)).
/// Counts beyond 2^52 are clamped there (the caller's cap refuses them anyway).
inline std::size_t insertion_count(double dis, double kmd) {
  const double limit = insertion_stretch * kmd;
  if (!(dis > limit)) return 0;
  return std::size_t(std::min(std::floor(dis / limit), 4503599627370496.0));
}

/// Total number of candidate points for the current positions (checked against the cap before
/// anything is inserted).
template <typename ConcurrencyTag>
std::size_t insertion_candidate_count(const Vec3_array& points, const Insertion_graph& g,
                                      std::vector<std::size_t>& offsets) {
  const std::size_t e = g.edges.size();
  offsets.assign(e + 1, 0);
  for_each_index<ConcurrencyTag>(
      e,
      [&](std::size_t k) {
        const auto& ed = g.edges[k];
        const double dis = std::sqrt(squared_distance(points[ed.first], points[ed.second]));
        offsets[k + 1] = insertion_count(dis, g.kmd);
      },
      4096);
  // Saturating prefix sum: the total is compared with a cap far below 2^63.
  for (std::size_t k = 0; k < e; ++k)
    offsets[k + 1] = std::min<std::size_t>(offsets[k + 1] + offsets[k], std::size_t(1) << 62);
  return offsets[e];
}

/// Points inserted after a deformation (local coordinates), with normals when `normals` is not
/// null: candidates d_i + k (d_j - d_i) / (n + 1), k = 1..n, on every stretched edge in edge order,
/// minus those within insertion_duplicate_ratio * kmd of an existing point or of an accepted
/// inserted point (tested in candidate order: deterministic). `offsets` from
/// insertion_candidate_count().
template <typename ConcurrencyTag>
void insert_along_stretched_edges(const Vec3_array& points, const Vec3_array* normals, const Insertion_graph& g,
                                  const std::vector<std::size_t>& offsets, Vec3_array& out_points,
                                  Vec3_array& out_normals) {
  const std::size_t e = g.edges.size();
  const std::size_t total = offsets[e];
  out_points.clear();
  out_normals.clear();
  if (total == 0) return;
  Vec3_array cand(total), cand_n(normals ? total : 0);
  for_each_index<ConcurrencyTag>(
      e,
      [&](std::size_t k) {
        const std::size_t n = offsets[k + 1] - offsets[k];
        if (n == 0) return;
        const Index i = g.edges[k].first, j = g.edges[k].second;
        const Vec3 d = points[j] - points[i];
        for (std::size_t q = 1; q <= n; ++q) {
          const double s = double(q) / double(n + 1);
          cand[offsets[k] + q - 1] = points[i] + s * d;
          if (normals) {
            const Vec3 &ni = (*normals)[i], &nj = (*normals)[j];
            const Vec3 lerp = (1.0 - s) * ni + s * nj;
            const double l = lerp.norm();
            cand_n[offsets[k] + q - 1] = l > insertion_normal_vanishing * (ni.norm() + nj.norm())
                                             ? Vec3(lerp / l)
                                             : safe_normalized(s <= 0.5 ? ni : nj);
          }
        }
      },
      256);

  const double r = insertion_duplicate_ratio * g.kmd;
  const double r2 = r * r;
  // 1. Against the existing points (parallel, read only; a tree with exact boxes answers "any
  // point within r" without visiting the cells of a grid over the whole stretched shape).
  std::vector<std::uint8_t> keep(total, 1);
  {
    Nearest_distance_tree tree;
    tree.build(points);
    for_each_index<ConcurrencyTag>(
        total, [&](std::size_t c) { keep[c] = tree.any_within(cand[c], r2) ? 0 : 1; }, 1024);
  }
  // 2. Against the accepted inserted points, in candidate order (sequential: the result must not
  // depend on threads). Cells of side r in an open-addressing table (cell key -> first point,
  // then a linked list through `next`): a point within r is in one of the 27 cells around.
  const double inv = 1.0 / r;
  std::size_t capacity = 64;
  while (capacity < 2 * total) capacity *= 2;
  constexpr Index empty = std::numeric_limits<Index>::max();
  std::vector<std::uint64_t> cell_key(capacity, 0);
  std::vector<Index> cell_head(capacity, empty), next;
  next.reserve(total);
  auto pack = [](std::int64_t x, std::int64_t y, std::int64_t z) {
    // 21 bits per axis (two's complement, wrapped): cells 2^21 apart share a key, which only
    // costs extra distance tests (the distance decides), never a wrong answer.
    return (std::uint64_t(x) & 0x1FFFFF) | ((std::uint64_t(y) & 0x1FFFFF) << 21) |
           ((std::uint64_t(z) & 0x1FFFFF) << 42);
  };
  auto slot_of = [&](std::uint64_t key) {
    // splitmix64's finaliser: every key bit reaches the low bits used as the slot.
    std::uint64_t m = key + 0x9E3779B97F4A7C15ull;
    m = (m ^ (m >> 30)) * 0xBF58476D1CE4E5B9ull;
    m = (m ^ (m >> 27)) * 0x94D049BB133111EBull;
    m ^= m >> 31;
    std::size_t h = std::size_t(m) & (capacity - 1);
    while (cell_head[h] != empty && cell_key[h] != key) h = (h + 1) & (capacity - 1);
    return h;
  };
  for (std::size_t c = 0; c < total; ++c) {
    if (!keep[c]) continue;
    const std::int64_t cx = std::int64_t(std::floor(cand[c].x() * inv)),
                       cy = std::int64_t(std::floor(cand[c].y() * inv)),
                       cz = std::int64_t(std::floor(cand[c].z() * inv));
    bool near = false;
    for (std::int64_t dz = -1; dz <= 1 && !near; ++dz)
      for (std::int64_t dy = -1; dy <= 1 && !near; ++dy)
        for (std::int64_t dx = -1; dx <= 1 && !near; ++dx) {
          const std::size_t h = slot_of(pack(cx + dx, cy + dy, cz + dz));
          for (Index o = cell_head[h]; o != empty && !near; o = next[o])
            near = squared_distance(out_points[o], cand[c]) <= r2;
        }
    if (near) continue;
    const std::uint64_t key = pack(cx, cy, cz);
    const std::size_t h = slot_of(key);
    cell_key[h] = key;
    next.push_back(cell_head[h]);
    cell_head[h] = Index(out_points.size());
    out_points.push_back(cand[c]);
    if (normals) out_normals.push_back(cand_n[c]);
  }
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_POINT_INSERTION_ENGINE_H
