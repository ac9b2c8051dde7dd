// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Builds the role array of shape modelling (thesis section 4.1) from index sets, e.g. the output
// of the selection tools. Manual: doc/Iterative_consolidation/shape_modeling.md.
#ifndef ICON_MAKE_DEFORMATION_ROLES_H
#define ICON_MAKE_DEFORMATION_ROLES_H

#include <Iterative_consolidation/Deformation.h>
#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/internal/validation.h>

#include <cstddef>
#include <string>
#include <vector>

namespace ICon {

/// \ingroup PkgIconShapeModeling
/// \brief The roles of `number_of_points` points: `HANDLE_REGION` for the positions in `handle`,
/// `DEFORM_REGION` for those in `deform`, `STATIC_REGION` for all others (thesis section 4.1:
/// S = P \ (H u D)).
///
/// Use the result with `CGAL::make_property_map(roles)` as the `RoleMap` of `deform_points()`,
/// `compute_deformation_scale()` and `build_insertion_table()`. An index listed twice in the same
/// set is accepted.
///
/// \tparam HandleIndices, DeformIndices ranges of integers (positions in the point range).
/// \throws ICon::Invalid_input (and returns nothing) when an index is negative or not below
///   `number_of_points`, or when an index is in both sets (overlapping regions).
template <typename HandleIndices, typename DeformIndices>
std::vector<Deformation_role> make_deformation_roles(std::size_t number_of_points, const HandleIndices& handle,
                                                     const DeformIndices& deform) {
  const char* fn = "make_deformation_roles";
  std::vector<Deformation_role> roles(number_of_points, Deformation_role::STATIC_REGION);
  auto mark = [&](const auto& set, Deformation_role role, Deformation_role other, const char* name) {
    for (const auto& raw : set) {
      const long long i = static_cast<long long>(raw);
      if (!(i >= 0 && static_cast<unsigned long long>(i) < number_of_points))
        internal::throw_invalid(fn, std::string(name) + " index " + std::to_string(i) + " is outside [0, " +
                                        std::to_string(number_of_points) + ")");
      if (roles[std::size_t(i)] == other)
        internal::throw_invalid(fn, "index " + std::to_string(i) + " is in both the handle and the deform region");
      roles[std::size_t(i)] = role;
    }
  };
  mark(handle, Deformation_role::HANDLE_REGION, Deformation_role::DEFORM_REGION, "handle");
  mark(deform, Deformation_role::DEFORM_REGION, Deformation_role::HANDLE_REGION, "deform");
  return roles;
}

}  // namespace ICon

#endif  // ICON_MAKE_DEFORMATION_ROLES_H
