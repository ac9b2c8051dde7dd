// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The orientation policies of ICon::orient_normals() and its report (ALGORITHMS.md section 7).

#ifndef ICON_ORIENTATION_POLICY_H
#define ICON_ORIENTATION_POLICY_H

#include <cstddef>

namespace ICon {

/// \ingroup PkgIconNormals
/// The orientation policies of `orient_normals()` (option `orientation_policy`).
enum class Orientation_policy {
  /// Hoppe et al. 1992: minimum spanning tree of the symmetrised kNN graph with edge cost
  /// 1 - |n_i . n_j| + s_ij (s_ij: steepness of the edge, see internal::edge_steepness), signs
  /// propagated along the tree, then a sign post-pass (relaxation and subtree flips). The default.
  MINIMUM_SPANNING_TREE,
  /// In the spirit of [HLZ*09] (ALGORITHMS.md 7.2): priority-driven propagation in which fronts stop
  /// at thin features (regions on either side are then related by a vote over all their edges, with
  /// the "back to back" rule across the feature), alternated with orientation-aware PCA, which also
  /// re-estimates the normals.
  PRIORITY_PROPAGATION
};

/// \ingroup PkgIconNormals
/// What `orient_normals()` did.
struct Orientation_report {
  /// Connected components of the neighbour graph; each was oriented (and seeded outward) on its own.
  std::size_t number_of_components = 0;
  /// Components whose outward direction could not be decided from their own geometry (an open
  /// sheet, a plane); they were oriented away from the centroid of the whole cloud, or, failing
  /// that, so that their highest point's normal points up (+z), as CGAL does.
  std::size_t number_of_ambiguous_components = 0;
  /// Graph edges recognised as joining two facing sheets of a thin feature (PRIORITY_PROPAGATION only).
  std::size_t number_of_thin_feature_edges = 0;
  /// Patches negated by the last pass (PRIORITY_PROPAGATION only): whole regions that the
  /// propagation left on the wrong side of a thin part, found by their dipole couplings.
  std::size_t number_of_flipped_patches = 0;
};

}  // namespace ICon

#endif  // ICON_ORIENTATION_POLICY_H
