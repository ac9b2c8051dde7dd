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
// Interpolation across the hole (`interpolation_reach` > 0): the first front also casts a ray from
// each rim point whose plain candidate passed the tests (the far-side test aside), candidates 2, 3,
// ... steps along u (up to the reach, stopping where the ray meets a point of the set). These, and the candidates where even the wide fit is undefined, are placed
// by an interpolating fit instead: the points of P within the reach of the candidate, of c's
// orientation and not above their tangential distance, sorted by distance; the smallest radius
// R* whose points surround the candidate in c's tangent plane (widest angular gap at most
// `interpolation_max_gap`); one algebraic sphere fitted with support rho R* (rho =
// `interpolation_support_ratio`) and the candidate projected onto it. The fit is trusted only when
// that one sphere explains the oriented points around the hole: their weighted mean normal
// misfit 1 - cos(angle(grad s(p), n_p)) at most `interpolation_max_normal_misfit`. Where it does
// not (a tube, a saddle: no sphere is both), a quadratic height field over c's tangent plane
// (rim_detail::fit_height_jet) is fitted to the same points with the same weights and trusted
// under the stricter `interpolation_jet_max_normal_misfit`; the candidate is lifted onto it along
// n_c. Surrounded
// candidates skip the far-side test (the surround test is a stricter one: an open border has
// nothing on its far side); ray candidate k may move by at most min(ray_max_move_ratio,
// max_move_ratio k) steps; the other tests are as above. Measured in consolidation.md
// ("Interpolation across the hole").
//
// Pockets (`pocket_radius` > 0): a centre that is not a rim point may border a small hole, an empty
// circle too narrow for the rim rule: from a point on the border of a circular hole of radius R,
// the ring points at distance d lie in the hole's angle only within acos(d / 2R) of the inward
// direction (a gap of about 116 degrees for d = 2.3 spacings, the 16-NN ring's radius, and R = 2.2
// spacings), so most border points of a hole of 1 to 2.5 selection radii, wider than the
// up-sampling's selection leaves, are not rim points. The ring's widest gap bounds such a pocket: its two ends and c lie on the pocket's border, and the
// circle through them (in c's tangent plane) is the pocket. When that circle's radius is at least
// `pocket_radius` (and at most rim_extension_pocket_max_radius_ratio steps: a wider circle comes
// from three almost collinear points), its centre is a candidate, kept when its own `neighbors`
// nearest points surround it (same orientation as c, not above their tangential distance, no
// angular gap wider than `pocket_max_gap`: an open border never does) and then as a plain candidate
// (projection, normal, move, clearance, merge), without the far-side test (the surround test is
// stricter) and without a ray. Measured in consolidation.md ("Pockets").
//
// Every new point lies within max(steps * 1.5 * step, interpolation_reach + step) of a point of P. Deterministic: per-centre and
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

#include <Eigen/Cholesky>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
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

/// Widest angular gap, in the candidate's tangent plane, that the points around an interpolated
/// candidate may leave: they surround it (a hole), not lie to one side of it (an open border).
constexpr double rim_extension_interpolation_max_gap_degrees = 135.0;
/// Support of the interpolating fit over the radius at which the points first surround the
/// candidate (the points at that radius must have positive weight).
constexpr double rim_extension_interpolation_support_ratio = 1.5;
/// Largest weighted mean normal misfit 1 - cos of the interpolating sphere over its points (0.05:
/// about 18 degrees). Measured on the end-to-end scans (consolidation.md, "Interpolation across the
/// hole"): of 1 900 interpolated candidates, 217 farther than 1% of the diagonal from the mesh;
/// this gate kept 871 of the others and 38 of those.
constexpr double rim_extension_interpolation_max_normal_misfit = 0.05;
/// Largest weighted mean normal misfit of the quadratic height field tried where the sphere
/// misfits (0: none). Six coefficients against the sphere's five fit more shapes, noise included,
/// hence a stricter gate. Measured on the end-to-end scans (consolidation.md, "Tubes and saddles:
/// the quadratic fallback"): 0.025 lifts knot1 from 48.9% to 59.1% of its missed area recovered
/// with its far points 0.190% -> 0.186%, and loses no other scan any; 0.03 / 0.035 recover more on
/// knot1 (60.0 / 62.4%) with 0.193% / 0.228% of far points.
constexpr double rim_extension_interpolation_jet_max_normal_misfit = 0.025;
/// Smallest reciprocal condition number of the height field's 6x6 system (coordinates over the
/// support, so a property of the points' layout, not of the units) below which it is not solved:
/// a numerical guard only (the surrounded points of a real hole are far from it).
constexpr double rim_extension_jet_min_rcond = 1e-12;
/// An interpolated candidate k steps along its ray moves by at most min(this, max_move_ratio k)
/// steps (measured with the gate: the far candidates are those that move most).
constexpr double rim_extension_ray_max_move_ratio = 1.0;
/// Longest ray, in steps, whatever the reach: a ray that meets no point (past an open border, where
/// no candidate is surrounded) costs one kNN query per step, so a reach far beyond the scan's size
/// must not make it unbounded. The default reach, h, is about 9 steps on the end-to-end scans.
constexpr std::size_t rim_extension_max_ray_steps = 64;
/// Fewest points of P around a candidate for an interpolating fit.
constexpr std::size_t rim_extension_interpolation_min_points = 8;
/// Widest angular gap that a pocket candidate's nearest points may leave around it in its tangent
/// plane (the interpolation's surround rule). Measured on the end-to-end scans (consolidation.md,
/// "Pockets"): 160 degrees recovers 0-2.3 points more of the missed area but doubles the bear's far
/// points; 110 recovers 0.2-1.5 points less.
constexpr double rim_extension_pocket_max_gap_degrees = 135.0;
/// Largest pocket radius, in steps: a circle through c and its ring's gap ends wider than this comes
/// from three almost collinear points, not from a hole (a wider hole has rim points).
constexpr double rim_extension_pocket_max_radius_ratio = 4.0;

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
  /// Reach of the interpolation across the hole (a length; 0: none, the candidates stay one step
  /// from their centre and a candidate with no APSS is dropped).
  double interpolation_reach = 0.0;
  double interpolation_max_gap = rim_extension_interpolation_max_gap_degrees * 3.14159265358979323846 / 180.0;
  double interpolation_support_ratio = rim_extension_interpolation_support_ratio;
  double interpolation_max_normal_misfit = rim_extension_interpolation_max_normal_misfit;
  double interpolation_jet_max_normal_misfit = rim_extension_interpolation_jet_max_normal_misfit;
  double ray_max_move_ratio = rim_extension_ray_max_move_ratio;
  /// Radius of the empty circles around a non-rim centre that make a pocket (a length; 0: none).
  double pocket_radius = 0.0;
  double pocket_max_gap = rim_extension_pocket_max_gap_degrees * 3.14159265358979323846 / 180.0;
};

namespace rim_detail {

/// The one-ring test of point k of S around q (normal nc, tangent frame e1, e2): its offset from q
/// in that frame (x, y, height), false when it is at q, above its tangential distance or of the
/// other orientation.
inline bool one_ring_offset(const Vec3_array& S, const Vec3_array& SN, Index k, const Vec3& q, const Vec3& nc,
                            const Vec3& e1, const Vec3& e2, double& x, double& y, double& height) {
  const Vec3 d = S[k] - q;
  height = d.dot(nc);
  const Vec3 u = d - height * nc;
  const double t = u.norm();
  if (!(t > 0.0) || std::abs(height) > t || !(SN[k].dot(nc) > 0.0)) return false;
  x = u.dot(e1);
  y = u.dot(e2);
  return true;
}

/// What the ring of a centre shows.
enum class Ring_kind {
  none,      ///< fewer than rim_extension_min_ring ring points
  interior,  ///< widest gap at most max_fan_angle: not a rim point
  rim        ///< widest gap wider than max_fan_angle
};

/// One ring point in c's tangent frame: its angle, coordinates and height.
struct Ring_point {
  double angle, x, y, height;
  bool operator<(const Ring_point& o) const { return angle < o.angle; }
};

/// The ring of centre c (its `knn`, kept by the one-ring test: same side, height not above the
/// tangential distance). For a rim: `dir` the unit bisector of the widest gap in c's tangent plane;
/// `centroid` and `mean_normal` (not normalised) those of c and its ring points. For an interior
/// point: `pocket_offset` the centre, relative to c, of the circle through c and the two ends of
/// its widest gap (in the tangent plane), `pocket_radius` its radius (0 when they are collinear) and
/// `pocket_clearance` the distance from that centre to the nearest ring point (in space).
inline Ring_kind classify_ring(const Vec3_array& S, const Vec3_array& SN, Index c, const Knn_buffer& knn,
                               const Rim_extension_settings& s, std::vector<Ring_point>& ring, Vec3& dir,
                               Vec3& centroid, Vec3& mean_normal, Vec3& pocket_offset, double& pocket_radius,
                               double& pocket_clearance) {
  const Vec3& pc = S[c];
  const Vec3& nc = SN[c];
  const Vec3 e1 = refinement_detail::any_orthogonal_unit(nc);
  const Vec3 e2 = nc.cross(e1);
  ring.clear();
  centroid = pc;
  mean_normal = nc;
  for (std::size_t j = 0; j < knn.size(); ++j) {
    const Index q = knn[j].index;
    double x, y, height;
    if (!one_ring_offset(S, SN, q, pc, nc, e1, e2, x, y, height)) continue;
    ring.push_back({std::atan2(y, x), x, y, height});
    centroid += S[q];
    mean_normal += SN[q];
  }
  if (ring.size() < rim_extension_min_ring) return Ring_kind::none;
  std::sort(ring.begin(), ring.end());
  constexpr double two_pi = 2.0 * 3.14159265358979323846;
  double widest = -1.0, bisector = 0.0;
  std::size_t first_end = 0;
  for (std::size_t j = 0; j < ring.size(); ++j) {
    const double a = ring[j].angle;
    const double b = j + 1 < ring.size() ? ring[j + 1].angle : ring[0].angle + two_pi;
    if (b - a > widest) {
      widest = b - a;
      bisector = 0.5 * (a + b);
      first_end = j;
    }
  }
  if (widest > s.max_fan_angle) {
    centroid /= double(ring.size() + 1);
    dir = std::cos(bisector) * e1 + std::sin(bisector) * e2;
    return Ring_kind::rim;
  }
  // The circumcentre of c (the origin), a and b: |o|^2 = 2 o.a = 2 o.b.
  const Ring_point& a = ring[first_end];
  const Ring_point& b = ring[first_end + 1 < ring.size() ? first_end + 1 : 0];
  const double det = 2.0 * (a.x * b.y - a.y * b.x);
  pocket_radius = 0.0;
  if (det != 0.0) {
    const double a2 = a.x * a.x + a.y * a.y, b2 = b.x * b.x + b.y * b.y;
    const double ox = (b.y * a2 - a.y * b2) / det, oy = (a.x * b2 - b.x * a2) / det;
    pocket_radius = std::sqrt(ox * ox + oy * oy);
    pocket_offset = ox * e1 + oy * e2;
    double nearest2 = std::numeric_limits<double>::infinity();
    for (const Ring_point& r : ring)
      nearest2 = std::min(nearest2, (r.x - ox) * (r.x - ox) + (r.y - oy) * (r.y - oy) + r.height * r.height);
    pocket_clearance = std::sqrt(nearest2);
  }
  return Ring_kind::interior;
}

/// Whether the points of `knn` (the nearest points of q) of the orientation of nc, not above their
/// tangential distance, surround q in the plane of nc: no angular gap wider than max_gap.
inline bool is_surrounded(const Vec3_array& S, const Vec3_array& SN, const Vec3& q, const Vec3& nc,
                          const Knn_buffer& knn, double max_gap, std::vector<double>& angles) {
  const Vec3 e1 = refinement_detail::any_orthogonal_unit(nc);
  const Vec3 e2 = nc.cross(e1);
  angles.clear();
  for (std::size_t j = 0; j < knn.size(); ++j) {
    double x, y, height;
    if (one_ring_offset(S, SN, knn[j].index, q, nc, e1, e2, x, y, height)) angles.push_back(std::atan2(y, x));
  }
  if (angles.size() < rim_extension_min_ring) return false;
  std::sort(angles.begin(), angles.end());
  double widest = angles.front() + 2.0 * 3.14159265358979323846 - angles.back();
  for (std::size_t j = 0; j + 1 < angles.size(); ++j) widest = std::max(widest, angles[j + 1] - angles[j]);
  return widest <= max_gap;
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

/// The points of P (with their normals) within `reach` of some query, in P's order. The queries
/// run in parallel (at 1M points, 155 000 queries took 0.9 s on one thread); several may mark one
/// point, all with the same value, so the result does not depend on their order.
template <typename ConcurrencyTag>
void points_near(const Vec3_array& P, const Vec3_array& PN, const Uniform_grid& grid_of_p, const Vec3_array& queries,
                 double reach, Vec3_array& SP, Vec3_array& SPN) {
  std::vector<std::atomic<std::uint8_t>> near(P.size());
  for (auto& f : near) f.store(0, std::memory_order_relaxed);
  for_each_index<ConcurrencyTag>(
      queries.size(),
      [&](std::size_t q) {
        grid_of_p.for_each_in_ball(queries[q], reach,
                                   [&](Index k, double) { near[k].store(1, std::memory_order_relaxed); });
      },
      64);
  for (std::size_t k = 0; k < P.size(); ++k)
    if (near[k].load(std::memory_order_relaxed)) {
      SP.push_back(P[k]);
      SPN.push_back(PN[k]);
    }
}

/// The quadratic height field over the plane (q; e1, e2, n) fitted to `points` by weighted least
/// squares, w_i = apss_weight(|p_i - q|^2, inv_h2): with (u, v, z) the offsets of p_i in that frame
/// over the support h (so that the system's conditioning does not depend on the units),
///   z = a0 + a1 u + a2 v + a3 u^2 + a4 u v + a5 v^2
/// (a degree-2 jet, as CGAL's jet fitting, here about the candidate rather than a data point). Its
/// normal at (u, v) is n - z_u e1 - z_v e2, normalised. It is trusted when its weighted mean normal
/// misfit over the points, sum w_i (1 - n_jet(u_i, v_i) . n_i) / sum w_i, is at most max_misfit;
/// then `out_p` = q + h a0 n (q lifted onto it along n) and `out_n` its normal there. False when the
/// system is (nearly) singular, its reciprocal condition number at most
/// rim_extension_jet_min_rcond (fewer than six points in general position), or the fit is not
/// trusted.
inline bool fit_height_jet(const Vec3_array& points, const Vec3_array& normals, const Vec3& q, const Vec3& n,
                           const Vec3& e1, const Vec3& e2, double inv_h2, double max_misfit, Vec3& out_p, Vec3& out_n) {
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  const double inv_h = std::sqrt(inv_h2);
  Mat6 A = Mat6::Zero();
  Vec6 r = Vec6::Zero();
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Vec3 d = points[i] - q;
    const double w = apss_weight(d.squaredNorm(), inv_h2);
    const double u = d.dot(e1) * inv_h, v = d.dot(e2) * inv_h;
    Vec6 m;
    m << 1.0, u, v, u * u, u * v, v * v;
    A.noalias() += w * m * m.transpose();
    r.noalias() += (w * d.dot(n) * inv_h) * m;
  }
  const Eigen::LDLT<Mat6> ldlt(A);
  if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > rim_extension_jet_min_rcond)) return false;
  const Vec6 a = ldlt.solve(r);
  if (!a.allFinite()) return false;
  double weight = 0.0, misfit = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Vec3 d = points[i] - q;
    const double w = apss_weight(d.squaredNorm(), inv_h2);
    const double u = d.dot(e1) * inv_h, v = d.dot(e2) * inv_h;
    const Vec3 nj =
        (n - (a[1] + 2.0 * a[3] * u + a[4] * v) * e1 - (a[2] + a[4] * u + 2.0 * a[5] * v) * e2).normalized();
    weight += w;
    misfit += w * (1.0 - nj.dot(normals[i]));
  }
  if (!(weight > 0.0) || !(misfit <= max_misfit * weight)) return false;
  out_p = q + (a[0] / inv_h) * n;
  out_n = (n - a[1] * e1 - a[2] * e2).normalized();
  return out_p.allFinite() && out_n.allFinite();
}

/// Buffers of interpolate_across (one per thread).
struct Interpolation_buffers {
  std::vector<std::pair<double, Index>> near;  ///< (squared distance, index), sorted
  std::vector<double> angles;
  Vec3_array points, normals;  ///< the fit's points
};

/// The interpolating fit of a candidate q in a hole (see the file comment): false when the points
/// of P within `reach` (same orientation as nc, not above their tangential distance) do not
/// surround q, the sphere is undefined, or it does not explain their normals. Otherwise `out_p`
/// is q projected onto the sphere (the APSS iteration: refit at the projection, project q again)
/// and `out_n` the sphere's unit normal there.
inline bool interpolate_across(const Vec3_array& P, const Vec3_array& PN, const Uniform_grid& grid_of_p, const Vec3& q,
                               const Vec3& nc, double min_support, const Rim_extension_settings& s,
                               Interpolation_buffers& b, Vec3& out_p, Vec3& out_n) {
  const double reach = s.interpolation_reach;
  b.near.clear();
  grid_of_p.for_each_in_ball(q, reach, [&](Index k, double d2) {
    if (!(PN[k].dot(nc) > 0.0)) return;
    const double height = (P[k] - q).dot(nc);
    if (height * height > d2 - height * height) return;  // above its tangential distance
    b.near.emplace_back(d2, k);
  });
  if (b.near.size() < rim_extension_interpolation_min_points) return false;
  std::sort(b.near.begin(), b.near.end());
  // The smallest prefix (by distance) whose points surround q: grown by a quarter at a time.
  const Vec3 e1 = refinement_detail::any_orthogonal_unit(nc);
  const Vec3 e2 = nc.cross(e1);
  constexpr double two_pi = 2.0 * 3.14159265358979323846;
  double surround_radius = -1.0;
  for (std::size_t m = rim_extension_interpolation_min_points;;
       m = std::min(b.near.size(), m + std::max<std::size_t>(4, m / 4))) {
    b.angles.clear();
    for (std::size_t j = 0; j < m; ++j) {
      const Vec3 d = P[b.near[j].second] - q;
      b.angles.push_back(std::atan2(d.dot(e2), d.dot(e1)));
    }
    std::sort(b.angles.begin(), b.angles.end());
    double widest = b.angles.front() + two_pi - b.angles.back();
    for (std::size_t j = 0; j + 1 < b.angles.size(); ++j) widest = std::max(widest, b.angles[j + 1] - b.angles[j]);
    if (widest <= s.interpolation_max_gap) {
      surround_radius = std::sqrt(b.near[m - 1].first);
      break;
    }
    if (m == b.near.size()) break;
  }
  if (!(surround_radius > 0.0)) return false;
  const double h = std::max(min_support, s.interpolation_support_ratio * surround_radius);
  b.points.clear();
  b.normals.clear();
  for (const auto& e : b.near) {
    if (e.first >= h * h) break;
    b.points.push_back(P[e.second]);
    b.normals.push_back(PN[e.second]);
  }
  // The APSS iteration over this neighbourhood of q, kept while the fit moves x (a kept candidate
  // moves by at most one step, small against h).
  Vec3 x = q;
  Sphere_fit f;
  for (unsigned it = 0; it < apss_default_max_projection_steps; ++it) {
    f = fit_sphere_on_points(x, b.points.data(), b.normals.data(), b.points.size(), h);
    if (!f.is_defined()) return false;
    const Vec3 next = f.project(q);
    const double move = (next - x).norm();
    x = next;
    if (move < apss_default_projection_tolerance * h) break;
  }
  // Does one sphere explain the oriented points around the hole?
  double weight = 0.0, misfit = 0.0;
  const double inv_h2 = 1.0 / (h * h);
  for (std::size_t i = 0; i < b.points.size(); ++i) {
    const double w = apss_weight((b.points[i] - x).squaredNorm(), inv_h2);
    weight += w;
    misfit += w * (1.0 - f.normal(b.points[i]).dot(b.normals[i]));
  }
  if (!(weight > 0.0)) return false;
  if (!(misfit <= s.interpolation_max_normal_misfit * weight))
    return s.interpolation_jet_max_normal_misfit > 0.0 &&
           fit_height_jet(b.points, b.normals, q, nc, e1, e2, inv_h2, s.interpolation_jet_max_normal_misfit, out_p,
                          out_n);
  out_p = x;
  out_n = f.normal(x);
  return x.allFinite() && out_n.squaredNorm() > 0.0;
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
/// `out_normals`; returns false when `keep_going()` (called once per step) returns false. Adds the
/// number of new points placed by the interpolation across the hole to `*interpolated_points`, and
/// the number of pocket centres kept to `*pocket_points` (when given).
///
/// The APSS surface is built over the points of P near the first front's candidates only (within
/// the support, its gather margin and the fronts' reach): a fit reads only the points within the
/// support, so the surface over that subset is P's surface there, and its build (grids and a
/// canonical sort per cell) costs the rims, not the whole scan.
template <typename ConcurrencyTag, typename KeepGoing>
bool extend_rims(const Vec3_array& P, const Vec3_array& PN, const std::vector<std::uint8_t>& is_centre,
                 const std::vector<std::uint8_t>& blocked, double support, const Rim_extension_settings& s,
                 Vec3_array& out_points, Vec3_array& out_normals, KeepGoing&& keep_going,
                 std::size_t* interpolated_points = nullptr, std::size_t* pocket_points = nullptr) {
  if (s.steps == 0 || P.size() < 3 || !(s.step > 0.0) || !(s.min_separation > 0.0) || !(support > 0.0)) return true;
  Apss_surface surface, wide_surface;
  Uniform_grid grid_of_p;           // over P, for the subsets of P that the surfaces are built over
  Uniform_grid interpolation_grid;  // over P, cells of the interpolation's reach (built when first needed)
  bool interpolation_grid_built = false;
  const bool interpolates = s.interpolation_reach > 0.0 && std::isfinite(s.interpolation_reach);
  // Ray candidates 2..ray_end-1 steps from the rim point (none when the reach is below two steps;
  // at most rim_extension_max_ray_steps, whatever the reach).
  const std::size_t ray_end =
      interpolates
          ? std::size_t(std::min(double(rim_extension_max_ray_steps), std::floor(s.interpolation_reach / s.step))) + 1
          : 0;
  Per_thread<rim_detail::Interpolation_buffers> interpolation_buffers;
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
  Per_thread<std::vector<rim_detail::Ring_point>> ring_buffers;
  Per_thread<std::vector<double>> angle_buffers;
  const bool fills_pockets = s.pocket_radius > 0.0 && std::isfinite(s.pocket_radius);
  for (unsigned step = 0; step < s.steps && !front.empty(); ++step) {
    if (!keep_going()) return false;
    tree.update<ConcurrencyTag>(S.data(), S.size(), refinement_tree_rebuild_fraction);
    // Candidates, one slot per front point.
    std::vector<std::uint8_t> has(front.size(), 0), is_pocket(front.size(), 0);
    Vec3_array raw(front.size(), Vec3::Zero()), dirs(front.size(), Vec3::Zero());
    for_each_index<ConcurrencyTag>(front.size(), [&](std::size_t f) {
      auto& buffers = knn_buffers.local();
      Knn_buffer& knn = buffers.first;
      const Index c = front[f];
      tree.knn_excluding(S[c], c, s.neighbors, knn, buffers.second);
      Vec3 dir, centroid, mean_normal, pocket_offset;
      double pocket_radius = 0.0, pocket_clearance = 0.0;
      const rim_detail::Ring_kind kind =
          rim_detail::classify_ring(S, SN, c, knn, s, ring_buffers.local(), dir, centroid, mean_normal, pocket_offset,
                                    pocket_radius, pocket_clearance);
      if (kind == rim_detail::Ring_kind::none) return;
      const bool pocket = kind == rim_detail::Ring_kind::interior;
      if (pocket) {
        // The pocket's centre: clear of every point (its ring's first: most circles through a noisy
        // ring's gap ends hold a point), then surrounded by its own nearest points (an open
        // border's notch is not).
        const double early_clearance = (s.clearance_ratio - s.max_move_ratio) * s.step;
        if (!fills_pockets || !(pocket_radius >= s.pocket_radius) ||
            !(pocket_radius <= rim_extension_pocket_max_radius_ratio * s.step) ||
            !(pocket_clearance >= early_clearance))
          return;
        const Vec3 centre = S[c] + pocket_offset;
        tree.knn(centre, 1, knn, buffers.second);
        if (knn.empty() || !(std::sqrt(knn[0].squared_distance) >= early_clearance)) return;
        tree.knn(centre, s.neighbors, knn, buffers.second);
        if (!rim_detail::is_surrounded(S, SN, centre, SN[c], knn, s.pocket_max_gap, angle_buffers.local())) return;
        raw[f] = centre;
        dirs[f] = pocket_offset / pocket_radius;
        is_pocket[f] = 1;
        has[f] = 1;
        return;
      }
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
      rim_detail::points_near<ConcurrencyTag>(P, PN, grid_of_p, queries, reach, SP, SPN);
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
        rim_detail::points_near<ConcurrencyTag>(P, PN, grid_of_p, wide_queries, reach, SP, SPN);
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
    std::vector<unsigned> ray_k(queries.size(), 1);  // steps from the rim point (1: the plain candidate)
    std::vector<std::uint8_t> interpolated(queries.size(), 0);
    // Interpolation across the hole for the candidates in [first, queries.size()) still without a
    // surface.
    auto interpolate = [&](std::size_t first) {
      if (!interpolates ||
          std::find(defined.begin() + std::ptrdiff_t(first), defined.end(), std::uint8_t(0)) == defined.end())
        return;
      if (!interpolation_grid_built) {
        interpolation_grid.build(P.data(), P.size(), s.interpolation_reach);
        interpolation_grid_built = true;
      }
      const double min_support = has_wide ? s.wide_support_factor * support : support;
      for_each_index<ConcurrencyTag>(queries.size() - first, [&](std::size_t i) {
        const std::size_t q = first + i;
        if (defined[q]) return;
        Vec3 p, n;
        if (!rim_detail::interpolate_across(P, PN, interpolation_grid, queries[q], SN[front[slot[q]]], min_support, s,
                                            interpolation_buffers.local(), p, n))
          return;
        projected[q] = p;
        projected_normals[q] = n;
        defined[q] = 1;
        interpolated[q] = 1;
      });
    };
    // Tests against the current set, one slot per candidate, for [first, queries.size()): status 1
    // (kept: clearance set), 0 (only the far-side test failed), -1 (failed before).
    std::vector<double> clearance(queries.size(), -1.0);
    std::vector<signed char> status(queries.size(), -1);
    auto test = [&](std::size_t first) {
      for_each_index<ConcurrencyTag>(queries.size() - first, [&](std::size_t i) {
        const std::size_t q = first + i;
        if (!defined[q] || !projected[q].allFinite()) return;
        const double nn = projected_normals[q].norm();
        if (!(nn > 0.0) || !std::isfinite(nn)) return;
        const Index c = front[slot[q]];
        if (!(projected_normals[q].dot(SN[c]) >= cos_normal * nn)) return;
        const double max_move =
            ray_k[q] > 1 ? std::min(s.ray_max_move_ratio, s.max_move_ratio * double(ray_k[q])) : s.max_move_ratio;
        if (!((projected[q] - queries[q]).norm() <= max_move * s.step)) return;
        auto& buffers = knn_buffers.local();
        Knn_buffer& knn = buffers.first;
        tree.knn(projected[q], 1, knn, buffers.second);
        if (knn.empty()) return;
        const double d = std::sqrt(knn[0].squared_distance);
        const Index nearest = knn[0].index;
        if (!(d >= clearance_min)) return;
        if (!blocked.empty() && nearest < P.size() && blocked[nearest]) return;
        status[q] = 0;
        // Last (the costliest test, on the few candidates left): the gap has a far side. An
        // interpolated candidate and a pocket centre have passed a surround test instead, which is
        // stricter.
        if (s.across_neighbors > 0 && !interpolated[q] && !(ray_k[q] == 1 && is_pocket[slot[q]]) &&
            !rim_detail::has_far_side(S, SN, c, dirs[slot[q]], tree, s, knn, buffers.second))
          return;
        status[q] = 1;
        clearance[q] = d;
      });
    };
    interpolate(0);
    test(0);
    // The rays of the first front: from each rim point whose plain candidate passed the tests but
    // perhaps the far-side test (a hole wider than that test sees), candidates k = 2, 3, ... steps
    // along u, until the ray's next position has a point of the set within the early clearance
    // (it has crossed the hole) or leaves the reach; all interpolated.
    if (step == 0 && ray_end > 2) {
      const std::size_t plain = queries.size();
      std::vector<Vec3_array> rays(plain);
      for_each_index<ConcurrencyTag>(plain, [&](std::size_t q) {
        if (status[q] < 0 || is_pocket[slot[q]]) return;
        auto& buffers = knn_buffers.local();
        const std::size_t f = slot[q];
        for (std::size_t k = 2; k < ray_end; ++k) {
          const Vec3 candidate = S[front[f]] + (double(k) * s.step) * dirs[f];
          tree.knn(candidate, 1, buffers.first, buffers.second);
          if (!buffers.first.empty() &&
              std::sqrt(buffers.first[0].squared_distance) < (s.clearance_ratio - s.max_move_ratio) * s.step)
            break;
          rays[q].push_back(candidate);
        }
      });
      for (std::size_t q = 0; q < plain; ++q)
        for (std::size_t j = 0; j < rays[q].size(); ++j) {
          queries.push_back(rays[q][j]);
          slot.push_back(slot[q]);
          ray_k.push_back(unsigned(j + 2));
          projected.push_back(rays[q][j]);
          projected_normals.push_back(Vec3::Zero());
          defined.push_back(0);
          interpolated.push_back(0);
          clearance.push_back(-1.0);
          status.push_back(-1);
        }
      interpolate(plain);
      test(plain);
    }
    std::vector<std::size_t> order;
    for (std::size_t q = 0; q < queries.size(); ++q)
      if (clearance[q] >= 0.0) order.push_back(q);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      if (clearance[a] != clearance[b]) return clearance[a] > clearance[b];
      if (front[slot[a]] != front[slot[b]]) return front[slot[a]] < front[slot[b]];
      return ray_k[a] < ray_k[b];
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
      if (interpolated_points && interpolated[q]) ++*interpolated_points;
      if (pocket_points && ray_k[q] == 1 && is_pocket[slot[q]]) ++*pocket_points;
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
