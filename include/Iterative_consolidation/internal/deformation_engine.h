// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Engine of point-based shape modelling (thesis section 4.1, ALGORITHMS.md sections 8.1-8.2):
// the scale field of Eq. 4.1 and the deformation p' = c + Rot(a, alpha beta(t)) (p - c) + beta(t) v
// (erratum E13), on internal arrays in local coordinates. Public entry points:
// compute_deformation_scale.h and deform_points.h; the future driver calls these functions.
#ifndef ICON_INTERNAL_DEFORMATION_ENGINE_H
#define ICON_INTERNAL_DEFORMATION_ENGINE_H

#include <Iterative_consolidation/Deformation.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/normal_estimation.h>
#include <Iterative_consolidation/internal/spatial_order.h>
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/types.h>
#include <Iterative_consolidation/internal/validation.h>

#include <Eigen/Core>

#include <tbb/enumerable_thread_specific.h>

#include <algorithm>
#include <limits>
#include <cmath>
#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

namespace ICon {
namespace internal {

/// Roles as small integers, one per point in range order (values of Deformation_role).
using Role_array = std::vector<std::uint8_t>;
constexpr std::uint8_t role_static = std::uint8_t(Deformation_role::STATIC_REGION);
constexpr std::uint8_t role_deform = std::uint8_t(Deformation_role::DEFORM_REGION);
constexpr std::uint8_t role_handle = std::uint8_t(Deformation_role::HANDLE_REGION);

/// Points per block of this file's parallel loops.
constexpr std::size_t deformation_grain = 1024;

/// How many points each region has.
struct Region_counts {
  std::size_t s = 0, d = 0, h = 0;
};

/// Reads `roles` (key std::size_t, value Deformation_role) for positions [0, n), refusing values
/// outside the enumeration; counts the regions.
template <typename RoleMap>
Region_counts read_roles(const char* fn, const RoleMap& roles, std::size_t n, Role_array& out) {
  out.resize(n);
  Region_counts c;
  for (std::size_t i = 0; i < n; ++i) {
    const auto r = static_cast<std::uint8_t>(static_cast<Deformation_role>(get(roles, i)));
    if (r > role_handle)
      throw_invalid(fn, "point " + std::to_string(i) + " has role value " + std::to_string(int(r)) +
                            ", not one of STATIC_REGION, DEFORM_REGION, HANDLE_REGION");
    out[i] = r;
    if (r == role_static)
      ++c.s;
    else if (r == role_deform)
      ++c.d;
    else
      ++c.h;
  }
  return c;
}

/// The three region requirements of every shape-modelling operator (empty H or S: Eq. 4.1 is
/// undefined).
inline void require_regions(const char* fn, const Region_counts& c) {
  require(c.h > 0, fn, "the handle region H is empty");
  require(c.s > 0, fn, "the static region S is empty");
}

/// Rotation matrix of angle `angle` about the unit axis `a` (Rodrigues' formula, right-hand rule).
inline Eigen::Matrix3d rotation_matrix(const Vec3& a, double angle) {
  const double c = std::cos(angle), s = std::sin(angle), t = 1.0 - c;
  Eigen::Matrix3d R;
  R << c + t * a.x() * a.x(), t * a.x() * a.y() - s * a.z(), t * a.x() * a.z() + s * a.y(),
      t * a.x() * a.y() + s * a.z(), c + t * a.y() * a.y(), t * a.y() * a.z() - s * a.x(),
      t * a.x() * a.z() - s * a.y(), t * a.y() * a.z() + s * a.x(), c + t * a.z() * a.z();
  return R;
}

/// Unit vector along v, computed after scaling by the largest component so that tiny or huge
/// (finite, non-zero) vectors neither underflow nor overflow. Zero for a zero vector.
inline Vec3 safe_normalized(const Vec3& v) {
  const double m = v.cwiseAbs().maxCoeff();
  if (!(m > 0.0)) return Vec3::Zero();
  const Vec3 w = v / m;
  return w / w.norm();
}

/// Points of D per block of the scale-field loop: one chain of bounds per block and region.
constexpr std::size_t scale_field_block = 1024;

/// Below this length a vector's squared norm may underflow: normalise it through safe_normalized().
constexpr double direct_normalisation_min_length = 1e-150;

/// Above this length |v|^2 may overflow.
constexpr double direct_normalisation_max_length = 1e150;

/// Unit vector along a non-zero finite v: v / |v| (the fast path of the per-point loops), through
/// safe_normalized() when |v| is so small or so large that |v|^2 could underflow or overflow.
inline Vec3 unit_of_nonzero(const Vec3& v) {
  const double l = v.norm();
  return (l > direct_normalisation_min_length && l < direct_normalisation_max_length) ? Vec3(v / l)
                                                                                      : safe_normalized(v);
}

/// The scale field t of Eq. 4.1 over `points` (local coordinates): 0 on S, 1 on H,
/// d_S / (d_S + d_H) on D with d_X the distance to the nearest point of X (exact).
/// A point of D at distance 0 from both regions (S and H share a position) gets 1/2.
/// D is visited in Z-order, each query bounded by the previous one (d_X is 1-Lipschitz,
/// knn_bound_from()); the distances are the exact minima whatever the order or the bound, so the
/// result does not depend on the ConcurrencyTag.
template <typename ConcurrencyTag>
void deformation_scale_field(const Vec3_array& points, const Role_array& roles, std::vector<double>& t) {
  const std::size_t n = points.size();
  Vec3_array s_pts, h_pts, d_pts;
  std::vector<Index> d_ids;
  t.assign(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    if (roles[i] == role_static)
      s_pts.push_back(points[i]);
    else if (roles[i] == role_handle) {
      h_pts.push_back(points[i]);
      t[i] = 1.0;
    } else {
      d_pts.push_back(points[i]);
      d_ids.push_back(Index(i));
    }
  }
  Nearest_distance_tree s_tree, h_tree;
  s_tree.build(s_pts);
  h_tree.build(h_pts);
  const std::vector<Index> order = spatial_order<ConcurrencyTag>(d_pts);
  for_each_block<ConcurrencyTag>(order.size(), scale_field_block, [&](std::size_t b, std::size_t e) {
    constexpr double none = std::numeric_limits<double>::infinity();
    Vec3 prev = Vec3::Zero();
    double prev_s = none, prev_h = none;
    for (std::size_t j = b; j < e; ++j) {
      const Vec3& q = d_pts[order[j]];
      const double bs = j == b ? none : knn_bound_from(prev, prev_s, q);
      const double bh = j == b ? none : knn_bound_from(prev, prev_h, q);
      prev_s = s_tree.nearest_squared_distance(q, bs);
      prev_h = h_tree.nearest_squared_distance(q, bh);
      prev = q;
      const double ds = std::sqrt(prev_s), dh = std::sqrt(prev_h);
      const double sum = ds + dh;
      t[d_ids[order[j]]] = sum > 0.0 ? ds / sum : 0.5;
    }
  });
}

/// Evaluates a shape function: the enumeration or a user callable.
template <typename Beta>
struct Shape_function_eval {
  Beta beta;
  double operator()(double t) const { return double(beta(t)); }
};
template <>
struct Shape_function_eval<Shape_function> {
  Shape_function beta;
  double operator()(double t) const {
    switch (beta) {
      case Shape_function::SQUARE:
        return t * t;
      case Shape_function::SQUARE_ROOT:
        return std::sqrt(t);
      case Shape_function::SMOOTHSTEP:
        return t * t * (3.0 - 2.0 * t);
      case Shape_function::LINEAR:
      default:
        return t;
    }
  }
};

/// beta(0) and beta(1) may differ from 0 and 1 by this much (relative to the unit range of beta):
/// a few ulps of rounding in a user's formula (e.g. sin(pi t / 2) at t = 1) are accepted, a
/// function that does not fix the end points is not.
constexpr double shape_function_end_tolerance = 1e-12;

/// The deformation in local coordinates: axis through `c` with unit direction `a` (zero when
/// `angle` is 0), translation `v`.
struct Deformation_setup {
  Vec3 c = Vec3::Zero();
  Vec3 a = Vec3::Zero();
  Vec3 v = Vec3::Zero();
  double angle = 0.0;
};

/// Applies the deformation to `points` (local coordinates) and, if `normals` is not null, rotates
/// the normals (renormalised; they must be non-zero, finite and not denormal-small) of H and D. S is not touched. H moves by the rigid motion
/// p' = c + R(a, alpha) (p - c) + v (one matrix for all of H), D by b[i] = beta(t_i) (entries
/// of S and H are not read). Writes only per-point slots: bit-identical for any ConcurrencyTag.
template <typename ConcurrencyTag>
void apply_deformation(Vec3_array& points, Vec3_array* normals, const Role_array& roles,
                       const std::vector<double>& b_of, const Deformation_setup& d) {
  const bool rotating = d.angle != 0.0;
  const Eigen::Matrix3d R_handle = rotating ? rotation_matrix(d.a, d.angle) : Eigen::Matrix3d::Identity();
  for_each_index<ConcurrencyTag>(
      points.size(),
      [&](std::size_t i) {
        const std::uint8_t r = roles[i];
        if (r == role_static) return;
        if (r == role_handle) {
          if (rotating) {
            points[i] = d.c + R_handle * (points[i] - d.c) + d.v;
            if (normals) {
              (*normals)[i] = unit_of_nonzero(R_handle * (*normals)[i]);
            }
          } else {
            points[i] = points[i] + d.v;
          }
          return;
        }
        const double b = b_of[i];
        if (rotating) {
          const Eigen::Matrix3d R = rotation_matrix(d.a, d.angle * b);
          points[i] = d.c + R * (points[i] - d.c) + b * d.v;
          if (normals) {
            (*normals)[i] = unit_of_nonzero(R * (*normals)[i]);
          }
        } else {
          points[i] = points[i] + b * d.v;
        }
      },
      deformation_grain);
}

/// Re-estimates the normals of D by PCA on the k nearest deformed points (itself included, k + 1
/// points as estimate_pca_normals), each signed to agree with the normal it had (the rotated one).
template <typename ConcurrencyTag>
void reestimate_deform_normals(const Vec3_array& points, Vec3_array& normals, const Role_array& roles, std::size_t k) {
  Kd_tree tree;
  tree.build<ConcurrencyTag>(points.data(), points.size());
  tbb::enumerable_thread_specific<Knn_buffer> buffers;
  for_each_index<ConcurrencyTag>(
      points.size(),
      [&](std::size_t i) {
        if (roles[i] != role_deform) return;
        Knn_buffer& buf = buffers.local();
        tree.knn(points[i], k + 1, buf);
        const Plane_normal pn = pca_plane(
            points, points[i], buf.size(), [&](std::size_t q) { return buf[q].index; },
            [](std::size_t) { return true; });
        normals[i] = pn.normal.dot(normals[i]) < 0.0 ? Vec3(-pn.normal) : pn.normal;
      },
      deformation_grain);
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_DEFORMATION_ENGINE_H
