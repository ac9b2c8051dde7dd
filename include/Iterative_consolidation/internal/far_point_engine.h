// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Sample-noise removal (thesis section 3.4.3; ALGORITHMS.md section 5.6) on local arrays: a point p
// is far from the reference set U when min_{q in U} |p - q| > threshold, i.e. when the ball of
// radius `threshold` around p (closed: a reference point at exactly the threshold keeps p) holds no
// point of U. The driver calls it with U = the up-sampled points of iteration 0 and threshold = h,
// its flags marking the points it may remove (anchors are not tested). One Uniform_grid ball query
// per tested point, cells of the threshold; results per point, identical for any thread count.
#ifndef ICON_INTERNAL_FAR_POINT_ENGINE_H
#define ICON_INTERNAL_FAR_POINT_ENGINE_H

#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/types.h>

#include <Iterative_consolidation/internal/thread_buffers.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace ICon {
namespace internal {

/// Sets far[i] = 1 for every tested point (test == null: all) with no point of `reference_grid`
/// within `threshold`, 0 otherwise. `reference_grid` should have cells of `threshold` (any size is
/// correct). `order` (null: 0..n-1) is the visiting order, a permutation of the points (speed only).
/// Progress from the calling thread between chunks; false when cancelled (discard `far`).
template <typename ConcurrencyTag>
bool points_far_from(const Vec3_array& points, const Uniform_grid& reference_grid, double threshold,
                     const std::uint8_t* test, const Index* order, std::vector<std::uint8_t>& far, Progress& progress) {
  const std::size_t n = points.size();
  far.assign(n, 0);
  Per_thread<Ball_buffer> buffers;
  if (!progress.report(0.0)) return false;
  return for_each_chunk(
      n, [&](double f) { return progress.report(f); },
      [&](std::size_t first, std::size_t last) {
        for_each_index<ConcurrencyTag>(
            last - first,
            [&](std::size_t j) {
              const std::size_t i = order != nullptr ? std::size_t(order[first + j]) : first + j;
              if (test != nullptr && !test[i]) return;
              const std::size_t hits =
                  reference_grid.gather_in_ball(points[i], threshold, Uniform_grid::no_index, 0.0, buffers.local());
              far[i] = hits == 0 ? 1 : 0;
            },
            256);
      });
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_FAR_POINT_ENGINE_H
