// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The number of neighbours of a PCA normal estimation, chosen from the noise (ours; the driver's
// default, doc/Iterative_consolidation/normals.md, "Neighbourhood size of the driver's normals").
#ifndef ICON_ESTIMATE_NORMAL_NEIGHBORS_H
#define ICON_ESTIMATE_NORMAL_NEIGHBORS_H

#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/normal_estimation.h>
#include <Iterative_consolidation/internal/operator_input.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/types.h>
#include <Iterative_consolidation/internal/validation.h>
#include <Iterative_consolidation/named_parameters.h>

#include <CGAL/tags.h>

#include <cstddef>
#include <vector>

namespace ICon {

/// \ingroup PkgIconNormals
/// \brief Chooses k for `estimate_pca_normals()` and `orient_normals()` from the noise of the points.
///
/// With depth noise comparable to the spacing (dense scans), the 18 nearest points of a point form
/// a ball the noise fills and the PCA normal is 15-30 degrees off. The surface variation
/// lambda_0 / (lambda_0 + lambda_1 + lambda_2) of a neighbourhood measures that: on a plane with
/// noise s it is about s^2 / (s^2 + r^2 / 2) in a ball of radius r. The function returns the first k
/// of 18, 27, 40, 60, 90 whose neighbourhoods (a point and its k nearest others) have a median
/// surface variation of at most 0.07, else 90; the medians are taken over at most about 16 384
/// points spread evenly in a spatial order. Clean scans get 18 (the value of CGAL's examples).
/// `iterative_consolidation()` uses it when it estimates normals (its option `number_of_neighbors`,
/// default 0: this choice); normals.md gives the measurements behind the threshold.
/// The result is the same for every ConcurrencyTag and thread count, and at most the number of
/// points minus 1.
///
/// \tparam ConcurrencyTag `CGAL::Sequential_tag`, `CGAL::Parallel_tag` or `CGAL::Parallel_if_available_tag`.
/// \param points the input points (not modified).
/// \param np named parameters:
///   - `point_map`: point of an element; default `CGAL::Identity_property_map` (as CGAL).
///   - `geom_traits`: kernel; default: deduced from the point type.
/// \param medians (optional) receives the median surface variation of each k tried, in the order of
///   the list above, up to the one returned.
/// \throws ICon::Invalid_input when the range has fewer than 3 points, a coordinate is not finite,
///   all points coincide, the points are collinear, or the extent is outside [1e-140, 1e150].
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange,
          typename NamedParameters = parameters::Default_named_parameters>
std::size_t estimate_normal_neighbors(const PointRange& points,
                                      const NamedParameters& np = parameters::default_values(),
                                      std::vector<double>* medians = nullptr) {
  using namespace internal;
  constexpr const char* fn = "estimate_normal_neighbors";
  Point_range_access<const PointRange, NamedParameters> access(points, np);
  const Operator_input in = read_operator_input(fn, access, Input_requirements{3, 3, true, true}, Normal_use::NONE);
  const Sorted_input sorted(in, ConcurrencyTag());
  return choose_normal_neighbors<ConcurrencyTag>(sorted.points, sorted.tree, medians);
}

}  // namespace ICon

#endif  // ICON_ESTIMATE_NORMAL_NEIGHBORS_H
