// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Parallel loops dispatched on CGAL's ConcurrencyTag, and reductions whose result does not depend
// on the number of threads (DESIGN.md section 7): work is cut into blocks of a fixed size, each
// block is reduced sequentially, and the block results are combined in block order.
#ifndef ICON_INTERNAL_PARALLEL_H
#define ICON_INTERNAL_PARALLEL_H

#include <CGAL/tags.h>

#include <algorithm>
#include <cstddef>
#include <type_traits>
#include <vector>

#ifdef CGAL_LINKED_WITH_TBB
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>
#include <tbb/task_group.h>
#endif

namespace ICon {
namespace internal {

/// True when `ConcurrencyTag` asks for (and the build provides) parallel execution.
/// `CGAL::Parallel_tag` without TBB is a configuration error, as in CGAL.
template <typename ConcurrencyTag>
constexpr bool is_parallel() {
#ifdef CGAL_LINKED_WITH_TBB
  return std::is_convertible<ConcurrencyTag, CGAL::Parallel_tag>::value;
#else
  static_assert(!std::is_same<ConcurrencyTag, CGAL::Parallel_tag>::value,
                "Parallel_tag needs TBB: define CGAL_LINKED_WITH_TBB and link TBB");
  return false;
#endif
}

/// Calls `f(i)` for every i in [0, n). Iterations must be independent (write only to slot i).
/// `grain` is the smallest chunk handed to one thread.
template <typename ConcurrencyTag, typename F>
void for_each_index(std::size_t n, F&& f, std::size_t grain = 256) {
#ifdef CGAL_LINKED_WITH_TBB
  if constexpr (is_parallel<ConcurrencyTag>()) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i) f(i);
    });
    return;
  }
#endif
  (void)grain;
  for (std::size_t i = 0; i < n; ++i) f(i);
}

/// Calls `f(begin, end)` on consecutive blocks covering [0, n); the blocks are the same for any
/// thread count (their size is `block`), which is what the deterministic reductions rely on.
template <typename ConcurrencyTag, typename F>
void for_each_block(std::size_t n, std::size_t block, F&& f) {
  const std::size_t blocks = (n + block - 1) / block;
  for_each_index<ConcurrencyTag>(
      blocks, [&](std::size_t b) { f(b * block, std::min(n, (b + 1) * block)); }, 1);
}

/// Sorts [begin, end) by `less`, in parallel with a parallel `ConcurrencyTag`. The order is the same
/// for any thread count only when no two elements are equivalent under `less` unless equal in
/// full (e.g. keys made unique by an index): the caller's duty.
template <typename ConcurrencyTag, typename It, typename Less>
void sort_range(It begin, It end, Less less) {
#ifdef CGAL_LINKED_WITH_TBB
  if constexpr (is_parallel<ConcurrencyTag>()) {
    tbb::parallel_sort(begin, end, less);
    return;
  }
#endif
  std::sort(begin, end, less);
}

/// Runs `f()` on the calling thread and, with a parallel `ConcurrencyTag`, `g()` beside it on
/// another thread when one is free (each may run parallel loops of its own); else `f()` then
/// `g()`. They must not write the same data. `f` stays on the caller's thread because the large
/// arrays it allocates then come from the caller's malloc arena: run on a worker thread, the
/// normals' orientation left 54 MB free in the worker's arena that the later stages, on the
/// caller's thread, could not use (the 200k bench scan's peak growth 652 -> 827 bytes per point).
template <typename ConcurrencyTag, typename F, typename G>
void invoke_both(F&& f, G&& g) {
#ifdef CGAL_LINKED_WITH_TBB
  if constexpr (is_parallel<ConcurrencyTag>()) {
    tbb::task_group group;
    group.run(g);
    try {
      f();
    } catch (...) {
      group.wait();
      throw;
    }
    group.wait();
    return;
  }
#endif
  f();
  g();
}

/// Block size of the deterministic reductions: fixed, so results never depend on threads.
constexpr std::size_t reduction_block = 4096;

/// Sum of `value(i)` for i in [0, n), bit-identical for any ConcurrencyTag and thread count.
/// `T` must support `T{}` (zero) and `+=`.
template <typename ConcurrencyTag, typename T, typename F>
T deterministic_sum(std::size_t n, F&& value) {
  const std::size_t blocks = (n + reduction_block - 1) / reduction_block;
  std::vector<T> partial(blocks, T{});
  for_each_block<ConcurrencyTag>(n, reduction_block, [&](std::size_t b, std::size_t e) {
    T s{};
    for (std::size_t i = b; i < e; ++i) s += value(i);
    partial[b / reduction_block] = s;
  });
  T total{};
  for (const T& s : partial) total += s;
  return total;
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_PARALLEL_H
