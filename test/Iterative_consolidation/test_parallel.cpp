// Tests of internal/parallel.h, internal/random.h and internal/callback.h: loops visit every index
// once, reductions are bit-identical for any thread count, sorts of unique keys give one order,
// randomness is seeded and portable, and the progress callback reports and cancels.
#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/random.h>

#include <CGAL/tags.h>

#include <tbb/global_control.h>

#include <catch2/catch.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <functional>
#include <set>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_parallel_cpp {

using namespace ICon::internal;

TEST_CASE("parallel: for_each_index visits every index exactly once", "[parallel]") {
  const std::size_t n = 100003;
  std::vector<std::atomic<int>> hits(n);
  for (auto& h : hits) h = 0;
  for_each_index<CGAL::Parallel_tag>(n, [&](std::size_t i) { ++hits[i]; });
  for_each_index<CGAL::Sequential_tag>(n, [&](std::size_t i) { ++hits[i]; });
  for_each_index<CGAL::Parallel_if_available_tag>(n, [&](std::size_t i) { ++hits[i]; });
  std::size_t wrong = 0;
  for (auto& h : hits) wrong += (h != 3);
  CHECK(wrong == 0);
  STATIC_REQUIRE(is_parallel<CGAL::Parallel_tag>());
  STATIC_REQUIRE(!is_parallel<CGAL::Sequential_tag>());
}

TEST_CASE("parallel: deterministic_sum is bit-identical for any tag and thread count", "[parallel]") {
  // Terms of very different magnitudes make floating-point sums order-sensitive.
  const std::size_t n = 1000003;
  auto term = [](std::size_t i) { return std::sin(double(i)) * std::pow(10.0, double(i % 13) - 6.0); };
  const double seq = deterministic_sum<CGAL::Sequential_tag, double>(n, term);
  for (int threads : {1, 2, 3, 8}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    const double par = deterministic_sum<CGAL::Parallel_tag, double>(n, term);
    CHECK(par == seq);  // exact equality, not approximate
  }
  // and it is the sum (to rounding)
  double naive = 0.0;
  for (std::size_t i = 0; i < n; ++i) naive += term(i);
  CHECK(seq == Approx(naive).epsilon(1e-9));
}

TEST_CASE("parallel: sort_range sorts unique keys into one order for any tag and thread count", "[parallel]") {
  // Pairs (key, index): many equal keys, unique pairs, as the hole closure's edge lists.
  std::vector<std::pair<std::uint64_t, std::size_t>> base(200003);
  for (std::size_t i = 0; i < base.size(); ++i) base[i] = {(i * 2654435761u) % 1009, i};
  auto expected = base;
  std::sort(expected.begin(), expected.end());
  for (int threads : {1, 2, 4}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    auto v = base;
    sort_range<CGAL::Parallel_tag>(v.begin(), v.end(), std::less<>());
    CHECK(v == expected);
  }
  auto v = base;
  sort_range<CGAL::Sequential_tag>(v.begin(), v.end(), std::less<>());
  CHECK(v == expected);
  CHECK_FALSE(base == expected);  // the input was not sorted already
}

TEST_CASE("random: the same seed gives the same draws, different seeds differ", "[random]") {
  Random a(42), b(42), c(43);
  std::vector<std::uint64_t> da, db, dc;
  for (int i = 0; i < 100; ++i) {
    da.push_back(a.uniform_index(1000));
    db.push_back(b.uniform_index(1000));
    dc.push_back(c.uniform_index(1000));
  }
  CHECK(da == db);
  CHECK(da != dc);
  // std::mt19937_64 is specified by the standard: its 10000th output is fixed (N4659 29.6.5).
  std::mt19937_64 reference;
  reference.discard(9999);
  CHECK(reference() == 9981545732273789042ull);
}

TEST_CASE("random: uniform draws cover their range evenly", "[random]") {
  Random r(1);
  std::vector<int> counts(10, 0);
  double sum = 0.0;
  for (int i = 0; i < 100000; ++i) {
    ++counts[r.uniform_index(10)];
    const double u = r.uniform01();
    REQUIRE(u >= 0.0);
    REQUIRE(u < 1.0);
    sum += u;
  }
  for (int c : counts) CHECK(std::abs(c - 10000) < 500);  // ~5 sigma
  CHECK(sum / 100000 == Approx(0.5).margin(0.005));
}

TEST_CASE("random: random_subset draws distinct sorted indices, seeded", "[random]") {
  Random r1(7), r2(7);
  const auto s1 = random_subset(1000, 50, r1);
  const auto s2 = random_subset(1000, 50, r2);
  CHECK(s1 == s2);
  REQUIRE(s1.size() == 50);
  CHECK(std::set<std::size_t>(s1.begin(), s1.end()).size() == 50);
  CHECK(std::is_sorted(s1.begin(), s1.end()));
  CHECK(s1.back() < 1000);
  Random r3(7);
  CHECK(random_subset(10, 20, r3).size() == 10);  // m > n takes everything
  // the seed comes from the named parameter, with a fixed default
  CHECK(random_seed(ICon::parameters::random_seed(5u)) == 5u);
  CHECK(random_seed(ICon::parameters::default_values()) == default_random_seed);
}

TEST_CASE("callback: progress is reported in order and a cancel sticks", "[callback]") {
  std::vector<double> seen;
  std::function<bool(double)> cb = [&](double p) {
    seen.push_back(p);
    return p < 0.5;
  };
  Progress progress(ICon::parameters::callback(cb));
  CHECK(progress.report(0.25));
  CHECK_FALSE(progress.report(0.75));
  CHECK(progress.cancelled());
  CHECK_FALSE(progress.report(0.9));  // not called again after a cancel
  CHECK(seen == std::vector<double>{0.25, 0.75});

  // a sub-range maps its [0, 1] into the parent's interval
  seen.clear();
  Progress parent(ICon::parameters::callback(cb));
  Progress child(parent, 0.2, 0.4);
  CHECK(child.report(0.5));
  CHECK(seen.back() == Approx(0.3));
  CHECK(child.report(2.0));  // clamped to the end of its range
  CHECK(seen.back() == Approx(0.4));

  // no callback: never cancels
  Progress none(ICon::parameters::default_values());
  CHECK(none.report(1.0));
}

}  // namespace test_parallel_cpp
