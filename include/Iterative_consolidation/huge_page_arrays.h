// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Opt-in: the package's large working arrays on transparent huge pages (Linux). Off by default: a
// library does not make a process-wide memory decision for its user.
#ifndef ICON_HUGE_PAGE_ARRAYS_H
#define ICON_HUGE_PAGE_ARRAYS_H

#include <atomic>

namespace ICon {
namespace internal {
inline std::atomic<bool>& huge_page_arrays_flag() {
  static std::atomic<bool> flag{false};
  return flag;
}
}  // namespace internal

/// \ingroup PkgIconRef
/// \brief Asks that the working arrays the operators allocate from now on (points, normals, search
/// structures; blocks of 4 MiB and more) be mappings of their own, 2 MiB-aligned and advised
/// `MADV_HUGEPAGE`, so that Linux faults them in 2 MiB at a time. Measured on a 2-core VM: PCA
/// normals of 200k points 25% faster (doc/Iterative_consolidation/index.md, "Memory"). Effective
/// on Linux with transparent huge pages in `madvise` or `always` mode; elsewhere a no-op. Default:
/// off. Thread-safe; each array keeps the choice in force when it was created, so arrays created
/// before and after a change coexist and are each freed the way they were allocated.
inline void set_huge_page_arrays(bool enabled) {
  internal::huge_page_arrays_flag().store(enabled);
}

/// Whether new working arrays use huge pages (see set_huge_page_arrays()).
inline bool huge_page_arrays() {
  return internal::huge_page_arrays_flag().load();
}

}  // namespace ICon

#endif  // ICON_HUGE_PAGE_ARRAYS_H
