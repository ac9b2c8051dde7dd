// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Allocation of the large working arrays (points, normals, search structures).
//
// Every operator copies its input into fresh arrays of several MiB (DESIGN.md section 5). Fresh
// memory from the system is faulted in 4 KiB page by page on first touch, and on virtual machines a
// page fault costs microseconds: measured on the development VM (2 cores, Debian 12, glibc 2.36),
// estimate_pca_normals on 200k points spent a quarter of its time in page faults (0.194 s; 0.143 s
// once the same process was run with glibc's allocator kept from returning memory to the system).
// Large_array_allocator asks Linux for transparent huge pages on blocks of at least
// `huge_page_threshold`: the block is a mapping of its own, aligned to 2 MiB and advised
// MADV_HUGEPAGE, so that it is faulted in 2 MiB at a time (measured: aligned_alloc from malloc's
// heap instead made WLOP at 200k 7% slower when it ran after other allocations in the process). This needs THP in "madvise" or "always" mode (Debian's default is
// madvise); otherwise, and on other systems, the advice is a no-op and the allocator is malloc's.
// The extra memory is at most one huge page per block (the rounding of the size).
// Opt-in (ICon::set_huge_page_arrays(), default off): the choice is held by each allocator object,
// taken when it is created, and travels with the memory it allocated (the propagate_on_container_*
// traits), so one type serves every translation unit (no macro, no ODR question) and every block is
// freed the way it was allocated.
#ifndef ICON_INTERNAL_MEMORY_H
#define ICON_INTERNAL_MEMORY_H

#include <cstddef>
#include <cstdint>
#include <limits>
#include <new>
#include <vector>

#include <Iterative_consolidation/huge_page_arrays.h>

#include <type_traits>

#if defined(__linux__)
#include <sys/mman.h>
#define ICON_HAS_HUGE_PAGE_ADVICE 1
#endif

namespace ICon {
namespace internal {

/// Size of a transparent huge page on x86-64 and of the alignment used for large blocks.
constexpr std::size_t huge_page_size = std::size_t(2) << 20;
/// Blocks from this size on are huge-page aligned and advised (rounding them up to a multiple of
/// huge_page_size costs at most 50% at the threshold, typically a few %).
constexpr std::size_t huge_page_threshold = std::size_t(4) << 20;

/// \brief std::allocator for small blocks and by default; with huge pages chosen
/// (set_huge_page_arrays() when the allocator was created), 2 MiB-aligned, MADV_HUGEPAGE-advised
/// blocks from huge_page_threshold on (Linux).
template <class T>
struct Large_array_allocator {
  using value_type = T;
  // The choice travels with the memory: containers copy, move and swap their allocator with it.
  using propagate_on_container_copy_assignment = std::true_type;
  using propagate_on_container_move_assignment = std::true_type;
  using propagate_on_container_swap = std::true_type;

  Large_array_allocator() noexcept : huge(huge_page_arrays()) {}
  template <class U>
  Large_array_allocator(const Large_array_allocator<U>& other) noexcept : huge(other.huge) {}

  bool huge;  ///< large blocks on huge pages

  T* allocate(std::size_t n) {
    if (n > std::numeric_limits<std::size_t>::max() / sizeof(T)) throw std::bad_array_new_length();
    const std::size_t bytes = n * sizeof(T);
#ifdef ICON_HAS_HUGE_PAGE_ADVICE
    if (huge && bytes >= huge_page_threshold) {
      // A mapping of its own (not malloc's heap, whose mappings the advice would split), trimmed to
      // a 2 MiB-aligned window of the rounded size.
      const std::size_t size = rounded(bytes);
      void* raw = ::mmap(nullptr, size + huge_page_size, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
      if (raw == MAP_FAILED) throw std::bad_alloc();
      char* const base = static_cast<char*>(raw);
      const std::uintptr_t misalign = reinterpret_cast<std::uintptr_t>(base) % huge_page_size;
      char* const start = misalign == 0 ? base : base + (huge_page_size - misalign);
      if (start != base) ::munmap(base, std::size_t(start - base));
      char* const end = base + size + huge_page_size;
      if (end != start + size) ::munmap(start + size, std::size_t(end - (start + size)));
      ::madvise(start, size, MADV_HUGEPAGE);  // advice only: failure leaves normal pages
      return reinterpret_cast<T*>(start);
    }
#endif
    return std::allocator<T>().allocate(n);
  }

  void deallocate(T* p, std::size_t n) noexcept {
#ifdef ICON_HAS_HUGE_PAGE_ADVICE
    if (huge && n * sizeof(T) >= huge_page_threshold) {
      ::munmap(static_cast<void*>(p), rounded(n * sizeof(T)));
      return;
    }
#endif
    std::allocator<T>().deallocate(p, n);
  }

  /// A large block's size rounded up to whole huge pages.
  static std::size_t rounded(std::size_t bytes) {
    return (bytes + huge_page_size - 1) / huge_page_size * huge_page_size;
  }

  template <class U>
  bool operator==(const Large_array_allocator<U>& other) const noexcept {
    return huge == other.huge;
  }
  template <class U>
  bool operator!=(const Large_array_allocator<U>& other) const noexcept {
    return huge != other.huge;
  }
};

/// A std::vector of the package's working data (large_array_allocator).
template <class T>
using Array = std::vector<T, Large_array_allocator<T>>;

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_MEMORY_H
