// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Records the search table of point insertion before a deformation (thesis section 4.5,
// Eq. 4.2; ALGORITHMS.md section 8.4). Manual: doc/Iterative_consolidation/shape_modeling.md.
#ifndef ICON_BUILD_INSERTION_TABLE_H
#define ICON_BUILD_INSERTION_TABLE_H

#include <Iterative_consolidation/Deformation.h>
#include <Iterative_consolidation/Insertion_table.h>
#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/internal/deformation_engine.h>
#include <Iterative_consolidation/internal/point_insertion_engine.h>
#include <Iterative_consolidation/internal/operator_input.h>
#include <Iterative_consolidation/internal/options.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/validation.h>
#include <Iterative_consolidation/named_parameters.h>

#include <CGAL/tags.h>

#include <cmath>
#include <limits>
#include <string>

namespace ICon {

/// \ingroup PkgIconShapeModeling
/// \brief Builds the insertion table of the deform region D of `points`, *before* the
/// deformation: each point of D with its k nearest other points, symmetrised into undirected
/// edges, and kmd, the mean over D of the mean distance to them (Eq. 4.2).
///
/// Two deliberate differences with the thesis' text (ALGORITHMS.md section 8.4):
/// - the thesis avoids inserting twice on mutual neighbours with a flagging scheme that also drops
///   the flagged points' other edges; here every undirected edge is kept once instead;
/// - the neighbours of a point of D are searched among *all* points, so the table also has the
///   edges across the seams D-H and D-S. These stretch like the inside of D (t goes from 0 to 1
///   across D and its seams); with a table of D alone, the strip stretched by 3 of the tests
///   kept a gap of 2.98 kmd along the seam D-H.
/// Every edge has at least one endpoint in D. The result does not depend on the ConcurrencyTag.
///
/// \tparam RoleMap a readable property map, key `std::size_t` (position in `points`), value
///   `Deformation_role`. H and S may be empty here.
/// \param np named parameters:
///  - `point_map`, `geom_traits`: as in CGAL.
///  - `number_of_neighbors` (default 6, "the six nearest neighbors" of Eq. 4.2): k, an integer in
///    [1, 64] (capped at the number of points - 1).
/// \throws ICon::Invalid_input when the range has fewer than 2 points or 2^32 points or more, a
///   coordinate is not finite, a role is not a `Deformation_role`, D is empty,
///   `number_of_neighbors` is not an integer in [1, 64], or all points of D coincide (kmd = 0).
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange, typename RoleMap,
          typename NamedParameters = parameters::Default_named_parameters>
Insertion_table build_insertion_table(const PointRange& points, const RoleMap& roles,
                                      const NamedParameters& np = parameters::default_values()) {
  using namespace internal;
  const char* fn = "build_insertion_table";
  const std::size_t k = count_option(fn, "number_of_neighbors", np, ICon::internal_np::number_of_neighbors,
                                     insertion_table_neighbors, 1, max_insertion_table_neighbors);
  Point_range_access<const PointRange, NamedParameters> access(points, np);
  const Operator_input in = read_operator_input(fn, access, Input_requirements{2, 1, false, false}, Normal_use::NONE);
  require(in.points.size() < std::size_t(std::numeric_limits<std::uint32_t>::max()), fn,
          "the table supports fewer than 2^32 points");
  Role_array role;
  const Region_counts c = read_roles(fn, roles, in.points.size(), role);
  require(c.d >= 1, fn, "the deform region D is empty");
  Insertion_graph g = build_insertion_graph<ConcurrencyTag>(in.points, role, k);
  require(g.kmd > 0.0, fn, "every point of the deform region coincides with its neighbours (kmd = 0)");
  return Insertion_table(std::move(g));
}

}  // namespace ICon

#endif  // ICON_BUILD_INSERTION_TABLE_H
