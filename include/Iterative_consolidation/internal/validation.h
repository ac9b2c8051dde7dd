// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The one place where an operator checks its input before touching it. Every check throws
// ICon::Invalid_input with a message "ICon::<function>: <problem>"; since operators validate the
// copy they read (internal/point_range.h) before computing or writing anything, a throw leaves the
// caller's data unchanged.
#ifndef ICON_INTERNAL_VALIDATION_H
#define ICON_INTERNAL_VALIDATION_H

#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/internal/types.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

namespace ICon {
namespace internal {

/// What an operator needs of its point set.
struct Input_requirements {
  std::size_t min_points = 1;           ///< at least this many points
  std::size_t min_distinct_points = 1;  ///< at least this many distinct positions (duplicates count once)
  bool require_extent = true;           ///< the bounding box must not be a single point
  bool require_not_collinear = false;   ///< the points must span a plane (normals, fits)
};

[[noreturn]] inline void throw_invalid(const char* function, const std::string& problem) {
  throw Invalid_input(std::string("ICon::") + function + ": " + problem);
}

/// Throws unless `condition`; for parameter ranges, e.g.
/// `require(0 <= mu && mu < 0.5, "wlop", "repulsion_weight must be in [0, 0.5)")`.
inline void require(bool condition, const char* function, const std::string& problem) {
  if (!condition) throw_invalid(function, problem);
}

/// Checks that every vector in `values` is finite; `what` names them in the message ("point",
/// "normal").
inline void check_finite(const char* function, const Vec3_array& values, const char* what) {
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (!values[i].allFinite()) {
      std::ostringstream s;
      s.precision(17);
      s << what << ' ' << i << " has a non-finite coordinate (" << values[i].x() << ", " << values[i].y() << ", "
        << values[i].z() << ")";
      throw_invalid(function, s.str());
    }
  }
}

/// Number of distinct positions in `points` (exact comparison).
inline std::size_t count_distinct(const Vec3_array& points) {
  std::vector<const Vec3*> order(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) order[i] = &points[i];
  auto less = [](const Vec3* a, const Vec3* b) {
    return std::lexicographical_compare(a->data(), a->data() + 3, b->data(), b->data() + 3);
  };
  std::sort(order.begin(), order.end(), less);
  return static_cast<std::size_t>(
      std::unique(order.begin(), order.end(), [](const Vec3* a, const Vec3* b) { return *a == *b; }) - order.begin());
}

/// Ratio sqrt(lambda_mid / lambda_max) of the covariance of `points`: 0 for collinear sets, up to
/// 1 for sets that spread in two directions. Scale- and translation-invariant: coordinates are
/// taken relative to the first point and the covariance is normalised to unit trace.
inline double planarity_spread(const Vec3_array& points) {
  if (points.empty()) return 0.0;
  const Vec3 base = points.front();
  // Coordinates relative to the first point and divided by the extent: the covariance of points at
  // 1e160 (or 1e-300) is then that of points at 1, with no overflow (underflow) of the squares.
  double extent = 0.0;
  for (const Vec3& p : points) extent = std::max(extent, (p - base).cwiseAbs().maxCoeff());
  if (!(extent > 0.0) || !std::isfinite(extent)) return 0.0;
  const double inv = 1.0 / extent;
  Vec3 mean = Vec3::Zero();
  for (const Vec3& p : points) mean += (p - base) * inv;
  mean /= double(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Vec3& p : points) {
    const Vec3 d = (p - base) * inv - mean;
    cov.noalias() += d * d.transpose();
  }
  const double trace = cov.trace();
  if (!(trace > 0.0)) return 0.0;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov / trace, Eigen::EigenvaluesOnly);
  const Vec3 l = eig.eigenvalues().cwiseMax(0.0);  // increasing
  return l[2] > 0.0 ? std::sqrt(l[1] / l[2]) : 0.0;
}

/// Largest and smallest accepted extent (largest bounding-box side, in the user's units) of a point
/// set: every operator works with squared distances of local coordinates, which overflow beyond
/// about 1e154 and lose all precision (subnormals) below about 1e-154; a margin of 1e4 on each side
/// keeps sums of squares of many terms and ratios of spacing to extent (1e-8) representable.
constexpr double max_point_set_extent = 1e150;
constexpr double min_point_set_extent = 1e-140;

/// Collinearity threshold on planarity_spread. The eigenvalues of a unit-trace covariance carry an
/// absolute error of a few ulps (~1e-16), so the spread of an exactly collinear set comes out at
/// up to sqrt(1e-16) = 1e-8: the threshold is 1e-6 (lambda_mid / lambda_max = 1e-12), raised when
/// the coordinates' own rounding (64 ulps of the largest coordinate, relative to the extent) is
/// larger, as for a line of small extent far from the origin.
inline double collinear_spread_threshold(const Vec3_array& points) {
  double max_abs = 0.0;
  Vec3 lo = points.front(), hi = points.front();
  for (const Vec3& p : points) {
    max_abs = std::max(max_abs, p.cwiseAbs().maxCoeff());
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double extent = (hi - lo).norm();
  const double rounding = 64.0 * std::numeric_limits<double>::epsilon() * max_abs;
  return extent > 0.0 ? std::max(1e-6, rounding / extent) : 1.0;
}

/// Validates `points` (already read from the user's range) against `req`. Throws Invalid_input
/// naming `function` and the first problem found:
/// empty range, too few points, non-finite coordinate, all points coinciding, too few distinct
/// points, collinear points.
inline void check_points(const char* function, const Vec3_array& points, const Input_requirements& req) {
  if (points.empty()) throw_invalid(function, "the point range is empty");
  if (points.size() < req.min_points)
    throw_invalid(function,
                  "needs at least " + std::to_string(req.min_points) + " points, got " + std::to_string(points.size()));
  check_finite(function, points, "point");
  if (req.require_extent) {
    Vec3 bmin = points.front(), bmax = points.front();
    for (const Vec3& p : points) {
      bmin = bmin.cwiseMin(p);
      bmax = bmax.cwiseMax(p);
    }
    if (bmin == bmax)
      throw_invalid(function, "all " + std::to_string(points.size()) + " points coincide (zero-extent bounding box)");
    const double extent = (bmax - bmin).maxCoeff();
    if (!(extent <= max_point_set_extent) || !(extent >= min_point_set_extent)) {
      std::ostringstream s;
      s.precision(3);
      s << "the point set's extent " << extent << " is outside [" << min_point_set_extent << ", "
        << max_point_set_extent << "]: its squared distances would " << (extent > 1.0 ? "overflow" : "underflow")
        << " (rescale the coordinates)";
      throw_invalid(function, s.str());
    }
  }
  if (req.min_distinct_points > 1) {
    const std::size_t distinct = count_distinct(points);
    if (distinct < req.min_distinct_points)
      throw_invalid(function, "needs at least " + std::to_string(req.min_distinct_points) + " distinct points, got " +
                                  std::to_string(distinct) + " (of " + std::to_string(points.size()) +
                                  " points, the others are duplicates)");
  }
  if (req.require_not_collinear && planarity_spread(points) < collinear_spread_threshold(points))
    throw_invalid(function, "the points are collinear: they do not span a surface");
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_VALIDATION_H
