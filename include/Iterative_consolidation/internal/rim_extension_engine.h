// Rim extension (ours, not in the thesis): the last stage of the driver. Where the scan stops at
// the rim of a hole, each rim point adds one point across the gap, on the APSS of the scan.
//
// The up-sampling of the particles fills the holes that its coarse PN triangles span; what it
// leaves are mostly narrow occluded strips along the scan's rims (doc/Iterative_consolidation/
// consolidation.md, "Rim extension"). A rim point c of P is a point whose ring (its
// `neighbors` nearest points of P, with the refinement's one-ring test: same side, height not
// above the tangential distance) leaves an angle wider than `max_fan_angle` around c in its
// tangent plane: the refinement's boundary rule (refinement_engine.h, 5.1 item 4). Its candidate
// is c + step u, u the bisector of that widest gap, projected onto the APSS of P (apss_engine.h).
// The candidate is kept when
//   - (before the projection) it lies at most one step above the plane of c's ring, and no point
//     is closer to it than (clearance_ratio - 1/2) step (early rejections: see below),
//   - the projection is defined (where the APSS of P is not, a fit with wide_support_factor times
//     the support is tried) and its normal is within max_normal_angle of n_c,
//   - it moved by at most step / 2 (it stays about `step` from c),
//   - its nearest point of the current set is at least clearance_ratio * step away and is not
//     blocked (an anchor or a context point),
//   - the gap has a far side: one of c's `across_neighbors` nearest points (of the same
//     orientation, not above its tangential distance) lies beyond the candidate, within 60 degrees
//     of u. An open border has none, nor has a hole too wide for that neighbourhood, so neither
//     grows,
//   - no candidate kept before it lies within `min_separation`: candidates are taken by decreasing
//     clearance, ties by centre index (the largest gaps first, a fixed order).
// With `steps` > 1 the kept points are the rims of the next step (against P and every point kept
// so far, still projected onto the APSS of P, so the front cannot leave the support of its wide
// fit).
//
// Every new point lies within `steps * 1.5 * step` of a point of P. Deterministic: per-centre and
// per-candidate slots in parallel, the merge sequential in a total order.
#ifndef ICON_INTERNAL_RIM_EXTENSION_ENGINE_H
#define ICON_INTERNAL_RIM_EXTENSION_ENGINE_H

#include <Iterative_consolidation/internal/apss_engine.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/refinement_engine.h>
#include <Iterative_consolidation/internal/spatial_order.h>
#include <Iterative_consolidation/internal/thread_buffers.h>
#include <Iterative_consolidation/internal/types.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <utility>
#include <vector>

namespace ICon {
namespace internal {

/// Largest angle between a new point's normal and its rim point's (the refinement's PN limit).
constexpr double rim_extension_max_normal_angle_degrees = 30.0;
/// A candidate whose nearest point is closer than this fraction of the step is not in a gap.
constexpr double rim_extension_clearance_ratio = 0.9;
/// A kept candidate moved by the projection at most this fraction of the step (it stays about one
/// step from its rim point); with the clearance ratio it also bounds the early clearance rejection.
constexpr double rim_extension_max_move_ratio = 0.5;
/// A point of the far side lies within this angle of the gap's bisector, in the tangent plane.
constexpr double rim_extension_far_side_max_angle_degrees = 60.0;
/// A candidate whose projection is undefined (fewer than the fit's minimum of points of P within
/// the support: a front past the first, two steps and more from the scan) is projected onto the APSS
/// of P with this many times the support. Measured on the end-to-end scans (consolidation.md, "Rim
/// extension"): the third front's candidates were almost all undefined with the plain support.
constexpr double rim_extension_wide_support_factor = 2.0;
/// Fewest ring points that make a rim: an isolated point (an outlier left, a grazing sample) has
/// no ring to speak of, and a gap around it says nothing about a hole.
constexpr std::size_t rim_extension_min_ring = 3;

struct Rim_extension_settings {
  double step = 0.0;            ///< distance of a new point from its rim point (> 0)
  double min_separation = 0.0;  ///< between two new points (> 0)
  unsigned steps = 1;           ///< fronts; 0: nothing
  std::size_t neighbors = refinement_default_neighbors;
  double max_fan_angle = refinement_default_max_fan_angle_degrees * 3.14159265358979323846 / 180.0;
  double max_normal_angle = rim_extension_max_normal_angle_degrees * 3.14159265358979323846 / 180.0;
  double clearance_ratio = rim_extension_clearance_ratio;
  double max_move_ratio = rim_extension_max_move_ratio;
  double far_side_max_angle = rim_extension_far_side_max_angle_degrees * 3.14159265358979323846 / 180.0;
  /// Support of the fallback projection over the support (0: no fallback).
  double wide_support_factor = rim_extension_wide_support_factor;
  /// A rim point extends only when one of its this many nearest points lies across its gap (0: no
  /// test): the reach of the up-sampling's rim fans (refinement_gap_neighbors_factor x 16).
  std::size_t across_neighbors = refinement_gap_neighbors_factor * refinement_default_neighbors;
};

namespace rim_detail {

/// The candidate of centre c (true when c is a rim point): `dir` the unit bisector of the widest
/// gap of c's ring in its tangent plane; `centroid` and `mean_normal` (not normalised) those of c
/// and its ring points.
inline bool rim_direction(const Vec3_array& S, const Vec3_array& SN, Index c, const Knn_buffer& knn,
                          const Rim_extension_settings& s, std::vector<double>& angles, Vec3& dir, Vec3& centroid,
                          Vec3& mean_normal) {
  const Vec3& pc = S[c];
  const Vec3& nc = SN[c];
  const Vec3 e1 = refinement_detail::any_orthogonal_unit(nc);
  const Vec3 e2 = nc.cross(e1);
  angles.clear();
  centroid = pc;
  mean_normal = nc;
  for (std::size_t j = 0; j < knn.size(); ++j) {
    const Index q = knn[j].index;
    const Vec3 d = S[q] - pc;
    const double height = d.dot(nc);
    const Vec3 u = d - height * nc;
    const double t = u.norm();
    if (!(t > 0.0) || std::abs(height) > t) continue;
    if (!(SN[q].dot(nc) > 0.0)) continue;
    angles.push_back(std::atan2(u.dot(e2), u.dot(e1)));
    centroid += S[q];
    mean_normal += SN[q];
  }
  if (angles.size() < rim_extension_min_ring) return false;
  std::sort(angles.begin(), angles.end());
  constexpr double two_pi = 2.0 * 3.14159265358979323846;
  double widest = -1.0, bisector = 0.0;
  for (std::size_t j = 0; j < angles.size(); ++j) {
    const double a = angles[j];
    const double b = j + 1 < angles.size() ? angles[j + 1] : angles[0] + two_pi;
    if (b - a > widest) {
      widest = b - a;
      bisector = 0.5 * (a + b);
    }
  }
  if (!(widest > s.max_fan_angle)) return false;
  centroid /= double(angles.size() + 1);
  dir = std::cos(bisector) * e1 + std::sin(bisector) * e2;
  return true;
}

/// Whether the gap of rim point c in direction `dir` has a far side: one of c's `across_neighbors`
/// nearest points of the set (same orientation, not above its tangential distance) lies beyond the
/// candidate, within 60 degrees of dir in the tangent plane. An open border has none.
inline bool has_far_side(const Vec3_array& S, const Vec3_array& SN, Index c, const Vec3& dir,
                         const Growing_kd_index& tree, const Rim_extension_settings& s, Knn_buffer& knn,
                         Knn_buffer& scratch) {
  tree.knn_excluding(S[c], c, s.across_neighbors, knn, scratch);
  const double cos_max = std::cos(s.far_side_max_angle);
  for (std::size_t j = 0; j < knn.size(); ++j) {
    const Vec3 d = S[knn[j].index] - S[c];
    const double height = d.dot(SN[c]);
    const Vec3 u = d - height * SN[c];
    const double along = u.dot(dir);
    if (along > s.step && along >= cos_max * u.norm() && std::abs(height) <= u.norm() &&
        SN[knn[j].index].dot(SN[c]) > 0.0)
      return true;
  }
  return false;
}

/// The points of P (with their normals) within `reach` of some query, in P's order.
inline void points_near(const Vec3_array& P, const Vec3_array& PN, const Uniform_grid& grid_of_p,
                        const Vec3_array& queries, double reach, Vec3_array& SP, Vec3_array& SPN) {
  std::vector<std::uint8_t> near(P.size(), 0);
  for (const Vec3& q : queries) grid_of_p.for_each_in_ball(q, reach, [&](Index k, double) { near[k] = 1; });
  for (std::size_t k = 0; k < P.size(); ++k)
    if (near[k]) {
      SP.push_back(P[k]);
      SPN.push_back(PN[k]);
    }
}

/// Hash of the integer cell (ix, iy, iz) (for the merge's separation test; collisions only cost
/// distance tests).
inline std::uint64_t cell_hash(std::int64_t ix, std::int64_t iy, std::int64_t iz) {
  return (std::uint64_t(ix) * 73856093u) ^ (std::uint64_t(iy) * 19349663u) ^ (std::uint64_t(iz) * 83492791u);
}

}  // namespace rim_detail

/// Extends the rims of P (points, unit oriented normals) onto the APSS of P of support `support`
/// (> 0). Centres are the points with `is_centre[k]`; `blocked[k]` (empty: none) marks points of P
/// next to which nothing is added. Appends the new points and their normals to `out_points` /
/// `out_normals`; returns false when `keep_going()` (called once per step) returns false.
///
/// The APSS surface is built over the points of P near the first front's candidates only (within
/// the support, its gather margin and the fronts' reach): a fit reads only the points within the
/// support, so the surface over that subset is P's surface there, and its build (a canonical sort
/// and a grid) costs the rims, not the whole scan.
template <typename ConcurrencyTag, typename KeepGoing>
bool extend_rims(const Vec3_array& P, const Vec3_array& PN, const std::vector<std::uint8_t>& is_centre,
                 const std::vector<std::uint8_t>& blocked, double support, const Rim_extension_settings& s,
                 Vec3_array& out_points, Vec3_array& out_normals, KeepGoing&& keep_going) {
  if (s.steps == 0 || P.size() < 3 || !(s.step > 0.0) || !(s.min_separation > 0.0) || !(support > 0.0)) return true;
  Apss_surface surface, wide_surface;
  Uniform_grid grid_of_p;  // over P, for the subsets of P that the surfaces are built over
  const bool has_wide = s.wide_support_factor > 1.0;
  Vec3_array S = P, SN = PN;  // P and every point kept so far
  std::vector<Index> front;
  // The first front in spatial order: its kNN queries then walk the tree in memory order (at 1M
  // points the input order made the rim detection several times slower).
  for (Index k : spatial_order<ConcurrencyTag>(P))
    if (is_centre[k]) front.push_back(k);
  const double cos_normal = std::cos(s.max_normal_angle);
  const double clearance_min = s.clearance_ratio * s.step;
  const double sep2 = s.min_separation * s.min_separation;
  // S grows by a front's few points per step: the first tree is kept, a second covers the fronts.
  Growing_kd_index tree;
  Per_thread<std::pair<Knn_buffer, Knn_buffer>> knn_buffers;
  Per_thread<std::vector<double>> angle_buffers;
  for (unsigned step = 0; step < s.steps && !front.empty(); ++step) {
    if (!keep_going()) return false;
    tree.update<ConcurrencyTag>(S.data(), S.size(), refinement_tree_rebuild_fraction);
    // Candidates, one slot per front point.
    std::vector<std::uint8_t> has(front.size(), 0);
    Vec3_array raw(front.size(), Vec3::Zero()), dirs(front.size(), Vec3::Zero());
    for_each_index<ConcurrencyTag>(front.size(), [&](std::size_t f) {
      auto& buffers = knn_buffers.local();
      Knn_buffer& knn = buffers.first;
      const Index c = front[f];
      tree.knn_excluding(S[c], c, s.neighbors, knn, buffers.second);
      Vec3 dir, centroid, mean_normal;
      if (!rim_detail::rim_direction(S, SN, c, knn, s, angle_buffers.local(), dir, centroid, mean_normal)) return;
      const Vec3 candidate = S[c] + s.step * dir;
      // Early rejections, before the projection (on a dense scan, whose depth noise exceeds its
      // spacing, one point in ten is a rim point of its anisotropic scan lines; at 1M points
      // 100 000 candidates, of which about 1% are kept): a candidate more than one step above the
      // plane of its ring (the projection would move it by more than step / 2; measured: 3 800
      // of 4 700 candidates of the 200k scan were dropped for that after the projection), or
      // closer than (clearance_ratio - 1/2) step to a point (the projection, moving it by at most
      // step / 2, cannot give it the clearance).
      const double mn = mean_normal.norm();
      if (mn > 0.0 && std::abs((candidate - centroid).dot(mean_normal)) > s.step * mn) return;
      tree.knn(candidate, 1, knn, buffers.second);
      if (!knn.empty() && std::sqrt(knn[0].squared_distance) < (s.clearance_ratio - s.max_move_ratio) * s.step) return;
      dirs[f] = dir;
      raw[f] = candidate;
      has[f] = 1;
    });
    Vec3_array queries;
    std::vector<std::size_t> slot;
    for (std::size_t f = 0; f < front.size(); ++f)
      if (has[f]) {
        queries.push_back(raw[f]);
        slot.push_back(f);
      }
    if (queries.empty()) break;
    if (step == 0) {
      // A front's candidates lie within (1 + max_move_ratio) steps of the previous front's points.
      const double reach = support * (1.0 + apss_gather_margin) + (1.0 + s.max_move_ratio) * double(s.steps) * s.step;
      grid_of_p.build(P.data(), P.size(), reach);
      Vec3_array SP, SPN;
      rim_detail::points_near(P, PN, grid_of_p, queries, reach, SP, SPN);
      surface.build<ConcurrencyTag>(SP, SPN, support);
    }
    Vec3_array projected, projected_normals;
    std::vector<std::uint8_t> defined;
    apss_project_all<ConcurrencyTag>(surface, queries, Apss_projection_settings{}, projected, projected_normals,
                                     defined, [](double) { return true; });
    if (has_wide) {
      Vec3_array wide_queries, wide_points, wide_normals;
      std::vector<std::size_t> wide_slot;
      std::vector<std::uint8_t> wide_defined;
      for (std::size_t q = 0; q < queries.size(); ++q)
        if (!defined[q]) {
          wide_queries.push_back(queries[q]);
          wide_slot.push_back(q);
        }
      if (!wide_queries.empty()) {
        // Over the points of P near these few candidates only (as the surface above), rebuilt
        // per front: most fronts have none or a handful.
        const double wide_support = s.wide_support_factor * support;
        const double reach = wide_support * (1.0 + apss_gather_margin) + s.step;
        Vec3_array SP, SPN;
        rim_detail::points_near(P, PN, grid_of_p, wide_queries, reach, SP, SPN);
        wide_surface.build<ConcurrencyTag>(SP, SPN, wide_support);
        apss_project_all<ConcurrencyTag>(wide_surface, wide_queries, Apss_projection_settings{}, wide_points,
                                         wide_normals, wide_defined, [](double) { return true; });
        for (std::size_t j = 0; j < wide_queries.size(); ++j)
          if (wide_defined[j]) {
            projected[wide_slot[j]] = wide_points[j];
            projected_normals[wide_slot[j]] = wide_normals[j];
            defined[wide_slot[j]] = 1;
          }
      }
    }
    // Tests against the current set, one slot per candidate.
    std::vector<double> clearance(queries.size(), -1.0);
    for_each_index<ConcurrencyTag>(queries.size(), [&](std::size_t q) {
      if (!defined[q] || !projected[q].allFinite()) return;
      const double nn = projected_normals[q].norm();
      if (!(nn > 0.0) || !std::isfinite(nn)) return;
      const Index c = front[slot[q]];
      if (!(projected_normals[q].dot(SN[c]) >= cos_normal * nn)) return;
      if (!((projected[q] - queries[q]).norm() <= s.max_move_ratio * s.step)) return;
      auto& buffers = knn_buffers.local();
      Knn_buffer& knn = buffers.first;
      tree.knn(projected[q], 1, knn, buffers.second);
      if (knn.empty()) return;
      const double d = std::sqrt(knn[0].squared_distance);
      const Index nearest = knn[0].index;
      if (!(d >= clearance_min)) return;
      if (!blocked.empty() && nearest < P.size() && blocked[nearest]) return;
      // Last (the costliest test, on the few candidates left): the gap has a far side.
      if (s.across_neighbors > 0 && !rim_detail::has_far_side(S, SN, c, dirs[slot[q]], tree, s, knn, buffers.second))
        return;
      clearance[q] = d;
    });
    std::vector<std::size_t> order;
    for (std::size_t q = 0; q < queries.size(); ++q)
      if (clearance[q] >= 0.0) order.push_back(q);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      if (clearance[a] != clearance[b]) return clearance[a] > clearance[b];
      return front[slot[a]] < front[slot[b]];
    });
    // Greedy merge in that order: a hash grid of the points kept in this step.
    std::unordered_map<std::uint64_t, std::vector<Index>> grid;
    std::vector<Index> next;
    const std::size_t first_new = S.size();
    for (std::size_t q : order) {
      const Vec3& p = projected[q];
      const std::int64_t ix = std::int64_t(std::floor(p.x() / s.min_separation));
      const std::int64_t iy = std::int64_t(std::floor(p.y() / s.min_separation));
      const std::int64_t iz = std::int64_t(std::floor(p.z() / s.min_separation));
      bool clear = true;
      for (std::int64_t dx = -1; dx <= 1 && clear; ++dx)
        for (std::int64_t dy = -1; dy <= 1 && clear; ++dy)
          for (std::int64_t dz = -1; dz <= 1 && clear; ++dz) {
            const auto it = grid.find(rim_detail::cell_hash(ix + dx, iy + dy, iz + dz));
            if (it == grid.end()) continue;
            for (Index j : it->second)
              if (squared_distance(S[j], p) < sep2) {
                clear = false;
                break;
              }
          }
      if (!clear) continue;
      const Index id = Index(S.size());
      grid[rim_detail::cell_hash(ix, iy, iz)].push_back(id);
      S.push_back(p);
      SN.push_back(projected_normals[q] / projected_normals[q].norm());
      next.push_back(id);
    }
    for (std::size_t k = first_new; k < S.size(); ++k) {
      out_points.push_back(S[k]);
      out_normals.push_back(SN[k]);
    }
    front = std::move(next);
  }
  return true;
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_RIM_EXTENSION_ENGINE_H
