// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The result type of an algebraic sphere fit (thesis section 3.3, Eq. 3.10; ALGORITHMS.md 4.1,
// 4.5). Produced by ICon::fit_algebraic_sphere(). Manual: doc/Iterative_consolidation/apss.md.
#ifndef ICON_ALGEBRAIC_SPHERE_H
#define ICON_ALGEBRAIC_SPHERE_H

#include <Iterative_consolidation/config.h>
#include <Iterative_consolidation/internal/apss_engine.h>

#include <CGAL/number_utils.h>

namespace ICon {

/// \ingroup PkgIconRef
/// \brief An algebraic sphere s(x) = u_c + u_l . (x - b) + u_q |x - b|^2 fitted at an evaluation
/// point b (the basis centre), Pratt-normalised (|u_l|^2 - 4 u_c u_q = 1), so that near the
/// surface s is a signed distance, positive on the side the fitted normals point to.
///
/// `status()` says what it is: `Algebraic_sphere_status::SPHERE`, `PLANE` (the plane limit of a
/// very large sphere, or the fallback plane of a degenerate fit) or `UNDEFINED` (fewer than 3
/// points within h, or normals that cancel). It never holds a NaN: an undefined sphere has zero
/// coefficients, projects points onto themselves and has a zero normal.
///
/// \tparam GeomTraits a CGAL kernel (`Point_3`, `Vector_3`, `FT`).
template <typename GeomTraits>
class Algebraic_sphere {
 public:
  using Point_3 = typename GeomTraits::Point_3;
  using Vector_3 = typename GeomTraits::Vector_3;
  using FT = typename GeomTraits::FT;

  Algebraic_sphere() = default;
  /// Wraps an internal fit expressed in world coordinates.
  explicit Algebraic_sphere(const internal::Sphere_fit& f) : fit_(f) {}

  Algebraic_sphere_status status() const { return fit_.status; }
  bool is_defined() const { return fit_.is_defined(); }
  bool is_sphere() const { return fit_.is_sphere(); }
  bool is_plane() const { return fit_.is_plane(); }
  /// Number of points of positive weight that entered the fit.
  std::size_t number_of_neighbors() const { return fit_.neighbors; }

  /// The evaluation point the coefficients are relative to.
  Point_3 basis_center() const { return point(fit_.basis); }
  /// u_c, u_l, u_q (Pratt-normalised, relative to basis_center()).
  double constant_coefficient() const { return fit_.uc; }
  Vector_3 linear_coefficient() const { return vector(fit_.ul); }
  double quadratic_coefficient() const { return fit_.uq; }

  /// Centre c = b - u_l / (2 u_q) (Eq. 3.10). Precondition: is_sphere() (else basis_center()).
  Point_3 center() const { return point(fit_.center()); }
  /// Radius 1 / (2 |u_q|) (Eq. 3.10 after the Pratt normalisation). 0 unless is_sphere().
  double radius() const { return fit_.radius(); }
  /// The Pratt-normalised algebraic distance s(p).
  double signed_distance(const Point_3& p) const { return fit_.value(vec(p)); }
  /// grad s(p) = u_l + 2 u_q (p - b).
  Vector_3 gradient(const Point_3& p) const { return vector(fit_.gradient(vec(p))); }
  /// Unit normal grad s / |grad s| at p (zero vector if undefined or at the centre).
  Vector_3 normal(const Point_3& p) const { return vector(fit_.normal(vec(p))); }
  /// Orthogonal projection of p onto the sphere or plane (p itself if undefined).
  Point_3 project(const Point_3& p) const { return point(fit_.project(vec(p))); }

  /// The internal representation (double, world coordinates).
  const internal::Sphere_fit& fit() const { return fit_; }

 private:
  static internal::Vec3 vec(const Point_3& p) {
    return internal::Vec3(CGAL::to_double(p.x()), CGAL::to_double(p.y()), CGAL::to_double(p.z()));
  }
  static Point_3 point(const internal::Vec3& v) { return Point_3(FT(v.x()), FT(v.y()), FT(v.z())); }
  static Vector_3 vector(const internal::Vec3& v) { return Vector_3(FT(v.x()), FT(v.y()), FT(v.z())); }

  internal::Sphere_fit fit_;
};

}  // namespace ICon

#endif  // ICON_ALGEBRAIC_SPHERE_H
