// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The scale field t of thesis Eq. 4.1 (ALGORITHMS.md section 8.1). Manual:
// doc/Iterative_consolidation/shape_modeling.md.
#ifndef ICON_COMPUTE_DEFORMATION_SCALE_H
#define ICON_COMPUTE_DEFORMATION_SCALE_H

#include <Iterative_consolidation/Deformation.h>
#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/internal/deformation_engine.h>
#include <Iterative_consolidation/internal/operator_input.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/validation.h>
#include <Iterative_consolidation/named_parameters.h>

#include <CGAL/tags.h>

#include <vector>

namespace ICon {

/// \ingroup PkgIconShapeModeling
/// \brief Computes the scale field of thesis Eq. 4.1 and writes one value per point, in range
/// order, to `t_out`: `t = 0` on the static region S, `1` on the handle H, and
/// `d_S / (d_S + d_H)` on the deform region D, where `d_X(p)` is the distance from p to the
/// nearest point of X.
///
/// t lies in [0, 1] and is continuous on D (it tends to 0 towards S and to 1 towards H). The
/// distances are exact nearest-neighbour distances (two kd-trees); a point of D at distance 0 from
/// both S and H (possible only if S and H share a position) gets 1/2. `deform_points()` computes
/// the same field unless it is given one with `deformation_scale`; computing it once and passing
/// it to every deformation of an interactive session saves the two trees per call.
/// The result is bit-identical for every ConcurrencyTag and thread count.
///
/// \tparam RoleMap a readable property map, key `std::size_t` (position in `points`), value
///   `Deformation_role` (see `make_deformation_roles()`).
/// \tparam OutputIterator accepts `double`.
/// \param np named parameters: `point_map`, `geom_traits` (as in CGAL); no other option is read.
/// \returns the output iterator past the last value written.
/// \throws ICon::Invalid_input before anything is written when the range is empty, a coordinate is
///   not finite, a role is not a `Deformation_role`, or H or S is empty.
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange, typename RoleMap,
          typename OutputIterator, typename NamedParameters = parameters::Default_named_parameters>
OutputIterator compute_deformation_scale(const PointRange& points, const RoleMap& roles, OutputIterator t_out,
                                         const NamedParameters& np = parameters::default_values()) {
  using namespace internal;
  const char* fn = "compute_deformation_scale";
  Point_range_access<const PointRange, NamedParameters> access(points, np);
  const Operator_input in = read_operator_input(fn, access, Input_requirements{1, 1, false, false}, Normal_use::NONE);
  Role_array role;
  require_regions(fn, read_roles(fn, roles, in.points.size(), role));
  std::vector<double> t;
  deformation_scale_field<ConcurrencyTag>(in.points, role, t);
  for (double x : t) *t_out++ = x;
  return t_out;
}

}  // namespace ICon

#endif  // ICON_COMPUTE_DEFORMATION_SCALE_H
