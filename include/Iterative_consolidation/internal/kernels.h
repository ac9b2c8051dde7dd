// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The weight kernels shared by the operators, each written once:
//  - theta(r) = exp(-16 r^2 / h^2), the WLOP / LOP Gaussian of support h (thesis Eq. 3.2;
//    ALGORITHMS.md 1.1-1.3). With R = h / 2 (the `neighbor_radius` of the WLOP family) it is
//    exp(-4 r^2 / R^2), CGAL's kernel for the same R. Used by WLOP's sums and densities, by the
//    reference orientation of particles (Algorithm 2, erratum E16), and by the repulsion terms.
#ifndef ICON_INTERNAL_KERNELS_H
#define ICON_INTERNAL_KERNELS_H

#include <Iterative_consolidation/internal/fast_exp.h>
#include <Iterative_consolidation/internal/neighbor_search.h>

#include <cmath>
#include <cstddef>

namespace ICon {
namespace internal {

/// The exponent of theta: theta(r) = exp(theta_exponent * r^2 / h^2) (thesis Eq. 3.2).
constexpr double theta_exponent = -16.0;

/// c such that theta(r) = exp(c r^2) for support h.
inline double theta_coefficient(double h) {
  return theta_exponent / (h * h);
}

/// The same for the ball radius R = h / 2 of the WLOP sums: exp(-4 r^2 / R^2) (CGAL's form).
inline double theta_coefficient_of_radius(double R) {
  return theta_coefficient(2.0 * R);
}

/// theta(r) for a squared distance; h <= 0 means unweighted (1).
inline double theta_weight(double squared_distance, double h) {
  return h > 0.0 ? std::exp(theta_coefficient(h) * squared_distance) : 1.0;
}

/// theta = exp(c d2) of every point gathered in `buf`, into buf.values(); returns init + their sum,
/// accumulated in the buffer's order (the density sums 1 + sum theta). Callers gather a ball of
/// radius R with c = -4 / R^2, so c d2 lies in [-4 (1 + 2^-50), 0]: fast_exp's domain (within 1 ulp
/// of std::exp, vectorised).
inline double gaussian_weights(Ball_buffer& buf, double c, double init) {
  double* v = buf.values();
  const std::size_t n = buf.size();
  scaled_exp_array(buf.squared_distances(), c, v, n);
  double sum = init;
  for (std::size_t k = 0; k < n; ++k) sum += v[k];
  return sum;
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_KERNELS_H
