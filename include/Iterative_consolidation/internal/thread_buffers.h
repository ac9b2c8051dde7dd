// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Per-thread scratch buffers for the parallel loops (DESIGN.md section 6: no allocation per query).
#ifndef ICON_INTERNAL_THREAD_BUFFERS_H
#define ICON_INTERNAL_THREAD_BUFFERS_H

#ifdef CGAL_LINKED_WITH_TBB
#include <tbb/enumerable_thread_specific.h>
#endif

namespace ICon {
namespace internal {

/// One `Buffer` per thread for the duration of an operation (the loops run on TBB workers). Each
/// grows to the largest query and is reused: no allocation per point after warm-up, and the memory
/// goes with the owner (a thread_local buffer would stay with the worker threads after the call, at
/// the size of the largest query ever made). Only scratch space: results never depend on which
/// thread's buffer served a point.
template <class Buffer>
class Per_thread {
 public:
  Buffer& local() {
#ifdef CGAL_LINKED_WITH_TBB
    return buffers_.local();
#else
    return buffer_;
#endif
  }

 private:
#ifdef CGAL_LINKED_WITH_TBB
  tbb::enumerable_thread_specific<Buffer> buffers_;
#else
  Buffer buffer_;
#endif
};

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_THREAD_BUFFERS_H
