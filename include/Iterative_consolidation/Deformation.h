// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The vocabulary of point-based shape modelling (thesis chapter 4, ALGORITHMS.md section 8):
// the three regions, the shape functions beta, the description of one deformation, and what
// happens to normals. Manual: doc/Iterative_consolidation/shape_modeling.md.
#ifndef ICON_DEFORMATION_H
#define ICON_DEFORMATION_H

#include <Iterative_consolidation/config.h>

#include <CGAL/number_utils.h>

#include <array>
#include <cstdint>

namespace ICon {

/// \ingroup PkgIconShapeModeling
/// The region a point belongs to (thesis section 4.1): the static region S ("zero-region") does
/// not move, the handle H ("one-region") moves rigidly, the deform region D moves by the scale
/// field `t` of Eq. 4.1 in between. Role maps (`RoleMap`) are readable property maps with key
/// `std::size_t` (the position of the point in its range) and this value type, for instance
/// `CGAL::make_property_map(roles)` over a `std::vector<Deformation_role>` (see
/// `make_deformation_roles()`). Any other value (a cast integer) is refused with `Invalid_input`.
enum class Deformation_role : std::uint8_t {
  STATIC_REGION = 0,  ///< S: t = 0, never moved nor written
  DEFORM_REGION = 1,  ///< D: t = d_S / (d_S + d_H)
  HANDLE_REGION = 2   ///< H: t = 1, rigid motion
};

/// \ingroup PkgIconShapeModeling
/// The predefined shape functions beta of thesis section 4.1 (all map [0, 1] onto [0, 1] with
/// beta(0) = 0 and beta(1) = 1). The named parameter `shape_function` takes one of these or any
/// callable `double(double)` with the same end values.
enum class Shape_function {
  LINEAR,       ///< beta(t) = t (the thesis' "linear shape modeler", the default)
  SQUARE,       ///< beta(t) = t^2
  SQUARE_ROOT,  ///< beta(t) = sqrt(t)
  SMOOTHSTEP    ///< beta(t) = t^2 (3 - 2 t): zero slope at both ends
};

/// \ingroup PkgIconShapeModeling
/// What `deform_points()` does with the normals of the moved points (named parameter
/// `normal_update`). With either choice S's normals are not touched and H's are rotated rigidly.
enum class Deformation_normals {
  /// Rotate each normal of D by the rotation its point undergoes, `Rot(a, alpha beta(t))`
  /// (ALGORITHMS.md section 8.2; exact for H, an approximation in D where the field varies).
  ROTATE,
  /// Re-estimate the normals of D by PCA among the deformed points (`number_of_neighbors`
  /// nearest), each signed to agree with its rotated normal.
  REESTIMATE
};

/// \ingroup PkgIconShapeModeling
/// \brief One deformation `p' = c + Rot(a, alpha beta(t)) (p - c) + beta(t) v` (decision 9,
/// erratum E13): a translation `v` and a rotation of angle `alpha` about the axis line through
/// `c` of direction `a`, both scaled by beta(t).
///
/// A plain aggregate: fill the members, or use the factories. The thesis' three tools are
/// - stretching / compressing (section 4.3): `translation` only (`angle` = 0, the default);
/// - bending (section 4.4): a rotation about an axis across the shape (two points `a1`, `a2`
///   placed by the user: `axis_point` = a1, `axis_direction` = a2 - a1), `translation` zero;
/// - twisting (Fig. 4.2, left): a rotation about the handle's own axis, e.g. the axis of a bar
///   through the centre of its end cap.
/// Both parts may be given at once. Lengths are in the units of the points.
struct Deformation {
  /// v: the translation of the handle (world units). Default: zero.
  std::array<double, 3> translation{{0.0, 0.0, 0.0}};
  /// c: a point of the rotation axis (world coordinates). Default: the origin.
  std::array<double, 3> axis_point{{0.0, 0.0, 0.0}};
  /// a: the direction of the rotation axis, any non-zero length (it is normalised); may be zero
  /// only when `angle` is 0. Default: zero.
  std::array<double, 3> axis_direction{{0.0, 0.0, 0.0}};
  /// alpha: the rotation angle of the handle in radians, counter-clockwise seen from the tip of
  /// `axis_direction` (right-hand rule). Default: 0.
  double angle = 0.0;

  /// A translation by `v` (any CGAL `Vector_3`).
  template <typename Vector_3>
  static Deformation translation_by(const Vector_3& v) {
    Deformation d;
    d.translation = {CGAL::to_double(v.x()), CGAL::to_double(v.y()), CGAL::to_double(v.z())};
    return d;
  }

  /// A rotation by `angle` radians about the axis from `a1` to `a2` (the thesis' two user
  /// points, section 4.4; any CGAL `Point_3`).
  template <typename Point_3>
  static Deformation rotation_about(const Point_3& a1, const Point_3& a2, double angle) {
    Deformation d;
    d.axis_point = {CGAL::to_double(a1.x()), CGAL::to_double(a1.y()), CGAL::to_double(a1.z())};
    d.axis_direction = {CGAL::to_double(a2.x()) - d.axis_point[0], CGAL::to_double(a2.y()) - d.axis_point[1],
                        CGAL::to_double(a2.z()) - d.axis_point[2]};
    d.angle = angle;
    return d;
  }
};

}  // namespace ICon

#endif  // ICON_DEFORMATION_H
