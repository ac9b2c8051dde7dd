// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The APSS-based repulsion engine (thesis section 3.3, Eqs. 3.11-3.17 with errata E1, E5, E6;
// ALGORITHMS.md section 4.7, decision 4). The public ICon::apss_repulse and the driver call
// apss_repulse_particles().
//
// One pass, Jacobi on a frozen snapshot X^ of the particles (positions and normals, statics
// included): for each alive particle x_i,
//   fit u at x_i from the snapshot points within h (x_i itself included; apss_engine.h);
//   l  = mu sum_{p != i} (x_i - x^_p) w_p rho_p / sum w_p rho_p,
//        rho_p = theta(r) / max(r, wlop_repulsion_min_distance_ratio h), theta(r) = exp(-16 r^2/h^2),
//        w_p = 1 + sum_{q != p} theta(|x^_p - x^_q|) over the ball h/2 (WLOP's particle density,
//        statics included), terms with r < wlop_coincident_ratio h skipped        (T-3.11, E1)
//   l' = l - (l.n_i) n_i                                                          (T-3.12)
//   sphere:  a = x_i - c, axis = a x l' / |a x l'|,
//            angle = min(kappa |l'| / |a|, kappa L_avg / |a|, pi/4)              (T-3.13, 3.14, 3.16, E5)
//            x_i <- c + Rot(axis, angle) a  (Rodrigues; a positive angle moves along l')  (T-3.15)
//   plane:   x_i <- x_i + kappa min(|l'|, L_avg) l' / |l'|   (the exact limit of the rotation as R -> inf)
//   undefined (fewer than 3 particles within h): x_i stays
//   then apss_repulsion_projection_steps times: refit at x_i, project x_i onto the fit (T-3.17, E6);
//   the particle's normal for the next pass is the unit gradient of the last fit at x_i (the
//   snapshot must pair each position with a normal that belongs to it: keeping the old normal of
//   a moved particle tilts the next fits, measured as a drift of 0.003 off a unit sphere after 10
//   passes).
// After all passes the alive particles' normals are re-estimated (Algorithm 2, ALGORITHMS.md 2.4):
// PCA among the particles (k = 20), sign from a reference point set when one is given (the driver
// gives P) else from the particle's previous normal, then one OAPCA pass; statics keep theirs.
//
// Every per-particle result goes to its own slot; the snapshot surface stores the particles in a
// canonical order (Apss_surface), so the result is bit-identical for any ConcurrencyTag, thread
// count and input order.
#ifndef ICON_INTERNAL_APSS_REPULSION_ENGINE_H
#define ICON_INTERNAL_APSS_REPULSION_ENGINE_H

#include <Iterative_consolidation/internal/apss_engine.h>
#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/kernels.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/normal_estimation.h>
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/spatial_order.h>
#include <Iterative_consolidation/internal/types.h>
#include <Iterative_consolidation/internal/wlop_engine.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace ICon {
namespace internal {

/// Default angle factor kappa of Eq. 3.14/3.16: 1/(2 pi), the thesis' value (erratum E5: it turns
/// an arc length into turns; kept as an explicit damping constant, ALGORITHMS.md decision 4).
constexpr double apss_default_angle_factor = 0.15915494309189533577;  // 1 / (2 pi)
/// The rotation angle is capped at pi/4 (Eq. 3.16).
constexpr double apss_max_rotation_angle = 0.78539816339744830962;
/// Default number of repulsion passes (thesis Fig. 3.5 applies the step twice; ALGORITHMS.md 4.7).
constexpr unsigned apss_default_repulsion_passes = 2;
/// Projection steps after the tangential move ("apply the projection three times", Eq. 3.17).
constexpr unsigned apss_repulsion_projection_steps = 3;
/// |a x l'| below this fraction of |a| |l'| gives no rotation axis (l' along the radius, which the
/// tangential projection excludes up to rounding): the particle only gets projected.
constexpr double apss_parallel_ratio = 1e-12;

/// Settings of apss_repulse_particles().
struct Apss_repulsion_settings {
  double h = 0.0;                                           ///< APSS support and WLOP theta support, > 0
  double l_avg = 0.0;                                       ///< L_avg of the clamp (Eq. 3.16), > 0
  double repulsion_weight = wlop_default_repulsion_weight;  ///< mu (T-3.11)
  double angle_factor = apss_default_angle_factor;          ///< kappa
  unsigned passes = apss_default_repulsion_passes;
  unsigned projection_steps = apss_repulsion_projection_steps;
  std::size_t normal_neighbors = wlop_normal_neighbors;        ///< k of the particle PCA (20)
  std::size_t reference_neighbors = wlop_reference_neighbors;  ///< k_ref of Algorithm 2 (18)
};

/// Optional reference point set of the normal orientation (Algorithm 2): its unit normals and a
/// Kd_tree built on its points.
struct Apss_orientation_reference {
  const Vec3_array* normals = nullptr;
  const Kd_tree* tree = nullptr;
};

/// Rotates a about the unit axis k (k . a = 0 up to rounding) by angle (Rodrigues).
inline Vec3 rotate_about(const Vec3& a, const Vec3& k, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return a * c + k.cross(a) * s + k * (k.dot(a) * (1.0 - c));
}

/// One particle's move of a pass (see the file comment). `buf` is gathered at x by the caller.
/// Returns the new position; `n_out` receives the unit gradient of the last projection's fit there
/// (the particle's normal for the next pass), or n_i when no fit was defined.
inline Vec3 apss_repulsion_move(const Apss_surface& surface, const std::vector<double>& density, Index self_stored,
                                const Vec3& x, const Vec3& n_i, const Apss_repulsion_settings& s, Ball_buffer& buf,
                                Vec3& n_out) {
  const double h = s.h;
  const Sphere_fit f = surface.fit_gathered(x, buf);
  // l: WLOP repulsion over the snapshot (ball h: theta(h) = e^-16, every term the thesis sums).
  const double c_theta = theta_coefficient(h);
  const double r_min = wlop_repulsion_min_distance_ratio * h;
  const double skip2 = (wlop_coincident_ratio * h) * (wlop_coincident_ratio * h);
  const Vec3_array& P = surface.points();
  Vec3 l = Vec3::Zero();
  double b_sum = 0.0;
  for (std::size_t e = 0; e < buf.size(); ++e) {
    const Index q = buf.indices()[e];
    const double d2 = buf.squared_distances()[e];
    if (q == self_stored || d2 < skip2) continue;
    const double b = density[q] * std::exp(c_theta * d2) / std::max(std::sqrt(d2), r_min);
    b_sum += b;
    l += (x - P[q]) * b;
  }
  Vec3 y = x;
  if (b_sum > 0.0 && f.is_defined()) {
    l *= s.repulsion_weight / b_sum;
    const Vec3 lt = l - l.dot(n_i) * n_i;  // T-3.12 (n_i unit)
    const double lt_norm = lt.norm();
    if (lt_norm > 0.0) {
      if (f.is_sphere()) {
        const Vec3 c = f.center();
        const Vec3 a = x - c;
        const double a_norm = a.norm();
        const Vec3 axis = a.cross(lt);
        const double axis_norm = axis.norm();
        if (a_norm > 0.0 && axis_norm > apss_parallel_ratio * a_norm * lt_norm) {
          const double angle =
              std::min({s.angle_factor * lt_norm / a_norm, s.angle_factor * s.l_avg / a_norm, apss_max_rotation_angle});
          y = c + rotate_about(a, axis / axis_norm, angle);
        }
      } else {
        y = x + (s.angle_factor * std::min(lt_norm, s.l_avg) / lt_norm) * lt;
      }
    }
  }
  const Sphere_fit last = surface.project_steps(y, s.projection_steps, buf);
  n_out = n_i;
  if (last.is_defined()) {
    const Vec3 g = last.normal(y);
    if (g.squaredNorm() > 0.0) n_out = g;
  }
  return y;
}

/// Re-estimates the normals of the alive particles by Algorithm 2 (see the file comment).
template <typename ConcurrencyTag>
void apss_repulsion_normals(const Vec3_array& particles, Vec3_array& normals,
                            const std::vector<std::uint8_t>& is_static, const Apss_repulsion_settings& s,
                            const Apss_orientation_reference& ref) {
  const std::size_t n = particles.size();
  Kd_tree tree;
  tree.build<ConcurrencyTag>(particles.data(), n);
  const std::vector<Index> order = spatial_order<ConcurrencyTag>(particles);
  Vec3_array fresh(n);
  Neighbor_lists lists;
  lists.stride = std::min(s.normal_neighbors + 1, n);
  lists.index.resize(n * lists.stride);
  pca_normals_in_range<ConcurrencyTag>(particles, tree, s.normal_neighbors, fresh, order, 0, n, nullptr, &lists);
  if (ref.normals && ref.tree) {
    orient_from_reference_in_order<ConcurrencyTag>(particles, fresh, *ref.normals, *ref.tree, s.reference_neighbors,
                                                   s.h, order);
  } else {
    for_each_index<ConcurrencyTag>(n, [&](std::size_t i) {
      if (fresh[i].dot(normals[i]) < 0.0) fresh[i] = -fresh[i];
    });
  }
  Vec3_array oapca(n);
  orientation_aware_pca_normals_on_lists<ConcurrencyTag>(particles, lists, fresh, oapca, order);
  for (std::size_t i = 0; i < n; ++i)
    if (is_static.empty() || !is_static[i]) normals[i] = oapca[i];
}

/// \brief `s.passes` APSS repulsion passes over `particles` (unit or non-zero `normals`, same size),
/// then the normal re-estimation. `is_static` (empty: all alive) flags particles that do not move
/// (and keep their normals) but take part in the fits and sums. `progress` is reported after each
/// pass and after the normals; a cancel returns false and leaves both arrays unchanged.
/// Preconditions (checked by the callers): s.h > 0, s.l_avg > 0, mu >= 0, kappa >= 0, finite input.
template <typename ConcurrencyTag>
bool apss_repulse_particles(Vec3_array& particles, Vec3_array& normals, const std::vector<std::uint8_t>& is_static,
                            const Apss_repulsion_settings& s, const Apss_orientation_reference& ref,
                            Progress& progress) {
  const std::size_t m = particles.size();
  if (s.passes == 0) return progress.report(1.0);
  Vec3_array cur = particles, next = particles;
  Vec3_array cur_normals(m);
  for (std::size_t i = 0; i < m; ++i) {
    const double l = normals[i].norm();
    cur_normals[i] = l > 0.0 ? Vec3(normals[i] / l) : Vec3::Zero();
  }
  Vec3_array next_normals = cur_normals;
  Apss_surface surface;
  std::vector<double> density(m);
  Apss_thread_buffers buffers;
  const double ball = wlop_support_cutoff * s.h;  // WLOP's density ball (decision 1)
  const double c_theta = theta_coefficient(s.h);
  const double total = double(s.passes) + 1.0;
  for (unsigned pass = 0; pass < s.passes; ++pass) {
    surface.build<ConcurrencyTag>(cur, cur_normals, s.h);
    const Vec3_array& P = surface.points();
    // Particle densities w_q in stored order (statics included), self excluded (WLOP).
    for_each_index<ConcurrencyTag>(
        m,
        [&](std::size_t q) {
          Ball_buffer& buf = buffers.local();
          surface.grid().gather_in_ball(P[q], ball, Index(q), 0.0, buf);
          double w = 1.0;
          for (std::size_t e = 0; e < buf.size(); ++e) w += std::exp(c_theta * buf.squared_distances()[e]);
          density[q] = w;
        },
        256);
    // Alive particles in stored (grid) order; results into per-particle slots.
    for_each_index<ConcurrencyTag>(
        m,
        [&](std::size_t k) {
          const Index i = surface.original_index(k);
          if (!is_static.empty() && is_static[i]) {
            next[i] = cur[i];
            next_normals[i] = cur_normals[i];
            return;
          }
          Ball_buffer& buf = buffers.local();
          surface.gather(cur[i], buf);
          next[i] = apss_repulsion_move(surface, density, Index(k), cur[i], cur_normals[i], s, buf, next_normals[i]);
        },
        64);
    std::swap(cur, next);
    std::swap(cur_normals, next_normals);
    if (!progress.report(double(pass + 1) / total)) return false;
  }
  Vec3_array new_normals = cur_normals;
  apss_repulsion_normals<ConcurrencyTag>(cur, new_normals, is_static, s, ref);
  if (!progress.report(1.0)) return false;
  // Statics: the caller's bits, positions and normals.
  for (std::size_t i = 0; i < m; ++i) {
    if (!is_static.empty() && is_static[i]) {
      cur[i] = particles[i];
      new_normals[i] = normals[i];
    }
  }
  particles.swap(cur);
  normals.swap(new_normals);
  return true;
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_APSS_REPULSION_ENGINE_H
