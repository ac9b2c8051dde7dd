// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The interpolatory sqrt(3)-like refinement engine on local arrays (ALGORITHMS.md section 5,
// decisions 5 and 6; thesis section 3.4.1 with errata E7, E8). The public function
// ICon::upsample_point_set() and the iterative driver both call it: the driver fills a
// Refinement_state with all particles (static ones flagged as non-centres), runs refine_points()
// and reads the inserted points after `original_count`.
//
// One pass (ALGORITHMS.md 5.1, our reconstruction of [GBP05]):
//  1. a kd-tree over the current set S (originals first, then every point inserted so far; a
//     second tree over the points of the last passes while they are few, Growing_kd_index);
//  2. for each active centre c (in parallel, one result slot per centre): its k nearest other
//     points; c is *refinable* only if its nearest one is at least `target_spacing` away (T-3.18:
//     the thesis' stopping test; a duplicate at distance 0 makes c non-refinable for good).
//     A centre whose fan of an earlier pass reached no farther than every point inserted since
//     has the same fan, all of whose triangles were tried already: it is skipped (same result;
//     see `reach2` in refine_points()).
//     Candidates: neighbours q with n_c . n_q > 0 and height |(q - c) . n_c| not above their
//     tangential distance |u_q|, u_q = (q - c) - ((q - c) . n_c) n_c. One-ring pruning by
//     increasing |u_q|: q is dropped when it lies beyond an accepted a, (u_q - u_a) . u_a > 0.
//     The survivors, sorted by angle in the tangent plane, make the fan (c, q_j, q_j+1); a pair
//     whose angle at c exceeds `max_fan_angle` (a boundary, or a gap no neighbour spans) makes no
//     triangle. Each triangle is written as its canonical key: the sorted triple of indices;
//  3. (sequential) the keys of all slots are sorted and made unique: a triangle shared by up to
//     three fans is inserted once;
//  4. (parallel, one slot per triangle) the PN-triangle centroid q* = V - (1/6) sum_i ((V - P_i) . N_i) N_i
//     and its PN normal n* ~ N1 + N2 + N3 + n110 + n011 + n101 (ALGORITHMS.md 5.2), computed from
//     the vertices in key order (the result does not depend on which fan produced the triangle).
//     Rejected: degenerate triangles, vertex normals with N_i . N_j <= 0 (folds), n* . N_i <= 0,
//     and q* closer than `min_separation` = 0.5 * target_spacing (5.1 item 5) to a point of S;
//  5. (sequential, deterministic) the surviving candidates by decreasing clearance (distance to
//     S), ties by key: each is accepted unless a point accepted earlier in this pass lies within
//     min_separation (hash grid). The largest gaps (holes) are filled first, which is also what
//     the `max_new_points` cap keeps when it truncates a pass.
//  6. accepted points join S and become centres of the following passes; one inserted closer
//     than `target_spacing` to S is retired at once (its nearest point can only come closer).
// Stops when a pass accepts nothing (no centre refinable), at `max_passes`, or at `max_new_points`.
//
// Termination: every accepted point is at least min_separation > 0 away from every other point of
// S, so a bounded surface holds finitely many; passes and new points are capped as well.
// Original points never move (interpolatory). Every parallel stage writes per-slot results that the
// sequential stages read in a fixed order: the result is bit-identical for any tag and thread count.
#ifndef ICON_INTERNAL_REFINEMENT_ENGINE_H
#define ICON_INTERNAL_REFINEMENT_ENGINE_H

#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/thread_buffers.h>
#include <Iterative_consolidation/internal/types.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_map>
#include <utility>
#include <vector>

namespace ICon {
namespace internal {

/// k of the one-ring candidates (ALGORITHMS.md 5.1 item 1: k of 12-16). 16 lets a boundary point
/// of a hole reach about 3 spacings across it (half a disk of 16 points at hexagonal density).
constexpr std::size_t refinement_default_neighbors = 16;
/// Fans with a gap (hole rim, boundary) are rebuilt from this many times more neighbours: 8 x 16
/// = 128 points reach about 8 spacings from a boundary point (half a disk at hexagonal density).
/// Measured on a sphere of 4000 even points with a cap hole refined to half the spacing: factor 4
/// covers 100% of a hole of radius 2 spacings but 42% at radius 3; factor 8 covers 100% up to
/// radius 4 spacings (29% at 5). The probe only runs on centres whose fan has a gap.
constexpr std::size_t refinement_gap_neighbors_factor = 8;
/// Smallest cosine between two vertex normals of a triangle: 60 degrees. A PN patch bending more
/// than that over one triangle is far from its surface (coarse or wide triangles on a curved
/// surface; ALGORITHMS.md 5.2 rejects only folds, N_i . N_j <= 0).
constexpr double refinement_min_normal_cosine = 0.8660254037844386;
/// Capacity of a centre's result slot: a pruned one-ring has 5-8 points on even samplings; a fan
/// of more triangles (a very uneven ring) is truncated, in angular order.
constexpr std::size_t refinement_max_fan_triangles = 24;
/// Range of the `number_of_neighbors` option: a fan needs 2 ring points besides the centre; above
/// 64 the one-ring pruning (quadratic in k) costs more than it changes.
constexpr std::size_t refinement_min_neighbors = 3;
constexpr std::size_t refinement_max_neighbors = 64;
/// Largest fan angle at the centre that still makes a triangle (5.1 item 4: 120 degrees).
constexpr double refinement_default_max_fan_angle_degrees = 120.0;
/// Smallest distance of an inserted point to any other point, over the target spacing (5.1 item 5).
/// Below 1/sqrt(3) = 0.577, the centroid spacing of a fan whose centre is just refinable, so it
/// only rejects near-duplicate insertions (two fans splitting a quadrilateral differently).
constexpr double refinement_min_separation_over_target = 0.5;
/// Hard cap on passes: each pass divides the spacing by about sqrt(3), 64 passes would be a
/// 3^32-fold density; a normal run takes 2-8.
constexpr unsigned refinement_max_passes = 64;
/// A triangle with twice its area below this fraction of its longest edge squared is degenerate
/// (collinear vertices): its PN patch is undefined. Relative, so scale-free.
constexpr double refinement_degenerate_area_ratio = 1e-6;

/// The pass's kd-tree is rebuilt over all of S once the points added since its last build exceed
/// this fraction of them; until then only a second tree over those is (Growing_kd_index: same
/// results). The late passes add a few hundred points to hundreds of thousands.
constexpr double refinement_tree_rebuild_fraction = 0.125;

struct Refinement_settings {
  double target_spacing = 0.0;  ///< a centre is refinable while its nearest neighbour is at least this far
  std::size_t neighbors = refinement_default_neighbors;
  std::size_t gap_neighbors = refinement_gap_neighbors_factor * refinement_default_neighbors;        ///< >= neighbors
  double max_fan_angle = refinement_default_max_fan_angle_degrees * 3.14159265358979323846 / 180.0;  ///< radians
  double min_separation_ratio = refinement_min_separation_over_target;
  unsigned max_passes = refinement_max_passes;
  std::size_t max_new_points = std::numeric_limits<std::size_t>::max();  ///< inserted points, over all runs
  /// Skip the fans that cannot have changed since the last pass (same result; off: tests only).
  bool reuse_unchanged_fans = true;
};

/// The refinement set S and its bookkeeping. Fill `points`, `normals` (unit, oriented) and
/// `can_be_centre` (1: alive, 0: static: a neighbour only), set `original_count = points.size()`,
/// then call refine_points() (possibly several times with decreasing targets); the inserted points
/// are points[original_count ..] with their PN normals.
struct Refinement_state {
  Vec3_array points;
  Vec3_array normals;
  std::vector<std::uint8_t> can_be_centre;
  std::size_t original_count = 0;
  /// Per point: 1 once a pass found it not refinable for the current target (its nearest
  /// neighbour only gets closer, so it never becomes refinable again); reset by each run.
  std::vector<std::uint8_t> retired;
};

struct Refinement_report {
  unsigned passes = 0;
  std::size_t inserted = 0;  ///< points inserted by this run
  bool capped = false;       ///< stopped by max_new_points or max_passes
  bool cancelled = false;
  std::size_t reused_fans = 0;  ///< fans skipped as unchanged since the previous pass (statistics)
};

namespace refinement_detail {

using Key = std::array<Index, 3>;

struct Candidate {
  Key key;
  Vec3 point;
  Vec3 normal;
  double clearance;         ///< distance to the nearest point of S; < 0: rejected
  double clearance2 = 0.0;  ///< its square, as the tree measured it
};

inline Vec3 any_orthogonal_unit(const Vec3& n) {
  const Vec3 a = std::abs(n.x()) < 0.6 ? Vec3(1, 0, 0) : Vec3(0, 1, 0);
  return (a - (a.dot(n)) * n).normalized();
}

/// Mixed PN normal n_ij of the edge (i, j) (ALGORITHMS.md 5.2); false if undefined.
inline bool pn_edge_normal(const Vec3& pi, const Vec3& ni, const Vec3& pj, const Vec3& nj, Vec3& out) {
  const Vec3 d = pj - pi;
  const double l2 = d.squaredNorm();
  if (!(l2 > 0.0)) return false;
  const double v = 2.0 * d.dot(ni + nj) / l2;
  const Vec3 m = ni + nj - v * d;
  const double l = m.norm();
  if (!(l > 0.0) || !std::isfinite(l)) return false;
  out = m / l;
  return true;
}

/// PN-triangle centroid and normal of (P1, P2, P3) with unit normals; false when the triangle is
/// degenerate or folds (ALGORITHMS.md 5.2, pitfalls).
inline bool pn_centroid(const Vec3& p1, const Vec3& n1, const Vec3& p2, const Vec3& n2, const Vec3& p3, const Vec3& n3,
                        Vec3& q, Vec3& n) {
  constexpr double c = refinement_min_normal_cosine;
  if (!(n1.dot(n2) >= c && n2.dot(n3) >= c && n3.dot(n1) >= c)) return false;
  const Vec3 e12 = p2 - p1, e13 = p3 - p1, e23 = p3 - p2;
  const double longest = std::max(e12.squaredNorm(), std::max(e13.squaredNorm(), e23.squaredNorm()));
  if (!(e12.cross(e13).norm() > refinement_degenerate_area_ratio * longest)) return false;
  const Vec3 V = (p1 + p2 + p3) / 3.0;
  q = V - (((V - p1).dot(n1)) * n1 + ((V - p2).dot(n2)) * n2 + ((V - p3).dot(n3)) * n3) / 6.0;
  Vec3 n110, n011, n101;
  if (!pn_edge_normal(p1, n1, p2, n2, n110) || !pn_edge_normal(p2, n2, p3, n3, n011) ||
      !pn_edge_normal(p3, n3, p1, n1, n101))
    return false;
  const Vec3 s = n1 + n2 + n3 + n110 + n011 + n101;
  const double l = s.norm();
  if (!(l > 0.0) || !std::isfinite(l)) return false;
  n = s / l;
  return n.dot(n1) > 0.0 && n.dot(n2) > 0.0 && n.dot(n3) > 0.0 && q.allFinite();
}

/// Per-thread scratch of the fan construction (no allocation per centre after warm-up).
struct Fan_buffer {
  Knn_buffer knn;
  Knn_buffer scratch;  // the second tree's results (Growing_kd_index)
  struct Item {
    Index index;
    Vec3 u;
    double tangential;
    double angle;
  };
  std::vector<Item> items;
  std::vector<Item> ring;
};

/// Hash grid of the points accepted in one pass (cell = min_separation), for the sequential merge.
class Accept_grid {
 public:
  void reset(double cell, std::size_t expected) {
    cell_ = cell;
    inv_ = 1.0 / cell;
    head_.clear();
    head_.reserve(expected * 2);
    next_.clear();
    pts_.clear();
  }
  /// Whether a point inserted lies closer than r to q. Visits only the cells that the ball of
  /// radius r around q overlaps: with r = cell, 2 x 2 x 2 of them, not the 27 around q's cell.
  bool any_within(const Vec3& q, double r) const {
    const double r2 = r * r;
    const std::int64_t x0 = coord(q.x() - r), x1 = coord(q.x() + r);
    const std::int64_t y0 = coord(q.y() - r), y1 = coord(q.y() + r);
    const std::int64_t z0 = coord(q.z() - r), z1 = coord(q.z() + r);
    for (std::int64_t z = z0; z <= z1; ++z)
      for (std::int64_t y = y0; y <= y1; ++y)
        for (std::int64_t x = x0; x <= x1; ++x) {
          auto it = head_.find(key(x, y, z));
          if (it == head_.end()) continue;
          for (std::int64_t i = it->second; i >= 0; i = next_[std::size_t(i)])
            if (squared_distance(pts_[std::size_t(i)], q) < r2) return true;
        }
    return false;
  }
  void insert(const Vec3& q) {
    const std::uint64_t k = key(coord(q.x()), coord(q.y()), coord(q.z()));
    auto it = head_.find(k);
    next_.push_back(it == head_.end() ? -1 : it->second);
    pts_.push_back(q);
    head_[k] = std::int64_t(pts_.size() - 1);
  }

 private:
  std::int64_t coord(double x) const { return std::int64_t(std::floor(x * inv_)); }
  static std::uint64_t key(std::int64_t x, std::int64_t y, std::int64_t z) {
    const std::uint64_t m = (std::uint64_t(1) << 21) - 1;
    return (std::uint64_t(x) & m) | ((std::uint64_t(y) & m) << 21) | ((std::uint64_t(z) & m) << 42);
  }
  double cell_ = 1.0, inv_ = 1.0;
  std::unordered_map<std::uint64_t, std::int64_t> head_;
  std::vector<std::int64_t> next_;
  std::vector<Vec3> pts_;
};

/// The fan of centre c from the neighbours in buf.knn: candidates (normal and height tests),
/// one-ring pruning, angular sort; writes the canonical keys of its triangles into out[0..) and
/// returns how many; `has_gap` tells whether some angle between consecutive ring points exceeds
/// max_fan_angle (or the ring has fewer than 2 points).
inline std::size_t fan_from_knn(const Refinement_state& st, Index c, const Refinement_settings& s, Fan_buffer& buf,
                                Key* out, bool& has_gap) {
  const Vec3& pc = st.points[c];
  const Vec3& nc = st.normals[c];
  const Vec3 e1 = any_orthogonal_unit(nc);
  const Vec3 e2 = nc.cross(e1);
  buf.items.clear();
  for (const Neighbor& nb : buf.knn) {
    const Vec3& q = st.points[nb.index];
    if (!(st.normals[nb.index].dot(nc) > 0.0)) continue;
    const Vec3 d = q - pc;
    const double height = d.dot(nc);
    const Vec3 u = d - height * nc;
    const double t = u.norm();
    if (!(t > 0.0) || std::abs(height) > t) continue;
    buf.items.push_back({nb.index, u, t, std::atan2(u.dot(e2), u.dot(e1))});
  }
  // One-ring pruning by increasing tangential distance (ties by index: deterministic).
  std::sort(buf.items.begin(), buf.items.end(), [](const Fan_buffer::Item& a, const Fan_buffer::Item& b) {
    return a.tangential < b.tangential || (a.tangential == b.tangential && a.index < b.index);
  });
  buf.ring.clear();
  for (const Fan_buffer::Item& q : buf.items) {
    bool beyond = false;
    for (const Fan_buffer::Item& a : buf.ring)
      if ((q.u - a.u).dot(a.u) > 0.0) {
        beyond = true;
        break;
      }
    if (!beyond) buf.ring.push_back(q);
  }
  const std::size_t m = buf.ring.size();
  has_gap = true;
  if (m < 2) return 0;
  std::sort(buf.ring.begin(), buf.ring.end(), [](const Fan_buffer::Item& a, const Fan_buffer::Item& b) {
    return a.angle < b.angle || (a.angle == b.angle && a.index < b.index);
  });
  constexpr double two_pi = 6.28318530717958647692;
  has_gap = false;
  std::size_t count = 0;
  for (std::size_t j = 0; j < m; ++j) {
    const Fan_buffer::Item& a = buf.ring[j];
    const Fan_buffer::Item& b = buf.ring[(j + 1) % m];
    double gap = b.angle - a.angle;
    if (j + 1 == m) gap += two_pi;  // the wrap-around pair
    if (gap > s.max_fan_angle) {
      has_gap = true;
      continue;
    }
    if (!(gap > 0.0)) continue;
    if (count == refinement_max_fan_triangles) break;
    Key k{c, a.index, b.index};
    std::sort(k.begin(), k.end());
    if (k[0] == k[1] || k[1] == k[2]) continue;
    out[count++] = k;
  }
  return count;
}

/// The fan of centre c: writes up to `gap_neighbors` canonical keys into out[0..), returns how
/// many; sets `refinable` to false when c's nearest neighbour is closer than the target. A fan
/// with a gap wider than max_fan_angle (the rim of a hole, or an open boundary) is rebuilt from
/// the `gap_neighbors` nearest points, which reach across holes of a radius up to about 4 spacings.
/// `reach2` receives the squared distance of the farthest neighbour the fan was built from
/// (infinity when the query returned fewer points than it asked for): a point inserted later can
/// change the fan only if it lies within that distance.
inline std::size_t build_fan(const Refinement_state& st, const Growing_kd_index& tree, Index c,
                             const Refinement_settings& s, Fan_buffer& buf, Key* out, bool& refinable, double& reach2) {
  // The nearest point first: most centres of a late pass are no longer refinable, and one
  // neighbour tells (the 200k bear scan, fourth pass of the first iteration: 71 000 centres that
  // were refinable in the pass before gave 3 300 triangles).
  refinable = false;
  tree.knn_excluding(st.points[c], c, 1, buf.knn, buf.scratch);
  if (buf.knn.empty() || !(buf.knn[0].squared_distance >= s.target_spacing * s.target_spacing)) return 0;
  tree.knn_excluding(st.points[c], c, s.neighbors, buf.knn, buf.scratch);
  refinable = true;
  std::size_t asked = s.neighbors;
  bool has_gap = false;
  std::size_t count = fan_from_knn(st, c, s, buf, out, has_gap);
  if (has_gap && s.gap_neighbors > s.neighbors) {
    tree.knn_excluding(st.points[c], c, s.gap_neighbors, buf.knn, buf.scratch);
    asked = s.gap_neighbors;
    count = fan_from_knn(st, c, s, buf, out, has_gap);
  }
  reach2 =
      buf.knn.size() < asked ? std::numeric_limits<double>::infinity() : buf.knn[buf.knn.size() - 1].squared_distance;
  return count;
}

}  // namespace refinement_detail

/// Runs refinement passes on `st` with `s` until no centre is refinable (see the file comment).
/// Every centre is reconsidered at the start of a run (a smaller target than the previous run's can
/// make retired centres refinable again). Reports progress through `progress` after each pass;
/// on cancel, the points inserted by this run are removed again and `cancelled` is set.
template <typename ConcurrencyTag>
Refinement_report refine_points(Refinement_state& st, const Refinement_settings& s, Progress& progress) {
  using namespace refinement_detail;
  Refinement_report report;
  const std::size_t run_start = st.points.size();
  st.can_be_centre.resize(st.points.size(), 1);
  st.retired.assign(st.points.size(), 0);
  if (!(s.target_spacing > 0.0) || !std::isfinite(s.target_spacing) || st.points.size() < 3 || s.neighbors < 2)
    return report;
  const double min_sep = s.min_separation_ratio * s.target_spacing;
  std::size_t already = st.points.size() - st.original_count;

  Growing_kd_index tree;
  // Per point: the reach of its last fan (build_fan), -1 before its first. A centre none of whose
  // points inserted since lies within its reach has the same neighbours, hence the same fan: its
  // triangles were all tried in an earlier pass, and such a triangle is never accepted again
  // (accepted, it is a point of S; rejected, a point of S lies within min_separation of it, and S
  // only grows). Its fan is skipped: the result is the same, bit for bit. Measured on the 1M bench
  // scan (benchmarks.md, "Unchanged fans skipped"): passes 11-19 of the first up-sampling rebuilt
  // the same 1 250-2 800 fans of 128 neighbours, 0.06 s a pass, for a few hundred points each
  // (the rims of sheets grown from outlier particles, which are no longer centres since session
  // 26: exclude_unsupported_centres); the stage took 3.57 -> 2.91 s. The densification's
  // refinement there still skips about 3 100-3 500 fans a pass in its passes 4-8.
  std::vector<double> reach2(st.points.size(), -1.0);
  Kd_tree last_inserted;  // the points the previous pass accepted
  std::size_t last_begin = st.points.size();
  Per_thread<Fan_buffer> fan_buffers;
  Per_thread<std::pair<Knn_buffer, Knn_buffer>> knn_buffers;
  std::vector<Index> centres;
  std::vector<Key> slots;
  std::vector<std::uint32_t> slot_count;
  std::vector<std::uint8_t> reused;
  std::vector<Key> keys;
  std::vector<Candidate> cands;
  std::vector<std::uint32_t> order;
  Accept_grid grid;

  for (unsigned pass = 0; pass < s.max_passes; ++pass) {
    if (already >= s.max_new_points) {
      report.capped = true;
      break;
    }
    const std::size_t n = st.points.size();
    tree.update<ConcurrencyTag>(st.points.data(), n, refinement_tree_rebuild_fraction);
    if (pass > 0) last_inserted.build<ConcurrencyTag>(st.points.data() + last_begin, n - last_begin);
    reach2.resize(n, -1.0);
    centres.clear();
    for (std::size_t i = 0; i < n; ++i)
      if (st.can_be_centre[i] && !st.retired[i]) centres.push_back(Index(i));
    if (centres.empty()) break;

    // 2. fans, one slot of `neighbors` keys per centre
    const std::size_t K = refinement_max_fan_triangles;
    slots.resize(centres.size() * K);
    slot_count.assign(centres.size(), 0);
    reused.assign(centres.size(), 0);
    for_each_index<ConcurrencyTag>(
        centres.size(),
        [&](std::size_t ci) {
          const Index centre = centres[ci];
          Fan_buffer& buf = fan_buffers.local();
          slot_count[ci] = 0;
          if (s.reuse_unchanged_fans && reach2[centre] >= 0.0 && !last_inserted.empty()) {
            last_inserted.knn(st.points[centre], 1, buf.knn);
            if (!buf.knn.empty() && buf.knn[0].squared_distance > reach2[centre]) {  // the same fan
              reused[ci] = 1;
              return;
            }
          }
          bool refinable = false;
          const std::size_t c = build_fan(st, tree, centre, s, buf, &slots[ci * K], refinable, reach2[centre]);
          slot_count[ci] = std::uint32_t(c);
          if (!refinable) st.retired[centre] = 1;  // slots of this centre only
        },
        64);

    for (std::uint8_t r : reused) report.reused_fans += r;

    // 3. unique triangles
    keys.clear();
    for (std::size_t ci = 0; ci < centres.size(); ++ci)
      keys.insert(keys.end(), slots.begin() + std::ptrdiff_t(ci * K),
                  slots.begin() + std::ptrdiff_t(ci * K + slot_count[ci]));
    if (keys.empty()) break;
    sort_range<ConcurrencyTag>(keys.begin(), keys.end(), [](const Key& a, const Key& b) { return a < b; });
    keys.erase(std::unique(keys.begin(), keys.end()), keys.end());

    // 4. PN centroids and their clearance
    cands.resize(keys.size());
    for_each_index<ConcurrencyTag>(
        keys.size(),
        [&](std::size_t t) {
          Candidate& cd = cands[t];
          cd.key = keys[t];
          cd.clearance = -1.0;
          const Key& k = keys[t];
          if (!pn_centroid(st.points[k[0]], st.normals[k[0]], st.points[k[1]], st.normals[k[1]], st.points[k[2]],
                           st.normals[k[2]], cd.point, cd.normal))
            return;
          auto& kb2 = knn_buffers.local();
          Knn_buffer& kb = kb2.first;
          tree.knn(cd.point, 1, kb, kb2.second);
          cd.clearance2 = kb.empty() ? 0.0 : kb[0].squared_distance;
          const double d = std::sqrt(cd.clearance2);
          if (d >= min_sep) cd.clearance = d;
        },
        256);

    // 5. deterministic greedy merge, largest clearance first
    order.clear();
    for (std::size_t t = 0; t < cands.size(); ++t)
      if (cands[t].clearance > 0.0) order.push_back(std::uint32_t(t));
    sort_range<ConcurrencyTag>(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
      return cands[a].clearance > cands[b].clearance || (cands[a].clearance == cands[b].clearance && a < b);
    });
    grid.reset(min_sep, order.size());
    std::size_t accepted = 0;
    for (std::uint32_t t : order) {
      if (already + accepted >= s.max_new_points) {
        report.capped = true;
        break;
      }
      const Candidate& cd = cands[t];
      if (grid.any_within(cd.point, min_sep)) continue;
      grid.insert(cd.point);
      st.points.push_back(cd.point);
      st.normals.push_back(cd.normal);
      st.can_be_centre.push_back(1);
      // Its nearest point can only come closer as points are added: inserted closer than the
      // target to S, it is never refinable in this run (the test of build_fan, without a query).
      st.retired.push_back(cd.clearance2 >= s.target_spacing * s.target_spacing ? 0 : 1);
      ++accepted;
    }
    already += accepted;
    last_begin = n;
    report.passes = pass + 1;
    if (accepted == 0) break;
    if (!progress.report(1.0 - std::ldexp(1.0, -int(pass + 1)))) {
      report.cancelled = true;
      break;
    }
    if (report.capped) break;
    if (pass + 1 == s.max_passes) report.capped = true;
  }
  if (report.cancelled) {
    st.points.resize(run_start);
    st.normals.resize(run_start);
    st.can_be_centre.resize(run_start);
    st.retired.resize(run_start);
  }
  report.inserted = st.points.size() - run_start;
  return report;
}

/// Selection of up-sampled points (thesis 3.4.2, ALGORITHMS.md 5.5): keep[i] = 1 when no point of
/// `input` (kd-tree `input_tree` over it) lies closer than `radius` to upsampled[i] and the nearest
/// input point is not an anchor (`is_anchor` empty: none). Parallel, per-point slots.
template <typename ConcurrencyTag>
void select_far_from_input(const Vec3_array& upsampled, const Kd_tree& input_tree,
                           const std::vector<std::uint8_t>& is_anchor, double radius, std::vector<std::uint8_t>& keep) {
  keep.assign(upsampled.size(), 0);
  Per_thread<Knn_buffer> buffers;
  const double r2 = radius * radius;
  for_each_index<ConcurrencyTag>(upsampled.size(), [&](std::size_t i) {
    Knn_buffer& b = buffers.local();
    input_tree.knn(upsampled[i], 1, b);
    if (b.empty()) {
      keep[i] = 1;
      return;
    }
    const bool far = !(b[0].squared_distance < r2);
    const bool anchored = !is_anchor.empty() && is_anchor[b[0].index];
    keep[i] = (far && !anchored) ? 1 : 0;
  });
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_REFINEMENT_ENGINE_H
