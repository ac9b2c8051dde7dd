// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// internal/neighbor_search.h against brute force: same index sets for ball queries, same
// (index, squared distance) sequences for kNN under the (distance, index) tie rule. Exact
// comparisons: every engine computes distances with internal::squared_distance, as the reference does.
#include <Iterative_consolidation/internal/neighbor_search.h>

#include <CGAL/tags.h>

#include <catch2/catch.hpp>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <utility>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_neighbor_search_cpp {

namespace {

using ICon::internal::Index;
using ICon::internal::Kd_tree;
using ICon::internal::Knn_buffer;
using ICon::internal::Neighbor;
using ICon::internal::squared_distance;
using ICon::internal::Uniform_grid;
using ICon::internal::Vec3;
using ICon::internal::Vec3_array;

// ------------------------------------------------------------------------------------ data sets

Vec3_array uniform_box(std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Vec3_array p(n);
  for (auto& x : p) x = Vec3(u(rng), u(rng), 0.5 * u(rng));
  return p;
}

Vec3_array clustered(std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  Vec3_array centres(5);
  for (auto& c : centres) c = Vec3(u(rng), u(rng), u(rng));
  Vec3_array p(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double sigma = (i % 5 == 0) ? 1e-3 : 0.05;  // one very tight cluster
    p[i] = centres[i % 5] + sigma * Vec3(g(rng), g(rng), g(rng));
  }
  return p;
}

Vec3_array sphere_surface(std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Vec3_array p(n);
  for (auto& x : p) {
    Vec3 v(g(rng), g(rng), g(rng));
    x = v.normalized();
  }
  return p;
}

// Each point repeated 1 to 3 times, interleaved.
Vec3_array with_duplicates(const Vec3_array& base) {
  Vec3_array p;
  for (std::size_t i = 0; i < base.size(); ++i)
    for (std::size_t r = 0; r <= i % 3; ++r) p.push_back(base[i]);
  for (std::size_t i = 0; i < base.size(); i += 7) p.push_back(base[i]);  // far-apart repeats
  return p;
}

Vec3_array planar_tilted(std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Vec3 e1 = Vec3(1, 1, 0).normalized(), e2 = Vec3(-1, 1, 2).normalized();
  Vec3_array p(n);
  for (auto& x : p) x = u(rng) * e1 + u(rng) * e2;
  return p;
}

Vec3_array planar_axis(std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Vec3_array p(n);
  for (auto& x : p) x = Vec3(u(rng), u(rng), 0.25);
  return p;
}

Vec3_array collinear_diagonal(std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Vec3_array p(n);
  for (auto& x : p) x = u(rng) * Vec3(1.0, 2.0, -3.0);
  return p;
}

Vec3_array collinear_axis(std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Vec3_array p(n);
  for (auto& x : p) x = Vec3(2.0, u(rng), -1.0);
  return p;
}

// Regular lattice: many exactly tied distances, which exercises the (distance, index) tie rule.
Vec3_array lattice(int side, double spacing, const Vec3& offset) {
  Vec3_array p;
  for (int i = 0; i < side; ++i)
    for (int j = 0; j < side; ++j)
      for (int k = 0; k < side; ++k) p.push_back(offset + spacing * Vec3(i, j, k));
  return p;
}

Vec3_array transformed(Vec3_array p, double scale, const Vec3& offset) {
  for (auto& x : p) x = offset + scale * x;
  return p;
}

double bbox_diagonal(const Vec3_array& p) {
  Vec3 lo = p[0], hi = p[0];
  for (const auto& x : p) {
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  return (hi - lo).norm();
}

// Queries: some data points (exact hits, self and duplicates), random points around the bounding
// box, and a far-away point.
Vec3_array make_queries(const Vec3_array& p, std::size_t count, unsigned seed) {
  std::mt19937_64 rng(seed);
  Vec3 lo = p[0], hi = p[0];
  for (const auto& x : p) {
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  const Vec3 margin = Vec3::Constant(0.1 * (hi - lo).norm());
  Vec3_array q;
  for (std::size_t i = 0; i < count / 2; ++i) q.push_back(p[rng() % p.size()]);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  while (q.size() + 1 < count) {
    const Vec3 t(u(rng), u(rng), u(rng));
    q.push_back(lo - margin + t.cwiseProduct(hi - lo + 2 * margin));
  }
  q.push_back(hi + 10.0 * margin + Vec3::Constant(1.0));
  return q;
}

// ------------------------------------------------------------------------------------ references

std::vector<Index> brute_ball(const Vec3_array& p, const Vec3& q, double r, Index self) {
  std::vector<Index> out;
  const double r2 = r * r;
  if (!(r >= 0.0)) return out;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (Index(i) != self && squared_distance(p[i], q) <= r2) out.push_back(Index(i));
  return out;
}

std::vector<std::pair<Index, double>> brute_knn(const Vec3_array& p, const Vec3& q, std::size_t k, Index self) {
  std::vector<std::pair<double, Index>> all;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (Index(i) != self) all.emplace_back(squared_distance(p[i], q), Index(i));
  std::sort(all.begin(), all.end());
  std::vector<std::pair<Index, double>> out;
  for (std::size_t j = 0; j < std::min(k, all.size()); ++j) out.emplace_back(all[j].second, all[j].first);
  return out;
}

// Grid result, sorted by index; also checks the reported distances and that nothing is repeated.
std::vector<Index> grid_ball(const Uniform_grid& g, const Vec3_array& p, const Vec3& q, double r, Index self,
                             bool& distances_ok) {
  std::vector<Index> out;
  auto f = [&](Index i, double d2) {
    out.push_back(i);
    if (i >= p.size() || d2 != squared_distance(p[i], q)) distances_ok = false;
  };
  if (self == Kd_tree::no_index)
    g.for_each_in_ball(q, r, f);
  else
    g.for_each_in_ball_excluding(q, self, r, f);
  std::sort(out.begin(), out.end());
  if (std::adjacent_find(out.begin(), out.end()) != out.end()) distances_ok = false;
  return out;
}

std::vector<std::pair<Index, double>> as_pairs(const Knn_buffer& b) {
  std::vector<std::pair<Index, double>> out;
  for (const Neighbor& nb : b) out.emplace_back(nb.index, nb.squared_distance);
  return out;
}

// Radii: 0, small (a few neighbours), medium, and one covering everything.
std::vector<double> test_radii(const Vec3_array& p) {
  const double diag = bbox_diagonal(p);
  const double spacing = diag / std::cbrt(double(p.size()));
  return {0.0, 0.5 * spacing, 2.0 * spacing, 0.1 * diag, 2.0 * diag + 1.0};
}

void check_ball_against_brute_force(const Vec3_array& p, const std::string& name, std::size_t n_queries = 60) {
  INFO("data set: " << name << " (" << p.size() << " points)");
  const Vec3_array queries = make_queries(p, n_queries, 7);
  for (double r : test_radii(p)) {
    INFO("radius " << r);
    for (double cell : {r, 2.0 * r, 0.5 * r}) {
      Uniform_grid g(p.data(), p.size(), cell);
      std::size_t mismatches = 0, total = 0;
      bool distances_ok = true;
      for (std::size_t qi = 0; qi < queries.size(); ++qi) {
        const Vec3& q = queries[qi];
        total += brute_ball(p, q, r, Kd_tree::no_index).size();
        if (grid_ball(g, p, q, r, Kd_tree::no_index, distances_ok) != brute_ball(p, q, r, Kd_tree::no_index))
          ++mismatches;
        const Index self = Index(qi % p.size());
        if (grid_ball(g, p, p[self], r, self, distances_ok) != brute_ball(p, p[self], r, self)) ++mismatches;
      }
      INFO("cell size " << cell << ", hashed " << g.is_hashed());
      CHECK(mismatches == 0);
      CHECK(distances_ok);
      // Sanity of the reference itself: a radius over twice the diagonal covers the whole set for
      // every query inside the margin (all but the far-away one).
      if (r > bbox_diagonal(p)) CHECK(total >= (queries.size() - 1) * p.size());
    }
  }
}

void check_knn_against_brute_force(const Vec3_array& p, const std::string& name, std::size_t n_queries = 60) {
  INFO("data set: " << name << " (" << p.size() << " points)");
  const Vec3_array queries = make_queries(p, n_queries, 11);
  for (std::size_t leaf : {std::size_t(1), std::size_t(4), Kd_tree::default_leaf_size}) {
    Kd_tree tree(p.data(), p.size(), leaf);
    Knn_buffer buf;
    // Up to Kd_tree::max_k_sorted_insertion the sorted-insertion path, above it the heap path (on the
    // sets larger than that).
    constexpr std::size_t last_sorted = Kd_tree::max_k_sorted_insertion;
    for (std::size_t k :
         {std::size_t(1), std::size_t(2), std::size_t(20), std::size_t(48), std::size_t(49), std::size_t(100),
          last_sorted, last_sorted + 1, last_sorted + 100, p.size() - 1, p.size(), p.size() + 5}) {
      INFO("leaf size " << leaf << ", k " << k);
      std::size_t mismatches = 0;
      for (std::size_t qi = 0; qi < queries.size(); ++qi) {
        tree.knn(queries[qi], k, buf);
        if (as_pairs(buf) != brute_knn(p, queries[qi], k, Kd_tree::no_index)) ++mismatches;
        const Index self = Index((qi * 7919) % p.size());
        tree.knn_excluding(p[self], self, k, buf);
        if (as_pairs(buf) != brute_knn(p, p[self], k, self)) ++mismatches;
        if (buf.size() != std::min(k, p.size() - 1)) ++mismatches;
      }
      CHECK(mismatches == 0);
    }
  }
}

struct Named_set {
  std::string name;
  Vec3_array points;
};

std::vector<Named_set> all_sets() {
  return {
      {"uniform box", uniform_box(3000, 1)},
      {"clustered", clustered(3000, 2)},
      {"sphere surface", sphere_surface(3000, 3)},
      {"duplicates", with_duplicates(sphere_surface(1200, 4))},
      {"tilted plane", planar_tilted(3000, 5)},
      {"axis-aligned plane", planar_axis(3000, 6)},
      {"diagonal line", collinear_diagonal(2000, 7)},
      {"axis-aligned line", collinear_axis(2000, 8)},
      {"lattice, tiny spacing 1e-6", lattice(12, 1e-6, Vec3(0.0, 0.0, 0.0))},
      {"lattice, spacing 1e-6 at offset 1e6", lattice(10, 1e-6, Vec3(1e6, -1e6, 1e6))},
      {"sphere at offset 1e6", transformed(sphere_surface(2000, 9), 1.0, Vec3(1e6, 1e6, -1e6))},
      {"sphere scaled 1e-6", transformed(sphere_surface(2000, 10), 1e-6, Vec3::Zero())},
      {"sphere scaled 1e6", transformed(sphere_surface(2000, 11), 1e6, Vec3(3e6, 0, 0))},
  };
}

/// all_sets() and 300 coincident points far from the origin.
std::vector<Named_set> all_sets_and_coincident() {
  std::vector<Named_set> sets = all_sets();
  sets.push_back({"coincident", Vec3_array(300, Vec3(1e6, 2.5, -3.0))});
  return sets;
}

}  // namespace

TEST_CASE("neighbor_search: ball queries equal brute force", "[neighbor_search]") {
  for (const Named_set& s : all_sets()) check_ball_against_brute_force(s.points, s.name);
}

TEST_CASE("neighbor_search: kNN equals brute force with (distance, index) ties", "[neighbor_search]") {
  for (const Named_set& s : all_sets()) check_knn_against_brute_force(s.points, s.name);
}

TEST_CASE("neighbor_search: chained kNN (Knn_chain, Grid_knn_cursor) equals brute force", "[neighbor_search]") {
  // The bounds and start radii come from the previous query of the chain: sequences of nearby
  // queries (the points in their order and sorted along x), then the scattered queries of
  // make_queries (far jumps, the far-away point), with k changing in between.
  const std::vector<Named_set> sets = all_sets_and_coincident();
  for (const Named_set& s : sets) {
    const Vec3_array& p = s.points;
    INFO("data set: " << s.name << " (" << p.size() << " points)");
    Vec3_array sorted = p;
    std::sort(sorted.begin(), sorted.end(), [](const Vec3& a, const Vec3& b) { return a.x() < b.x(); });
    Vec3_array queries(p.begin(), p.begin() + std::ptrdiff_t(std::min<std::size_t>(p.size(), 150)));
    queries.insert(queries.end(), sorted.begin(),
                   sorted.begin() + std::ptrdiff_t(std::min<std::size_t>(p.size(), 150)));
    const Vec3_array scattered = make_queries(p, 40, 13);
    queries.insert(queries.end(), scattered.begin(), scattered.end());
    const Kd_tree tree(p.data(), p.size());
    const double spacing = bbox_diagonal(p) / std::cbrt(double(p.size()));
    for (double cell : {spacing, 4.0 * spacing}) {
      const Uniform_grid grid(p.data(), p.size(), cell, 4);
      for (std::size_t k : {std::size_t(1), std::size_t(19), std::size_t(21), p.size(), p.size() + 5}) {
        INFO("k " << k << ", grid cell " << cell);
        ICon::internal::Knn_chain chain;
        ICon::internal::Grid_knn_cursor cursor(grid);
        Knn_buffer a, b;
        std::size_t mismatches = 0;
        for (std::size_t qi = 0; qi < queries.size(); ++qi) {
          const std::size_t kq = (qi % 50 == 49) ? k + 1 : k;  // a k change resets the chain's bound
          const auto expected = brute_knn(p, queries[qi], kq, Kd_tree::no_index);
          chain.knn(tree, queries[qi], kq, a);
          cursor.knn(queries[qi], kq, b);
          mismatches += (as_pairs(a) != expected) + (as_pairs(b) != expected);
        }
        CHECK(mismatches == 0);
      }
    }
  }
}

TEST_CASE("neighbor_search: Growing_kd_index equals brute force as its point array grows", "[neighbor_search]") {
  // The refinement's pattern: a large set, then passes that append a few points each; the second
  // tree alone is rebuilt until it outgrows the rebuild fraction. Queries at the points themselves
  // (excluding them, as the fans do) and elsewhere, k from 1 to beyond the set's size.
  const std::vector<Named_set> sets = all_sets_and_coincident();
  for (const Named_set& s : sets) {
    const Vec3_array& all = s.points;
    INFO("data set: " << s.name << " (" << all.size() << " points)");
    if (all.size() < 8) continue;
    ICon::internal::Growing_kd_index index;
    std::size_t n = all.size() / 2, rebuilt_alone = 0;
    std::size_t mismatches = 0;
    while (true) {
      index.update<CGAL::Parallel_tag>(all.data(), n, 0.125);
      const Vec3_array part(all.begin(), all.begin() + std::ptrdiff_t(n));
      Knn_buffer out, scratch;
      for (std::size_t k : {std::size_t(1), std::size_t(16), n + 3}) {
        for (std::size_t i = 0; i < n; i += std::max<std::size_t>(1, n / 40)) {
          index.knn_excluding(part[i], Index(i), k, out, scratch);
          mismatches += as_pairs(out) != brute_knn(part, part[i], k, Index(i));
        }
        for (const Vec3& q : make_queries(part, 10, 7)) {
          index.knn(q, k, out, scratch);
          mismatches += as_pairs(out) != brute_knn(part, q, k, Kd_tree::no_index);
        }
      }
      if (n == all.size()) break;
      const std::size_t grow = std::max<std::size_t>(1, all.size() / 25);
      rebuilt_alone += double(n + grow - all.size() / 2) <= 0.125 * double(all.size() / 2);
      n = std::min(all.size(), n + grow);
    }
    CHECK(mismatches == 0);
    CHECK(rebuilt_alone > 0);  // the second tree was exercised
  }
}

TEST_CASE("neighbor_search: degenerate point sets", "[neighbor_search]") {
  SECTION("all points coincident") {
    const Vec3_array p(500, Vec3(1e6, 2.5, -3.0));
    check_ball_against_brute_force(p, "coincident", 10);
    check_knn_against_brute_force(p, "coincident", 10);
    Uniform_grid g(p.data(), p.size(), 0.0);
    CHECK(g.count_in_ball(p[0], 0.0) == p.size());
    Kd_tree t(p.data(), p.size());
    Knn_buffer b;
    t.knn_excluding(p[3], 3, 5, b);
    REQUIRE(b.size() == 5);
    CHECK(b[0].index == 0);
    CHECK(b[3].index == 4);  // 3 skipped, ties by index
    CHECK(b[4].squared_distance == 0.0);
  }
  SECTION("single point and empty set") {
    const Vec3_array one{Vec3(1, 2, 3)};
    Uniform_grid g(one.data(), 1, 0.1);
    CHECK(g.count_in_ball(Vec3(1, 2, 3), 0.0) == 1);
    CHECK(g.count_in_ball(Vec3(1, 2, 3.2), 0.1) == 0);
    std::size_t visited = 0;
    g.for_each_in_ball_excluding(Vec3(1, 2, 3), 0, 1.0, [&](Index, double) { ++visited; });
    CHECK(visited == 0);
    Kd_tree t(one.data(), 1);
    Knn_buffer b;
    t.knn(Vec3(0, 0, 0), 3, b);
    REQUIRE(b.size() == 1);
    CHECK(b[0].index == 0);
    t.knn_excluding(Vec3(1, 2, 3), 0, 3, b);
    CHECK(b.empty());
    t.knn(Vec3(0, 0, 0), 0, b);
    CHECK(b.empty());

    Uniform_grid ge(nullptr, 0, 1.0);
    CHECK(ge.count_in_ball(Vec3(0, 0, 0), 1e30) == 0);
    Kd_tree te(nullptr, 0);
    te.knn(Vec3(0, 0, 0), 4, b);
    CHECK(b.empty());
  }
  SECTION("negative radius reports nothing") {
    const Vec3_array p = uniform_box(100, 3);
    Uniform_grid g(p.data(), p.size(), 0.1);
    CHECK(g.count_in_ball(p[0], -1.0) == 0);
  }
}

TEST_CASE("neighbor_search: hashed and dense cell indices are both exercised", "[neighbor_search]") {
  // A thin diagonal line with a small cell would need ~1e9 dense cells: it must go hashed and keep
  // its cell count bounded by the number of points.
  const Vec3_array line = collinear_diagonal(3000, 21);
  Uniform_grid g(line.data(), line.size(), bbox_diagonal(line) / 1000.0);
  CHECK(g.is_hashed());
  CHECK(g.cell_count() <= line.size());
  {
    // Hashed index against brute force, including the huge-radius path that walks the cells.
    const double c = g.cell_size();
    const Vec3_array queries = make_queries(line, 60, 23);
    std::size_t mismatches = 0;
    bool ok = true;
    for (double r : {0.0, 0.5 * c, c, 7.0 * c, 2.0 * bbox_diagonal(line)})
      for (std::size_t qi = 0; qi < queries.size(); ++qi) {
        if (grid_ball(g, line, queries[qi], r, Kd_tree::no_index, ok) !=
            brute_ball(line, queries[qi], r, Kd_tree::no_index))
          ++mismatches;
        const Index self = Index(qi * 13);
        if (grid_ball(g, line, line[self], r, self, ok) != brute_ball(line, line[self], r, self)) ++mismatches;
      }
    CHECK(mismatches == 0);
    CHECK(ok);
  }
  const Vec3_array tilted = planar_tilted(3000, 24);
  Uniform_grid gt(tilted.data(), tilted.size(), 1e-3);
  CHECK(gt.is_hashed());
  const Vec3_array sphere = sphere_surface(3000, 22);
  Uniform_grid gs(sphere.data(), sphere.size(), 0.1);
  CHECK_FALSE(gs.is_hashed());
  // Same answers either way.
  Uniform_grid gd(line.data(), line.size(), bbox_diagonal(line) / 20.0);
  CHECK_FALSE(gd.is_hashed());
  bool ok = true;
  for (std::size_t i = 0; i < line.size(); i += 37) {
    const double r = bbox_diagonal(line) / 1000.0;
    CHECK(grid_ball(g, line, line[i], r, Kd_tree::no_index, ok) ==
          grid_ball(gd, line, line[i], r, Kd_tree::no_index, ok));
  }
  CHECK(ok);
}

TEST_CASE("neighbor_search: visiting order is deterministic and concurrent queries match", "[neighbor_search]") {
  const Vec3_array p = with_duplicates(sphere_surface(20000, 31));
  const double r = 2.0 * std::sqrt(40.0 / double(p.size()));
  Uniform_grid g(p.data(), p.size(), r);
  Uniform_grid g2(p.data(), p.size(), r);
  Kd_tree t(p.data(), p.size());

  using Seq = std::vector<std::pair<Index, double>>;
  auto ball_seq = [&](const Uniform_grid& grid, std::size_t i) {
    Seq s;
    grid.for_each_in_ball_excluding(p[i], Index(i), r, [&](Index j, double d2) { s.emplace_back(j, d2); });
    return s;
  };
  const std::size_t n = p.size();
  std::vector<Seq> seq_ball(n), par_ball(n), seq_knn(n), par_knn(n);
  Knn_buffer b;
  for (std::size_t i = 0; i < n; ++i) {
    seq_ball[i] = ball_seq(g, i);
    t.knn_excluding(p[i], Index(i), 16, b);
    seq_knn[i] = as_pairs(b);
  }
  tbb::parallel_for(std::size_t(0), n, [&](std::size_t i) {
    par_ball[i] = ball_seq(g, i);
    Knn_buffer local;
    t.knn_excluding(p[i], Index(i), 16, local);
    par_knn[i] = as_pairs(local);
  });
  std::size_t order_mismatch = 0, ball_mismatch = 0, knn_mismatch = 0, non_empty = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (ball_seq(g2, i) != seq_ball[i]) ++order_mismatch;  // same order from an independent build
    if (par_ball[i] != seq_ball[i]) ++ball_mismatch;
    if (par_knn[i] != seq_knn[i]) ++knn_mismatch;
    if (!seq_ball[i].empty()) ++non_empty;
  }
  CHECK(order_mismatch == 0);
  CHECK(ball_mismatch == 0);
  CHECK(knn_mismatch == 0);
  CHECK(non_empty > n / 2);  // the test queried real neighbourhoods
  // Spot-check the sequential answers against brute force too.
  bool ok = true;
  for (std::size_t i = 0; i < n; i += 997) {
    CHECK(grid_ball(g, p, p[i], r, Index(i), ok) == brute_ball(p, p[i], r, Index(i)));
    CHECK(seq_knn[i] == brute_knn(p, p[i], 16, Index(i)));
  }
  CHECK(ok);
}

TEST_CASE("neighbor_search: rebuilding with moved points", "[neighbor_search]") {
  Vec3_array p = sphere_surface(4000, 41);
  const double r = 0.08;
  Uniform_grid g;
  Kd_tree t;
  Knn_buffer b;
  std::mt19937_64 rng(42);
  std::normal_distribution<double> noise(0.0, 0.02);
  for (int iteration = 0; iteration < 4; ++iteration) {
    INFO("iteration " << iteration << ", " << p.size() << " points");
    g.build(p.data(), p.size(), r);
    t.build(p.data(), p.size());
    std::size_t mismatches = 0;
    bool ok = true;
    for (std::size_t i = 0; i < p.size(); i += 41) {
      if (grid_ball(g, p, p[i], r, Index(i), ok) != brute_ball(p, p[i], r, Index(i))) ++mismatches;
      t.knn_excluding(p[i], Index(i), 12, b);
      if (as_pairs(b) != brute_knn(p, p[i], 12, Index(i))) ++mismatches;
    }
    CHECK(mismatches == 0);
    CHECK(ok);
    // Move every point; alternately shrink and grow the set, and grow the extent (the grid changes
    // dimensions while its buffers are reused).
    for (auto& x : p) x = 1.1 * x + Vec3(noise(rng), noise(rng), noise(rng));
    if (iteration % 2 == 0)
      p.resize(p.size() / 2);
    else
      for (std::size_t i = 0, m = p.size(); i < m; ++i) p.push_back(p[i] + Vec3(0.5, 0.0, 0.0));
  }
}

TEST_CASE("neighbor_search: the parallel kd-tree build gives the sequential tree", "[neighbor_search]") {
  // Large enough for several levels of concurrent subtree builds, with duplicates.
  const Vec3_array p = with_duplicates(sphere_surface(150000, 43));
  Kd_tree seq, par;
  seq.build<CGAL::Sequential_tag>(p.data(), p.size());
  par.build<CGAL::Parallel_tag>(p.data(), p.size());
  CHECK(par.indices_in_leaf_order() == seq.indices_in_leaf_order());
  Knn_buffer a, b;
  std::size_t mismatch = 0;
  for (std::size_t i = 0; i < p.size(); i += 101) {
    seq.knn(p[i], 20, a);
    par.knn(p[i], 20, b);
    if (as_pairs(a) != as_pairs(b)) ++mismatch;
  }
  CHECK(mismatch == 0);
  for (std::size_t i = 0; i < p.size(); i += 15013) {
    par.knn(p[i], 12, b);
    CHECK(as_pairs(b) == brute_knn(p, p[i], 12, Kd_tree::no_index));
  }
}

TEST_CASE("neighbor_search: gather_in_ball equals for_each_in_ball and brute force", "[neighbor_search]") {
  using ICon::internal::Ball_buffer;
  for (const Named_set& s : all_sets()) {
    const Vec3_array& p = s.points;
    INFO("data set: " << s.name << " (" << p.size() << " points)");
    const Vec3_array queries = make_queries(p, 40, 13);
    Ball_buffer buf;
    for (double r : test_radii(p)) {
      for (const auto& cell_sub : {std::make_pair(r, 1u), std::make_pair(0.5 * r, 1u), std::make_pair(r, 4u)}) {
        const double cell = cell_sub.first;
        Uniform_grid g(p.data(), p.size(), cell, cell_sub.second);
        INFO("radius " << r << ", cell size " << cell << ", x subdivision " << cell_sub.second << ", hashed "
                       << g.is_hashed());
        std::size_t mismatches = 0, nonempty = 0;
        for (std::size_t qi = 0; qi < queries.size(); ++qi) {
          const Index self = qi % 2 == 0 ? Uniform_grid::no_index : Index(qi % p.size());
          const Vec3 q = self == Uniform_grid::no_index ? queries[qi] : p[self];
          // A lower bound that drops part of the ball (and 0, which drops nothing).
          for (double min_d2 : {0.0, 0.25 * r * r}) {
            std::vector<std::pair<Index, double>> expected;
            std::size_t expected_hits = 0;
            g.for_each_in_ball(q, r, [&](Index i, double d2) {
              if (i == self) return;
              ++expected_hits;
              if (d2 >= min_d2) expected.emplace_back(i, d2);
            });
            const std::size_t hits = g.gather_in_ball(q, r, self, min_d2, buf);
            std::vector<std::pair<Index, double>> got;
            for (std::size_t k = 0; k < buf.size(); ++k) got.emplace_back(buf.indices()[k], buf.squared_distances()[k]);
            if (got != expected || hits != expected_hits) ++mismatches;  // same order, same bits
            const std::vector<Index> brute = brute_ball(p, q, r, self);
            if (hits != brute.size()) ++mismatches;
            std::vector<Index> got_ids;
            for (const auto& e : got) got_ids.push_back(e.first);
            std::sort(got_ids.begin(), got_ids.end());
            std::vector<Index> brute_kept;
            for (Index i : brute)
              if (squared_distance(p[i], q) >= min_d2) brute_kept.push_back(i);
            if (got_ids != brute_kept) ++mismatches;
            nonempty += got.empty() ? 0 : 1;
          }
        }
        CHECK(mismatches == 0);
        if (r > 0.0) CHECK(nonempty > 0);
      }
    }
  }
}

}  // namespace test_neighbor_search_cpp
