// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// internal/memory.h: large blocks are huge-page aligned (Linux), small ones are ordinary, and the
// arrays behave as std::vector whatever the size.
#include <Iterative_consolidation/huge_page_arrays.h>
#include <Iterative_consolidation/internal/memory.h>
#include <Iterative_consolidation/internal/types.h>

#include <catch2/catch.hpp>

#include <cstdint>
#include <numeric>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_memory_cpp {

using ICon::internal::Array;
using ICon::internal::huge_page_size;
using ICon::internal::huge_page_threshold;
using ICon::internal::Vec3;
using ICon::internal::Vec3_array;

TEST_CASE("memory: huge pages are opt-in, large arrays are huge-page aligned and behave as vectors", "[memory]") {
  REQUIRE_FALSE(ICon::huge_page_arrays());  // the default: off
  {
    Array<double> plain(huge_page_threshold / sizeof(double) + 3);
    CHECK_FALSE(plain.get_allocator().huge);
  }
  ICon::set_huge_page_arrays(true);
  const std::size_t small = 1000, large = huge_page_threshold / sizeof(double) + 3;
  Array<double> a(small), b(large);
  std::iota(a.begin(), a.end(), 0.0);
  std::iota(b.begin(), b.end(), 0.0);
  CHECK(a[small - 1] == double(small - 1));
  CHECK(b[large - 1] == double(large - 1));
#ifdef ICON_HAS_HUGE_PAGE_ADVICE
  CHECK(reinterpret_cast<std::uintptr_t>(b.data()) % huge_page_size == 0);
#endif
  // Growth crosses the threshold and copies the contents (allocate/deallocate pairs by size).
  Array<double> c;
  for (std::size_t i = 0; i < large; ++i) c.push_back(double(i));
  CHECK(c == b);
  c.shrink_to_fit();
  c.resize(10);
  c.shrink_to_fit();
  CHECK(c.size() == 10);
  CHECK(c[9] == 9.0);
  // The working point arrays use it.
  Vec3_array p(huge_page_threshold / sizeof(Vec3) + 1, Vec3(1, 2, 3));
  CHECK(p.back() == Vec3(1, 2, 3));
#ifdef ICON_HAS_HUGE_PAGE_ADVICE
  CHECK(reinterpret_cast<std::uintptr_t>(p.data()) % huge_page_size == 0);
#endif
  // An array made before the switch and one made after coexist, copy and swap; each block is
  // freed by the allocator that made it.
  ICon::set_huge_page_arrays(false);
  Array<double> d(large, 1.0);
  CHECK_FALSE(d.get_allocator().huge);
  std::swap(b, d);
  CHECK(b.get_allocator() != d.get_allocator());
  d = b;
  CHECK_FALSE(d.get_allocator().huge);
  CHECK(d[large - 1] == 1.0);
}

}  // namespace test_memory_cpp
