// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// APSS engine (ALGORITHMS.md section 4, decision 4; thesis section 3.3, Eqs. 3.5-3.10, 3.17):
// the closed-form algebraic sphere fit with normals at one evaluation point, and the projection
// onto the Algebraic Point Set Surface, one query at a time, over a Uniform_grid of oriented points.
// The public functions ICon::fit_algebraic_sphere, ICon::apss_project and ICon::apss_repulse, the
// up-sampling and the driver all call the interfaces of this file.
//
// Fit at an evaluation point q, in the frame centred at q (x = p - q), weights
// w_i = phi(|p_i - q| / h), phi(r) = (1 - r^2)^4 for r < 1 (Eq. 3.9):
//   u_q = 1/2 (sum w x.n - (sum w x).(sum w n) / sum w) / (sum w x.x - |sum w x|^2 / sum w)
//   u_l = (sum w n - 2 u_q sum w x) / sum w
//   u_c = -(u_l . sum w x + u_q sum w x.x) / sum w
// This is the beta -> infinity limit of the corrected least-squares system of Eqs. 3.5-3.8
// (errata E3, E4; test_algebraic_sphere.cpp solves that system as an oracle). The coefficients are
// then Pratt-normalised (|u_l|^2 - 4 u_c u_q = 1), so that s(x) = u_c + u_l.x + u_q |x|^2 is a
// first-order signed distance near the surface, positive on the side the normals point to.
// Degenerate cases (ALGORITHMS.md 4.5): fewer than 3 points of positive weight -> undefined;
// all points coincident, or an imaginary sphere (Pratt norm^2 <= 0) -> the plane through the
// weighted centroid with the weighted mean normal (undefined if that mean vanishes); radius above
// apss_plane_radius_ratio * h -> the plane limit of the sphere itself (u_q = 0).
//
// Projection (ALGORITHMS.md 4.6, the MLS iteration of GG07 / MeshLab): x_0 = q; fit at x_k;
// x_{k+1} = the closed-form projection of q onto that sphere along its gradient,
//   t = -2 s(q) / (|g| (|g| + sqrt(|g|^2 - 4 u_q s(q)))),  g = grad s(q),  x_{k+1} = q + t g
// (cancellation-free, exact orthogonal projection onto a sphere, continuous into the plane
// limit); stop when |x_{k+1} - x_k| < tolerance * h or after max_steps fits. The normal is
// grad s / |grad s| of the last fit at the result.
//
// Everything is relative to h: scale-invariant; the fit frame is centred at the query, so
// coordinate offsets cost no precision (tested at +1e6).
#ifndef ICON_INTERNAL_APSS_ENGINE_H
#define ICON_INTERNAL_APSS_ENGINE_H

#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/spacing.h>
#include <Iterative_consolidation/internal/thread_buffers.h>
#include <Iterative_consolidation/internal/types.h>

#include <CGAL/tags.h>

#ifdef CGAL_LINKED_WITH_TBB
#include <tbb/parallel_sort.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <vector>

namespace ICon {

/// \ingroup PkgIconRef
/// What an algebraic sphere fit produced (ALGORITHMS.md section 4.5).
enum class Algebraic_sphere_status {
  /// No surface: fewer than 3 points of positive weight within h, or a vanishing mean normal where
  /// the plane fallback was needed. Projections leave points where they are.
  UNDEFINED,
  /// A plane: the plane limit of a sphere of radius above 5e5 h, or the fallback plane (weighted
  /// centroid, weighted mean normal) of coincident points or of an imaginary sphere.
  PLANE,
  /// A proper sphere: centre and radius are defined.
  SPHERE
};

namespace internal {

/// Below this many points of positive weight no sphere is fitted (Ponca's UNDEFINED; ALGORITHMS 4.5).
constexpr std::size_t apss_min_fit_points = 3;
/// A fitted sphere whose radius exceeds this many h is its plane limit (ALGORITHMS.md 4.5: scale-aware
/// |u_q| h < 1e-6 after the Pratt normalisation, i.e. R = 1 / (2 |u_q|) > 5e5 h): over the support h
/// the sphere and its tangent plane differ by h^2 / (2R) < 1e-6 h.
constexpr double apss_plane_radius_ratio = 5e5;
/// The positional variance sum w |x - xbar|^2 is treated as zero (all points coincident) below this
/// fraction of max(sum w x.x, |sum w x|^2 / sum w): 64 ulps of the two terms it is the difference of.
constexpr double apss_coincident_variance_ratio = 64.0 * std::numeric_limits<double>::epsilon();
/// The weighted mean normal of the fallback plane vanishes when |sum w n| <= this * sum w (unit
/// normals): the normals cancel to a millionth of a consistent neighbourhood's.
constexpr double apss_vanishing_normal_ratio = 1e-6;
/// Default tolerance of the projection iteration, relative to h (h = 2 L_avg by default, so 5e-4
/// L_avg). Measured on the 200k-point noisy sphere of bench_apss (noise 0.07 h): 2.67 fits per
/// projection on average and the same mean distance to the sphere (4.28e-4) as with 1e-4 (3.38 fits)
/// or 1e-2 (1.90 fits); 1e-3 keeps the last move 1/70 of the noise, at 15% less time than 1e-4.
constexpr double apss_default_projection_tolerance = 1e-3;
/// The projection gathers the ball of radius (1 + apss_gather_margin) h once and fits from that
/// buffer while the estimate stays within apss_gather_margin h of the gather centre (re-gathering
/// otherwise): every fit sees exactly the points a fresh ball query would give, in the same order
/// (increasing stored index), so the bits do not change. The grid's cells are that radius. With
/// 0.1 the buffer holds 1.21x the ball's points. Measured on the 200k-point noisy sphere (default h,
/// 1 thread, min of 5 interleaved runs on a loaded machine): margin 0 (a grid query per fit)
/// 214k projections/s, 0.1: 227k/s, 0.25: 189k/s, 0.4: 171k/s (the larger buffers cost more in the
/// sums than the saved queries).
constexpr double apss_gather_margin = 0.1;
/// Default maximum number of fits of one projection (MeshLab's APSS uses 10-20 iterations): reached
/// only by queries that oscillate between two fits (an undersampled thin feature).
constexpr unsigned apss_default_max_projection_steps = 16;

/// The APSS weight phi(r / h) = (1 - r^2 / h^2)^4 for r < h, 0 beyond (thesis Eq. 3.9), from the
/// squared distance and 1 / h^2.
inline double apss_weight(double squared_distance, double inv_h2) {
  const double t = 1.0 - squared_distance * inv_h2;
  if (!(t > 0.0)) return 0.0;
  const double t2 = t * t;
  return t2 * t2;
}

/// \brief An algebraic sphere s(x) = u_c + u_l.(x - basis) + u_q |x - basis|^2, Pratt-normalised.
///
/// Never holds a NaN: `undefined` has all coefficients 0 and projects nothing; `plane` has u_q = 0
/// and |u_l| = 1. All operations are exact for a sphere up to rounding, in the frame of `basis`.
struct Sphere_fit {
  Algebraic_sphere_status status = Algebraic_sphere_status::UNDEFINED;
  Vec3 basis = Vec3::Zero();  ///< the evaluation point the coefficients are relative to
  double uc = 0.0;
  Vec3 ul = Vec3::Zero();
  double uq = 0.0;
  std::size_t neighbors = 0;  ///< points of positive weight in the fit

  bool is_defined() const { return status != Algebraic_sphere_status::UNDEFINED; }
  bool is_sphere() const { return status == Algebraic_sphere_status::SPHERE; }
  bool is_plane() const { return status == Algebraic_sphere_status::PLANE; }

  /// s(p), a first-order signed distance near the surface (positive on the normals' side).
  double value(const Vec3& p) const {
    const Vec3 x = p - basis;
    return uc + ul.dot(x) + uq * x.squaredNorm();
  }
  /// grad s(p) = u_l + 2 u_q (p - basis); unit on the surface of a Pratt-normalised sphere.
  Vec3 gradient(const Vec3& p) const { return ul + (2.0 * uq) * (p - basis); }
  /// Centre (sphere only; the basis point otherwise).
  Vec3 center() const { return is_sphere() ? Vec3(basis - ul / (2.0 * uq)) : basis; }
  /// Radius 1 / (2 |u_q|) (sphere only; 0 otherwise).
  double radius() const { return is_sphere() ? 1.0 / (2.0 * std::abs(uq)) : 0.0; }
  /// Unit normal grad s / |grad s| at p (zero when undefined or at the centre).
  Vec3 normal(const Vec3& p) const {
    const Vec3 g = gradient(p);
    const double l = g.norm();
    return l > 0.0 ? Vec3(g / l) : Vec3::Zero();
  }
  /// Orthogonal projection of p onto the sphere / plane along its gradient (ALGORITHMS.md 4.6,
  /// cancellation-free; |g|^2 - 4 u_q s = the Pratt norm^2 = 1 identically, kept general for
  /// rounding). Undefined fits and the centre itself return p.
  Vec3 project(const Vec3& p) const {
    if (!is_defined()) return p;
    const Vec3 g = gradient(p);
    const double g2 = g.squaredNorm();
    if (!(g2 > 0.0)) return p;
    const double gn = std::sqrt(g2);
    const double s = value(p);
    const double disc = std::max(0.0, g2 - 4.0 * uq * s);
    const double t = -2.0 * s / (gn * (gn + std::sqrt(disc)));
    return p + t * g;
  }
};

/// Weighted sums of a fit, accumulated in the frame of the evaluation point.
struct Sphere_sums {
  double w = 0.0, pn = 0.0, pp = 0.0;
  double px = 0.0, py = 0.0, pz = 0.0;
  double nx = 0.0, ny = 0.0, nz = 0.0;
  std::size_t count = 0;

  /// Adds a point at x = p - basis with unit normal n and weight w > 0.
  void add(double x, double y, double z, double ax, double ay, double az, double weight) {
    w += weight;
    px += weight * x;
    py += weight * y;
    pz += weight * z;
    nx += weight * ax;
    ny += weight * ay;
    nz += weight * az;
    pn += weight * (x * ax + y * ay + z * az);
    pp += weight * (x * x + y * y + z * z);
    ++count;
  }
};

/// The plane through the weighted centroid with the weighted mean normal (ALGORITHMS.md 4.5), or
/// undefined when the normals cancel.
inline Sphere_fit fallback_plane(const Sphere_sums& S, const Vec3& basis) {
  Sphere_fit f;
  f.basis = basis;
  f.neighbors = S.count;
  const Vec3 sn(S.nx, S.ny, S.nz);
  const double l = sn.norm();
  if (!(l > apss_vanishing_normal_ratio * S.w)) return f;  // undefined
  f.status = Algebraic_sphere_status::PLANE;
  f.ul = sn / l;
  f.uc = -f.ul.dot(Vec3(S.px, S.py, S.pz)) / S.w;
  f.uq = 0.0;
  return f;
}

/// The closed-form fit from its sums (see the file comment); `h` decides the plane limit.
inline Sphere_fit solve_sphere(const Sphere_sums& S, const Vec3& basis, double h) {
  Sphere_fit f;
  f.basis = basis;
  f.neighbors = S.count;
  if (S.count < apss_min_fit_points || !(S.w > 0.0)) return f;  // undefined
  const Vec3 sp(S.px, S.py, S.pz), sn(S.nx, S.ny, S.nz);
  const double inv_w = 1.0 / S.w;
  const double spp_mean = sp.squaredNorm() * inv_w;
  const double den = S.pp - spp_mean;
  if (!(den > apss_coincident_variance_ratio * std::max(S.pp, spp_mean))) return fallback_plane(S, basis);
  const double num = S.pn - sp.dot(sn) * inv_w;
  const double uq = 0.5 * num / den;
  const Vec3 ul = (sn - (2.0 * uq) * sp) * inv_w;
  const double uc = -(ul.dot(sp) + uq * S.pp) * inv_w;
  const double pratt2 = ul.squaredNorm() - 4.0 * uc * uq;
  if (!(pratt2 > 0.0) || !std::isfinite(pratt2)) return fallback_plane(S, basis);  // imaginary sphere
  const double inv_norm = 1.0 / std::sqrt(pratt2);
  f.uc = uc * inv_norm;
  f.ul = ul * inv_norm;
  f.uq = uq * inv_norm;
  if (std::abs(f.uq) * h * (2.0 * apss_plane_radius_ratio) < 1.0) {
    // Plane limit (R > 5e5 h): u_q = 0, the remaining linear part renormalised.
    const double l = f.ul.norm();
    if (!(l > 0.0)) return fallback_plane(S, basis);
    f.uq = 0.0;
    f.uc /= l;
    f.ul /= l;
    f.status = Algebraic_sphere_status::PLANE;
  } else {
    f.status = Algebraic_sphere_status::SPHERE;
  }
  return f;
}

/// Fit at `q` from explicit oriented points (unit normals), for the single-query public function
/// and for tests: every point with |p - q| < h enters with weight phi.
inline Sphere_fit fit_sphere_on_points(const Vec3& q, const Vec3* points, const Vec3* normals, std::size_t n,
                                       double h) {
  Sphere_sums S;
  const double inv_h2 = 1.0 / (h * h);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 x = points[i] - q;
    const double w = apss_weight(x.squaredNorm(), inv_h2);
    if (w > 0.0) S.add(x.x(), x.y(), x.z(), normals[i].x(), normals[i].y(), normals[i].z(), w);
  }
  return solve_sphere(S, q, h);
}

/// Result of one projection.
struct Apss_projection {
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::Zero();  ///< unit, from the last fit's gradient; zero when undefined
  unsigned fits = 0;           ///< fits computed
  bool defined = false;        ///< false: no surface near the query (point returned unchanged)
  bool converged = false;      ///< the last move was below the tolerance
};

/// Settings of a projection.
struct Apss_projection_settings {
  double tolerance = apss_default_projection_tolerance;    ///< relative to h
  unsigned max_steps = apss_default_max_projection_steps;  ///< >= 1
};

/// Per-thread gather and kNN buffers (internal/thread_buffers.h).
using Apss_thread_buffers = Per_thread<Ball_buffer>;
using Apss_knn_buffers = Per_thread<Knn_buffer>;

/// \brief The oriented point set that defines an APSS, indexed for fits of support h.
///
/// Points are stored in grid cell order, and within a cell in a canonical order (lexicographic in
/// position, then normal), so that the order of every fit's sums, hence every result bit, is
/// independent of the order the caller gave the points in; `stored_index(i)` maps a caller index
/// to its slot.
/// Normals are normalised on build (the callers refuse zero normals). Thread-safe once built.
class Apss_surface {
 public:
  /// Copies `points` and `normals` (same size, finite, non-zero normals) and builds the grid of
  /// cells (1 + margin) h; h > 0. Sorts and copies in parallel with a parallel tag (same result).
  /// `margin`: the gather margin (apss_gather_margin; 0 gathers at every fit), for measurements.
  template <typename ConcurrencyTag = CGAL::Sequential_tag>
  void build(const Vec3_array& points, const Vec3_array& normals, double h, double margin = apss_gather_margin) {
    h_ = h;
    margin_ = margin;
    inv_h2_ = 1.0 / (h * h);
    const std::size_t n = points.size();
    // A total order (position, normal, then index: only identical oriented points, interchangeable
    // in every sum, are ordered by index), so any sort gives the same result.
    auto less = [&](Index a, Index b) {
      const double* pa = points[a].data();
      const double* pb = points[b].data();
      for (int k = 0; k < 3; ++k)
        if (pa[k] != pb[k]) return pa[k] < pb[k];
      const double* na = normals[a].data();
      const double* nb = normals[b].data();
      for (int k = 0; k < 3; ++k)
        if (na[k] != nb[k]) return na[k] < nb[k];
      return a < b;
    };
    // Stored order: grid cell order, canonical (`less`) within a cell, so that a fit reads memory
    // row by row and its sums do not depend on the caller's order. A dense grid numbers its cells
    // by position, whatever the points' order: its cells of the caller's points, each sorted by
    // `less`, are that order. (A global sort followed by a gather, as a hashed grid needs, took
    // 0.35 s per build on the 1M bench scan, 20x its 200k time: random reads out of cache; this
    // way 0.18 s.)
    gather_radius_ = (1.0 + margin_) * h;
    grid_.build(points.data(), n, gather_radius_);
    if (!grid_.is_hashed()) {
      original_ = grid_.indices_in_cell_order();
      const std::vector<Index>& offsets = grid_.cell_offsets();
      for_each_index<ConcurrencyTag>(
          grid_.cell_count(),
          [&](std::size_t c) {
            if (offsets[c + 1] - offsets[c] > 1)
              std::sort(original_.begin() + offsets[c], original_.begin() + offsets[c + 1], less);
          },
          4096);
    } else {
      // Hashed cells are numbered in the order of their first point: sort globally first, so that
      // the cells' numbering (the order of a scan of all non-empty cells) is canonical too, and
      // rebuild (the grid of the caller's order, built above, only told which case this is).
      std::vector<Index> order(n);
      std::iota(order.begin(), order.end(), Index(0));
#ifdef CGAL_LINKED_WITH_TBB
      if constexpr (is_parallel<ConcurrencyTag>())
        tbb::parallel_sort(order.begin(), order.end(), less);
      else
        std::sort(order.begin(), order.end(), less);
#else
      std::sort(order.begin(), order.end(), less);
#endif
      Vec3_array canonical(n);
      for (std::size_t k = 0; k < n; ++k) canonical[k] = points[order[k]];
      grid_.build(canonical.data(), n, gather_radius_);
      const auto& cells = grid_.indices_in_cell_order();
      original_.resize(n);
      for (std::size_t k = 0; k < n; ++k) original_[k] = order[cells[k]];
    }
    stored_.resize(n);
    points_.resize(n);
    normals_.resize(n);
    for_each_index<ConcurrencyTag>(
        n,
        [&](std::size_t k) {  // a permutation: each slot written once
          stored_[original_[k]] = Index(k);
          points_[k] = points[original_[k]];
          const Vec3& nn = normals[original_[k]];
          const double l = nn.norm();
          normals_[k] = l > 0.0 ? Vec3(nn / l) : Vec3::Zero();
        },
        4096);
    grid_.build(points_.data(), n, gather_radius_);  // grid index == stored index now
  }

  double support() const {
    return h_;
  }
  std::size_t size() const {
    return points_.size();
  }
  const Vec3_array& points() const {
    return points_;
  }  ///< stored order
  const Vec3_array& normals() const {
    return normals_;
  }  ///< stored order, unit
  const Uniform_grid& grid() const {
    return grid_;
  }
  Index stored_index(std::size_t original) const {
    return stored_[original];
  }
  Index original_index(std::size_t stored) const {
    return original_[stored];
  }

  /// Gathers the ball of radius h at q into buf (stored indices).
  void gather(const Vec3& q, Ball_buffer& buf) const {
    grid_.gather_in_ball(q, h_, Uniform_grid::no_index, 0.0, buf);
  }

  /// The fit at q on a ball already gathered at q into buf (any gather radius >= h: the distances
  /// are recomputed, points at h or beyond get weight 0).
  Sphere_fit fit_gathered(const Vec3& q, const Ball_buffer& buf) const {
    return fit_from_buffer(q, buf);
  }

  /// The fit at q (gathers into buf).
  Sphere_fit fit(const Vec3& q, Ball_buffer& buf) const {
    gather(q, buf);
    return fit_gathered(q, buf);
  }

  /// Gathers the ball of radius (1 + apss_gather_margin) h at c into buf: fit_from_buffer() is then
  /// exact for any evaluation point within apss_gather_margin h of c.
  void gather_wide(const Vec3& c, Ball_buffer& buf) const {
    grid_.gather_in_ball(c, gather_radius_, Uniform_grid::no_index, 0.0, buf);
  }

  /// The fit at q from the points of a wide gather (see gather_wide), distances recomputed.
  /// Branch-free (a weight-0 term adds +-0), two points at a time in Eigen::Array2d lanes (SSE2
  /// on x86-64: the sums of the even and of the odd buffer entries, added at the end; a fixed
  /// order, so the bits still depend only on the buffer). Measured on the 200k-point noisy sphere,
  /// 1 thread, min of 7: scalar accumulators 214k projections/s, two lanes 288k/s, four lanes
  /// (Array4d) 250k/s; the scalar loop behind a branch with Sphere_sums::add was slower still.
  Sphere_fit fit_from_buffer(const Vec3& q, const Ball_buffer& buf) const {
    using A2 = Eigen::Array2d;
    const Index* ids = buf.indices();
    const double* P = points_.data()->data();
    const double* N = normals_.data()->data();
    const A2 qx = A2::Constant(q.x()), qy = A2::Constant(q.y()), qz = A2::Constant(q.z());
    const A2 inv_h2 = A2::Constant(inv_h2_), one = A2::Ones(), zero = A2::Zero();
    A2 sw = zero, spn = zero, spp = zero, spx = zero, spy = zero, spz = zero, snx = zero, sny = zero, snz = zero;
    std::size_t count = 0;
    const std::size_t n = buf.size();
    auto body = [&](const A2& px, const A2& py, const A2& pz, const A2& nx, const A2& ny, const A2& nz,
                    const A2& mask) {
      const A2 dx = px - qx, dy = py - qy, dz = pz - qz;
      const A2 d2 = dx * dx + dy * dy + dz * dz;
      const A2 t = (one - d2 * inv_h2).max(zero);
      const A2 t2 = t * t;
      const A2 w = t2 * t2 * mask;
      sw += w;
      spx += w * dx;
      spy += w * dy;
      spz += w * dz;
      snx += w * nx;
      sny += w * ny;
      snz += w * nz;
      spn += w * (dx * nx + dy * ny + dz * nz);
      spp += w * d2;
      count += std::size_t(w[0] > 0.0) + std::size_t(w[1] > 0.0);
    };
    std::size_t e = 0;
    for (; e + 1 < n; e += 2) {
      const std::size_t j0 = 3 * std::size_t(ids[e]), j1 = 3 * std::size_t(ids[e + 1]);
      body(A2(P[j0], P[j1]), A2(P[j0 + 1], P[j1 + 1]), A2(P[j0 + 2], P[j1 + 2]), A2(N[j0], N[j1]),
           A2(N[j0 + 1], N[j1 + 1]), A2(N[j0 + 2], N[j1 + 2]), one);
    }
    if (e < n) {
      const std::size_t j0 = 3 * std::size_t(ids[e]);
      body(A2(P[j0], q.x()), A2(P[j0 + 1], q.y()), A2(P[j0 + 2], q.z()), A2(N[j0], 0.0), A2(N[j0 + 1], 0.0),
           A2(N[j0 + 2], 0.0), A2(1.0, 0.0));
    }
    Sphere_sums S;
    S.w = sw[0] + sw[1];
    S.pn = spn[0] + spn[1];
    S.pp = spp[0] + spp[1];
    S.px = spx[0] + spx[1];
    S.py = spy[0] + spy[1];
    S.pz = spz[0] + spz[1];
    S.nx = snx[0] + snx[1];
    S.ny = sny[0] + sny[1];
    S.nz = snz[0] + snz[1];
    S.count = count;
    return solve_sphere(S, q, h_);
  }

  /// Projects q onto the APSS (see the file comment).
  Apss_projection project(const Vec3& q, const Apss_projection_settings& s, Ball_buffer& buf) const {
    Apss_projection r;
    r.point = q;
    const double tol2 = (s.tolerance * h_) * (s.tolerance * h_);
    const double margin2 = (margin_ * h_) * (margin_ * h_);
    Vec3 x = q;
    Vec3 centre = q;
    gather_wide(centre, buf);
    Sphere_fit f;
    for (unsigned k = 0; k < s.max_steps; ++k) {
      if (k > 0 && (x - centre).squaredNorm() >= margin2) {
        centre = x;
        gather_wide(centre, buf);
      }
      f = fit_from_buffer(x, buf);
      ++r.fits;
      if (!f.is_defined()) break;
      r.defined = true;
      const Vec3 next = f.project(q);
      const double move2 = (next - x).squaredNorm();
      x = next;
      r.point = x;
      r.normal = f.normal(x);
      if (move2 < tol2) {
        r.converged = true;
        break;
      }
    }
    return r;
  }

  /// The projection steps of T-3.17 (erratum E6): `steps` times, refit at x and project x itself
  /// onto that fit. Stops early when a fit is undefined. Returns the last fit (undefined if none).
  Sphere_fit project_steps(Vec3& x, unsigned steps, Ball_buffer& buf) const {
    Sphere_fit f;
    const double margin2 = (margin_ * h_) * (margin_ * h_);
    Vec3 centre = x;
    gather_wide(centre, buf);
    for (unsigned k = 0; k < steps; ++k) {
      if (k > 0 && (x - centre).squaredNorm() >= margin2) {
        centre = x;
        gather_wide(centre, buf);
      }
      Sphere_fit g = fit_from_buffer(x, buf);
      if (!g.is_defined()) break;
      f = g;
      x = f.project(x);
    }
    return f;
  }

 private:
  double h_ = 0.0, inv_h2_ = 0.0, gather_radius_ = 0.0, margin_ = apss_gather_margin;
  Vec3_array points_, normals_;
  std::vector<Index> original_, stored_;
  Uniform_grid grid_;
};

/// At most this many points are the queries of the default-support estimate L_avg (below): the
/// mean of 16384 per-point spacings is within 0.2% of the mean over all points (per-point spacings
/// of a surface sampling vary by about 20%: 0.2 / sqrt(16384)), and the estimate of a 200k-point
/// set costs 1/12 of the full pass (the full pass took longer than the projection it serves).
constexpr std::size_t apss_spacing_samples = 16384;

/// Lexicographic order of the points (ties by index): the canonical order of the APSS operators.
/// Sorts (coordinates, index) records, in parallel with a parallel tag (the order is total: the
/// same permutation either way; the 200k bench scan: 13.7 ms for the indices sorted on one thread,
/// 12.0 ms for the records, 6.2 ms on two threads; benchmarks.md, session 22).
template <typename ConcurrencyTag>
std::vector<Index> lexicographic_order(const Vec3_array& points) {
  struct Key {
    double x, y, z;
    Index i;
  };
  std::vector<Key> keys(points.size());
  for_each_index<ConcurrencyTag>(points.size(), [&](std::size_t i) {
    keys[i] = Key{points[i].x(), points[i].y(), points[i].z(), Index(i)};
  });
  sort_range<ConcurrencyTag>(keys.begin(), keys.end(), [](const Key& a, const Key& b) {
    if (a.x != b.x) return a.x < b.x;
    if (a.y != b.y) return a.y < b.y;
    if (a.z != b.z) return a.z < b.z;
    return a.i < b.i;
  });
  std::vector<Index> order(points.size());
  for (std::size_t k = 0; k < keys.size(); ++k) order[k] = keys[k].i;
  return order;
}

/// L_avg = mean distance from a point to its k nearest other points (spacing.h), estimated on at
/// most apss_spacing_samples query points taken evenly in lexicographic order (neighbours among
/// all points), the per-point values summed in increasing order: the same bits for any order of
/// the points (the APSS operators promise order-independent results, and h = 2 L_avg feeds every
/// weight). Duplicated points are at distance 0, as in mean_knn_spacing.
/// `tree`: a kd-tree of `points` when the caller has one (any index of the same points gives the
/// same distances), else null (one is built).
template <typename ConcurrencyTag>
double order_independent_mean_knn_spacing(const Vec3_array& points, std::size_t k, const Kd_tree* tree = nullptr) {
  const std::size_t n = points.size();
  if (n < 2) return 0.0;
  Kd_tree own_tree;
  if (!tree) {
    own_tree.build<ConcurrencyTag>(points.data(), n);
    tree = &own_tree;
  }
  // Every point is a query when there are at most apss_spacing_samples: their order then does not
  // matter (the values are sorted before they are summed).
  const std::vector<Index> order =
      n > apss_spacing_samples ? lexicographic_order<ConcurrencyTag>(points) : std::vector<Index>();
  const std::size_t samples = std::min(n, apss_spacing_samples);
  std::vector<double> s(samples, 0.0);
  Apss_knn_buffers buffers;
  for_each_index<ConcurrencyTag>(
      samples,
      [&](std::size_t j) {
        const std::size_t i = order.empty() ? j : order[(j * n) / samples];
        Knn_buffer& buf = buffers.local();
        tree->knn_excluding(points[i], Index(i), k, buf);
        double sum = 0.0;
        for (const Neighbor& nb : buf) sum += std::sqrt(nb.squared_distance);
        s[j] = buf.empty() ? 0.0 : sum / double(buf.size());
      },
      64);
  std::sort(s.begin(), s.end());
  return deterministic_sum<ConcurrencyTag, double>(s.size(), [&](std::size_t i) { return s[i]; }) / double(s.size());
}

/// Projects every query onto `surface` (independent queries, one slot each: any order, any thread
/// count gives the same bits), writing points, normals and `defined` (0: no surface near the
/// query, left unchanged with a zero normal). Queries are visited in the cell order of a grid of
/// cell h over them (neighbouring queries share cache), in chunks of progress_chunk of them;
/// `report(fraction)` is called from the calling thread after each chunk and a false return stops
/// (the function then returns false; the outputs are partial).
constexpr std::size_t apss_progress_chunk = std::size_t(1) << 16;
template <typename ConcurrencyTag, typename Report>
bool apss_project_all(const Apss_surface& surface, const Vec3_array& queries, const Apss_projection_settings& s,
                      Vec3_array& points_out, Vec3_array& normals_out, std::vector<std::uint8_t>& defined,
                      Report&& report) {
  const std::size_t n = queries.size();
  points_out.resize(n);
  normals_out.resize(n);
  defined.assign(n, 0);
  Uniform_grid order_grid(queries.data(), n, surface.support());
  const std::vector<Index>& order = order_grid.indices_in_cell_order();
  Apss_thread_buffers buffers;
  for (std::size_t first = 0; first < n; first += apss_progress_chunk) {
    const std::size_t last = std::min(n, first + apss_progress_chunk);
    for_each_index<ConcurrencyTag>(
        last - first,
        [&](std::size_t k) {
          const std::size_t i = order[first + k];
          const Apss_projection r = surface.project(queries[i], s, buffers.local());
          points_out[i] = r.point;
          normals_out[i] = r.normal;
          defined[i] = r.defined ? 1 : 0;
        },
        64);
    if (!report(double(last) / double(n))) return false;
  }
  return true;
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_APSS_ENGINE_H
