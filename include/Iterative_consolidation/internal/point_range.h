// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The one adapter between a user's PointRange + named parameters and the internal engines.
// From the pair (range, np) it yields the point and normal property maps, the kernel (the
// `geom_traits` option, else CGAL::Kernel_traits of the point type) and FT, exactly as CGAL's
// Point_set_processing_3 functions resolve them (it builds on CGAL's own
// Point_set_processing_3_np_helper, so CGAL::Point_set_3 and plain ranges behave as in CGAL).
// It copies points into a contiguous array in a local frame centred on the data (DESIGN.md
// section 5: scans carry offsets of 1e5-1e7) and writes results back through the maps.
#ifndef ICON_INTERNAL_POINT_RANGE_H
#define ICON_INTERNAL_POINT_RANGE_H

#include <Iterative_consolidation/internal/types.h>
#include <Iterative_consolidation/named_parameters.h>

#include <CGAL/boost/graph/named_params_helper.h>
#include <CGAL/Point_set_3.h>
#include <CGAL/assertions.h>
#include <CGAL/property_map.h>

#include <boost/property_map/property_map.hpp>

#include <cmath>
#include <limits>
#include <iterator>
#include <type_traits>

namespace ICon {
namespace internal {

template <typename Range>
struct is_point_set_3 : std::false_type {};
template <typename Point, typename Vector>
struct is_point_set_3<CGAL::Point_set_3<Point, Vector>> : std::true_type {};

/// True when `normal_map` is among the named parameters.
template <typename NamedParameters>
constexpr bool normal_map_given() {
  return !parameters::is_default_parameter<NamedParameters, CGAL::internal_np::normal_t>::value;
}

/// A rigid change of coordinates x_local = x_world - origin. Translation only: scale stays the
/// user's so that every length an operator reports is in the user's units.
struct Local_frame {
  Vec3 origin = Vec3::Zero();
  Vec3 to_local(const Vec3& world) const { return world - origin; }
  Vec3 to_world(const Vec3& local) const { return local + origin; }
};

/// Resolves the property maps and kernel of `(PointRange, NamedParameters)` once for an operator.
template <typename PointRange, typename NamedParameters>
struct Point_range_access {
  // CGAL specialises the helper for Point_set_3 but not for `const Point_set_3`: resolve on the
  // non-const type, and read a const range through the helper's Const_point_map.
  using Helper = CGAL::Point_set_processing_3_np_helper<std::remove_const_t<PointRange>, NamedParameters>;
  static constexpr bool read_only = std::is_const_v<PointRange>;
  using Point_map = std::conditional_t<read_only, typename Helper::Const_point_map, typename Helper::Point_map>;
  using Normal_map = typename Helper::Normal_map;
  using Geom_traits = typename Helper::Geom_traits;
  using FT = typename Geom_traits::FT;
  using Point_3 = typename Geom_traits::Point_3;
  using Vector_3 = typename Geom_traits::Vector_3;

  /// True when the elements may carry normals: a `normal_map` was given, or the range is a
  /// `CGAL::Point_set_3` (whose normal property exists or not at run time: has_normals()).
  /// The same on every supported CGAL version (CGAL 6.0 made the helper's test a run-time one).
  static constexpr bool may_have_normals() {
    return normal_map_given<NamedParameters>() || is_point_set_3<std::remove_const_t<PointRange>>::value;
  }

  /// True when normals can be read: a `normal_map` was given, or the `CGAL::Point_set_3` has its
  /// normal property.
  /// A `CGAL::Point_set_3`'s own `parameters()` pack always holds its normal map, also when the
  /// normal property does not exist (the map is then null): a given map of the point set's own
  /// map type must be valid.
  bool has_normals() const {
    using Range = std::remove_const_t<PointRange>;
    if constexpr (is_point_set_3<Range>::value) {
      if constexpr (std::is_same<std::remove_const_t<Normal_map>, typename Range::Vector_map>::value)
        return bool(normal_map);
      else
        return normal_map_given<NamedParameters>() || range.has_normal_map();
    } else {
      return normal_map_given<NamedParameters>();
    }
  }

  PointRange& range;
  Point_map point_map;
  Normal_map normal_map;

  Point_range_access(PointRange& r, const NamedParameters& np)
      : range(r), point_map(get_point_map(r, np)), normal_map(get_normal_map(r, np)) {}

  // A Point_set_3's normal map is taken through the const point set: CGAL 6.0's non-const
  // Point_set_3::normal_map() *adds* a normal property when there is none, which would change the
  // caller's point set (and make it look as if it had normals, all zero).
  static Normal_map get_normal_map(PointRange& r, const NamedParameters& np) {
    if constexpr (is_point_set_3<std::remove_const_t<PointRange>>::value)
      return Helper::get_normal_map(static_cast<const std::remove_const_t<PointRange>&>(r), np);
    else
      return Helper::get_normal_map(r, np);
  }

  static Point_map get_point_map(PointRange& r, const NamedParameters& np) {
    if constexpr (read_only)
      return Helper::get_const_point_map(r, np);
    else
      return Helper::get_point_map(r, np);
  }

  std::size_t size() const { return static_cast<std::size_t>(std::distance(std::begin(range), std::end(range))); }

  /// Reads the points in range order into `out`, in world coordinates.
  void read_points(Vec3_array& out) const {
    out.clear();
    out.reserve(size());
    for (auto it = std::begin(range); it != std::end(range); ++it) {
      const auto& p = get(point_map, *it);
      out.emplace_back(CGAL::to_double(p.x()), CGAL::to_double(p.y()), CGAL::to_double(p.z()));
    }
  }

  /// Reads the normals in range order (requires a normal map).
  void read_normals(Vec3_array& out) const {
    static_assert(may_have_normals(), "this operation needs a normal_map");
    CGAL_precondition(has_normals());
    out.clear();
    out.reserve(size());
    for (auto it = std::begin(range); it != std::end(range); ++it) {
      const auto& n = get(normal_map, *it);
      out.emplace_back(CGAL::to_double(n.x()), CGAL::to_double(n.y()), CGAL::to_double(n.z()));
    }
  }

  /// Writes `normals` (one per element, range order) through the normal map.
  void write_normals(const Vec3_array& normals) const {
    static_assert(may_have_normals(), "this operation needs a normal_map");
    CGAL_precondition(has_normals());
    static_assert(!read_only, "the range is read only");
    std::size_t i = 0;
    for (auto it = std::begin(range); it != std::end(range); ++it, ++i)
      put(normal_map, *it, Vector_3(FT(normals[i].x()), FT(normals[i].y()), FT(normals[i].z())));
  }

  /// Writes `points` (world coordinates, range order) through the point map.
  void write_points(const Vec3_array& points) const {
    static_assert(!read_only, "the range is read only");
    std::size_t i = 0;
    for (auto it = std::begin(range); it != std::end(range); ++it, ++i)
      put(point_map, *it, Point_3(FT(points[i].x()), FT(points[i].y()), FT(points[i].z())));
  }

  static Point_3 to_point(const Vec3& p) { return Point_3(FT(p.x()), FT(p.y()), FT(p.z())); }
  static Vector_3 to_vector(const Vec3& v) { return Vector_3(FT(v.x()), FT(v.y()), FT(v.z())); }
};

/// The origin of a local frame for `points`: the centre of their bounding box, rounded to a
/// power-of-two grid of the box's extent so that the subtraction is exact for typical offsets.
/// Non-finite coordinates are skipped (validation reports them).
inline Local_frame make_local_frame(const Vec3_array& points) {
  Local_frame frame;
  if (points.empty()) return frame;
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = -lo;
  for (const Vec3& p : points) {
    if (!p.allFinite()) continue;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  if (!lo.allFinite() || !hi.allFinite()) return frame;
  const Vec3 centre = 0.5 * (lo + hi);
  const double extent = (hi - lo).maxCoeff();
  if (extent > 0.0) {
    // Snapping the origin to a multiple of 2^floor(log2(extent)) makes x - origin exact whenever x
    // and origin share their leading bits (Sterbenz), which is the case for offset scans.
    const double quantum = std::ldexp(1.0, std::ilogb(extent));
    for (int a = 0; a < 3; ++a) frame.origin[a] = std::round(centre[a] / quantum) * quantum;
  } else {
    frame.origin = centre;
  }
  return frame;
}

/// Moves `points` into `frame` in place.
inline void to_local(const Local_frame& frame, Vec3_array& points) {
  for (Vec3& p : points) p = frame.to_local(p);
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_POINT_RANGE_H
