// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Engine of the selection tools of shape modelling (thesis section 4.2, Algorithm 4 with erratum
// E14; ALGORITHMS.md section 8.3): projection by a view-projection matrix and the even-odd
// crossing test with its half-open rule, evaluated with exact orientation predicates.
// Public entry points: select_points_in_polygon.h, pick_point.h, select_points_in_ball.h.
#ifndef ICON_INTERNAL_SELECTION_ENGINE_H
#define ICON_INTERNAL_SELECTION_ENGINE_H

#include <Iterative_consolidation/internal/deformation_engine.h>
#include <Iterative_consolidation/internal/operator_input.h>
#include <Iterative_consolidation/internal/options.h>
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/types.h>
#include <Iterative_consolidation/internal/validation.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/number_utils.h>

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

namespace ICon {
namespace internal {

/// A 2D vertex of a caller's polygon: anything with x() and y() (CGAL::Point_2, ...) or
/// indexable by [0] and [1] (std::array<double, 2>, Eigen::Vector2d, ...).
template <typename T, typename = void>
struct has_xy_members : std::false_type {};
template <typename T>
struct has_xy_members<T, std::void_t<decltype(std::declval<const T&>().x()), decltype(std::declval<const T&>().y())>>
    : std::true_type {};

template <typename P>
Eigen::Vector2d to_vec2(const P& p) {
  if constexpr (has_xy_members<P>::value)
    return Eigen::Vector2d(CGAL::to_double(p.x()), CGAL::to_double(p.y()));
  else
    return Eigen::Vector2d(double(p[0]), double(p[1]));
}

/// Reads and checks a polygon (at least 3 vertices, all finite).
template <typename PolygonRange>
std::vector<Eigen::Vector2d> read_polygon(const char* fn, const PolygonRange& polygon) {
  std::vector<Eigen::Vector2d> out;
  for (const auto& v : polygon) out.push_back(to_vec2(v));
  require(out.size() >= 3, fn, "the polygon needs at least 3 vertices, got " + std::to_string(out.size()));
  for (std::size_t i = 0; i < out.size(); ++i)
    require(out[i].allFinite(), fn, "polygon vertex " + std::to_string(i) + " is not finite");
  return out;
}

/// A view-projection matrix, row-major: clip = M (x, y, z, 1)^T; the screen coordinates are
/// (clip.x / clip.w, clip.y / clip.w) and the depth clip.z / clip.w (OpenGL's normalised device
/// coordinates). Points with clip.w <= 0 (at or behind the eye) have no projection.
struct View_projection {
  Eigen::Matrix4d m;
  explicit View_projection(const std::array<double, 16>& row_major) {
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m(r, c) = row_major[std::size_t(4 * r + c)];
  }
  bool finite() const { return m.allFinite(); }
  /// Normalised device coordinates (x, y, depth) of `p` (world coordinates); false when w <= 0
  /// or the result is not finite.
  bool project(const Vec3& p, Vec3& ndc) const {
    const Eigen::Vector4d c = m * Eigen::Vector4d(p.x(), p.y(), p.z(), 1.0);
    if (!(c.w() > 0.0)) return false;
    ndc = Vec3(c.x() / c.w(), c.y() / c.w(), c.z() / c.w());
    return ndc.allFinite();
  }
};

/// The even-odd crossing test of Algorithm 4 (E14: reset per point). An edge (a, b) counts when
/// `(a.y <= y < b.y) || (b.y <= y < a.y)` and q lies strictly left of it in x, i.e. strictly to the
/// left of the edge directed upwards; that side test is CGAL's exact orientation predicate on the
/// double coordinates, so the result is the exact one for the given (rounded) coordinates:
/// q is inside iff (q.x + e, q.y + e^2) is inside for every small enough e > 0 (the half-open
/// rule: points on left and lower edges are in, on right and upper edges out).
class Polygon_tester {
 public:
  explicit Polygon_tester(std::vector<Eigen::Vector2d> v) : v_(std::move(v)) {
    lo_ = hi_ = v_.front();
    for (const auto& p : v_) {
      lo_ = lo_.cwiseMin(p);
      hi_ = hi_.cwiseMax(p);
    }
    for (const auto& p : v_) pts_.emplace_back(p.x(), p.y());
  }

  bool inside(double x, double y) const {
    // No edge counts outside [ymin, ymax) in y, nor for x >= xmax (no point of an edge is
    // strictly right of xmax): the same answer as the loop, without it.
    if (!(y >= lo_.y() && y < hi_.y() && x < hi_.x())) return false;
    using K = CGAL::Exact_predicates_inexact_constructions_kernel;
    const K::Point_2 q(x, y);
    bool in = false;
    const std::size_t n = pts_.size();
    for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
      const K::Point_2 &a = pts_[j], &b = pts_[i];
      if (a.y() <= y && y < b.y()) {  // upward edge a -> b
        if (CGAL::orientation(a, b, q) == CGAL::LEFT_TURN) in = !in;
      } else if (b.y() <= y && y < a.y()) {  // downward edge: upwards it is b -> a
        if (CGAL::orientation(b, a, q) == CGAL::LEFT_TURN) in = !in;
      }
    }
    return in;
  }

 private:
  std::vector<Eigen::Vector2d> v_;
  std::vector<CGAL::Exact_predicates_inexact_constructions_kernel::Point_2> pts_;
  Eigen::Vector2d lo_, hi_;
};

/// The front-facing test of the `view_direction` filter (`view_unit` from read_view_direction()).
inline bool front_facing(const Vec3& normal, const Vec3& view_unit) {
  return normal.dot(view_unit) > 0.0;
}

/// The `view_direction` option of the selection tools, normalised (zero when not given); throws
/// unless it is finite and non-zero.
template <typename NamedParameters>
Vec3 read_view_direction(const char* fn, const NamedParameters& np) {
  if constexpr (is_given<NamedParameters, ICon::internal_np::view_direction_t>()) {
    const auto& vd = parameters::get_parameter(np, ICon::internal_np::view_direction);
    const Vec3 u(CGAL::to_double(vd.x()), CGAL::to_double(vd.y()), CGAL::to_double(vd.z()));
    require(u.allFinite() && u != Vec3::Zero(), fn, "view_direction must be finite and non-zero");
    return safe_normalized(u);
  } else {
    return Vec3::Zero();
  }
}

/// A selection tool's input: the points in world coordinates (the projection matrix and the
/// selection shapes are in world coordinates) and, for the `view_direction` filter, the unit normals.
struct Selection_input {
  Vec3_array points;
  Vec3_array normals;  ///< empty unless needed
};

/// Reads and validates a selection tool's input through read_operator_input (finite coordinates;
/// with `needs_normals`, normals present, finite and non-zero). An empty range is no error: it
/// selects nothing (the tools are called on whatever a user has loaded).
template <typename Access>
Selection_input read_selection_input(const char* fn, const Access& access, bool needs_normals) {
  Selection_input s;
  if (needs_normals) {
    if constexpr (Access::may_have_normals())
      require(access.has_normals(), fn, "view_direction needs normals: the point set has none");
    else
      throw_invalid(fn, "view_direction needs normals: give a normal_map");
  }
  if (access.size() == 0) return s;
  Operator_input in = read_operator_input(fn, access, Input_requirements{1, 1, false, false},
                                          needs_normals ? Normal_use::REQUIRED : Normal_use::NONE);
  s.points = std::move(in.points);
  for (Vec3& p : s.points) p = in.frame.to_world(p);
  s.normals = std::move(in.normals);
  return s;
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_SELECTION_ENGINE_H
