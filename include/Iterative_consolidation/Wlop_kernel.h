// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The kernel policy of ICon::wlop_simplify_and_regularize() (ALGORITHMS.md sections 1.3-1.4).
#ifndef ICON_WLOP_KERNEL_H
#define ICON_WLOP_KERNEL_H

namespace ICon {

/// \ingroup PkgIconRef
/// Kernel policy of WLOP / OAWLOP (named parameter `wlop_kernel`).
enum class Wlop_kernel {
  /// The corrected thesis Eq. 3.3 (WLOP of Huang et al. 2009): L1 attraction theta / (v_j r)
  /// (1/r clamped at 0.2 h), repulsion w_q theta / r, h = 2 * neighbor_radius, sums over the ball
  /// of radius h / 2 (see wlop_support_cutoff). The default.
  WLOP,
  /// CGAL 5.5's `wlop_simplify_and_regularize_point_set` formula, reproduced exactly (for
  /// regression against CGAL): Gaussian-mean attraction, theta / r^2 repulsion, ball of radius
  /// neighbor_radius, CGAL's absolute epsilons.
  CGAL_COMPATIBLE
};

}  // namespace ICon

#endif  // ICON_WLOP_KERNEL_H
