// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Tests of ICon::remove_outliers_by_mean_shift (issue 9): the engine against a brute-force
// Algorithm 3, injected outliers on simulated scans and on WLOP particles (precision and recall
// against the known labels, beside CGAL::remove_outliers removing as many points), detail
// preservation on clean thin shapes, determinism, scale/offset invariance, bad input, cancel and
// the five range types.
#include <Iterative_consolidation/remove_outliers_by_mean_shift.h>
#include <Iterative_consolidation/wlop_simplify_and_regularize.h>

#include <support/metrics.h>
#include <support/scanner.h>
#include <support/shapes.h>

#include <CGAL/Point_set_3.h>
#include <CGAL/property_map.h>
#include <CGAL/remove_outliers.h>

#include <tbb/global_control.h>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <numeric>
#include <string>
#include <tuple>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_remove_outliers_by_mean_shift_cpp {

namespace {

using namespace ICon_test;
using ICon::internal::Vec3;
using ICon::internal::Vec3_array;

// ------------------------------------------------------------------------------------------------
// Helpers

/// Flags (by input position) of the points a partitioning call moved behind `first_removed`, found
/// through an index carried with each point.
std::vector<std::uint8_t> removed_flags(const std::vector<std::pair<Point_3, std::size_t>>& partitioned,
                                        std::size_t first_removed) {
  std::vector<std::uint8_t> f(partitioned.size(), 0);
  for (std::size_t j = first_removed; j < partitioned.size(); ++j) f[partitioned[j].second] = 1;
  return f;
}

std::vector<std::pair<Point_3, std::size_t>> with_indices(const std::vector<Point_3>& pts) {
  std::vector<std::pair<Point_3, std::size_t>> v;
  v.reserve(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) v.emplace_back(pts[i], i);
  return v;
}

using Indexed_pmap = CGAL::First_of_pair_property_map<std::pair<Point_3, std::size_t>>;

/// Ours: removal flags by input position.
std::vector<std::uint8_t> ours(const std::vector<Point_3>& pts, unsigned k = 20) {
  auto v = with_indices(pts);
  auto it = ICon::remove_outliers_by_mean_shift(v, k, ICon::parameters::point_map(Indexed_pmap()));
  return removed_flags(v, std::size_t(it - v.begin()));
}

/// CGAL::remove_outliers<Parallel_tag> with k neighbours removing exactly `count` points (its
/// threshold_percent chosen so that floor(N (100 - pct) / 100) = N - count; threshold_distance 0).
std::vector<std::uint8_t> cgal_removing(const std::vector<Point_3>& pts, std::size_t count, unsigned k = 24) {
  auto v = with_indices(pts);
  if (count == 0) return std::vector<std::uint8_t>(pts.size(), 0);
  const double pct = 100.0 * (double(count) - 0.5) / double(pts.size());
  auto it = CGAL::remove_outliers<CGAL::Parallel_tag>(
      v, k, CGAL::parameters::point_map(Indexed_pmap()).threshold_percent(pct).threshold_distance(0.0));
  const std::size_t first = std::size_t(it - v.begin());
  REQUIRE(v.size() - first == count);
  return removed_flags(v, first);
}

/// Precision and recall of a removed set against two labels: `truth` (an outlier: farther than 1%
/// of the diagonal from the surface) and `far_beyond` (a subset of truth: farther than
/// isolation_over_spacing L_avg from the surface, L_avg the mean distance to the 20 nearest points:
/// the detection scale s = 3 of Algorithm 3 plus a margin. An outlier closer than about s * L_avg
/// to the surface shifts onto it by less than s * dbar and is kept by definition of the method).
struct Scores {
  std::size_t removed = 0, positives = 0, true_positives = 0, far_beyond = 0, far_beyond_found = 0;
  double precision() const { return removed == 0 ? 1.0 : double(true_positives) / double(removed); }
  double recall() const { return positives == 0 ? 1.0 : double(true_positives) / double(positives); }
  double recall_far() const { return far_beyond == 0 ? 1.0 : double(far_beyond_found) / double(far_beyond); }
};
constexpr double isolation_over_spacing = 4.0;

Scores score(const std::vector<std::uint8_t>& removed, const std::vector<bool>& truth,
             const std::vector<bool>& far_beyond) {
  Scores s;
  for (std::size_t i = 0; i < removed.size(); ++i) {
    s.removed += removed[i] != 0;
    s.positives += truth[i];
    s.true_positives += removed[i] && truth[i];
    s.far_beyond += far_beyond[i];
    s.far_beyond_found += removed[i] && far_beyond[i];
  }
  return s;
}

void report(const char* what, const Scores& o, const Scores& c) {
  std::printf(
      "  %-30s outliers %5zu (beyond 4 L_avg %5zu) | ours: removed %5zu P %.4f R %.4f R_far %.4f | "
      "CGAL k=24, same count: P %.4f R %.4f R_far %.4f\n",
      what, o.positives, o.far_beyond, o.removed, o.precision(), o.recall(), o.recall_far(), c.precision(), c.recall(),
      c.recall_far());
}

/// L_avg: mean distance from a point to its 20 nearest other points (the dbar scale).
double l_avg(const std::vector<Point_3>& pts) {
  Vec3_array x;
  for (const Point_3& p : pts) x.emplace_back(p.x(), p.y(), p.z());
  ICon::internal::Kd_tree tree;
  tree.build(x.data(), x.size());
  return ICon::internal::mean_knn_spacing<CGAL::Parallel_tag>(x, tree, 20);
}

/// Labels from the distances to the surface: (farther than 1% of the diagonal, far_beyond).
std::pair<std::vector<bool>, std::vector<bool>> labels(const std::vector<double>& d, double diag, double spacing) {
  std::vector<bool> far, iso;
  for (double x : d) {
    far.push_back(x > 0.01 * diag);
    iso.push_back(x > 0.01 * diag && x > isolation_over_spacing * spacing);
  }
  return {far, iso};
}

/// A scan of `mesh` and its labels.
Scan scan_with(const Surface_mesh& mesh, double outliers, std::size_t clusters, std::uint64_t seed,
               double noise = 0.002, std::size_t resolution = 110) {
  Scanner_options so;
  so.n_viewpoints = 6;
  so.grid_resolution = resolution;
  so.depth_noise = noise;
  so.outlier_fraction = outliers;
  so.n_clusters = clusters;
  so.cluster_size = 30;
  so.seed = seed;
  return scan(mesh, so);
}

/// Particles of WLOP (default setting, 10% of the scan) started on a seeded subset of the scan; the
/// truth is "farther than 1% of the diagonal from the mesh" (scanner outliers lie >= 2% away).
struct Particles {
  std::vector<Point_3> points;
  std::vector<bool> far;         // truth: farther than 1% of the diagonal from the mesh
  std::vector<bool> far_beyond;  // and farther than isolation_over_spacing L_avg
  std::vector<bool> started_outlier;
  double spacing = 0;  // L_avg of the particles
};

Particles relaxed_particles(const Scan& s, const Mesh_reference& ref, double percentage = 10.0,
                            std::uint64_t seed = 11) {
  Random rng(seed);
  std::vector<std::size_t> idx(s.size());
  std::iota(idx.begin(), idx.end(), std::size_t(0));
  const std::size_t m = std::size_t(double(s.size()) * percentage / 100.0);
  for (std::size_t i = 0; i < m; ++i) std::swap(idx[i], idx[i + rng.index(s.size() - i)]);
  idx.resize(m);
  std::sort(idx.begin(), idx.end());
  std::vector<Point_3> initial;
  Particles p;
  for (std::size_t i : idx) {
    initial.push_back(s.points[i]);
    p.started_outlier.push_back(s.is_outlier[i]);
  }
  ICon::wlop_simplify_and_regularize(s.points, std::back_inserter(p.points),
                                     ICon::parameters::initial_particles(initial));
  REQUIRE(p.points.size() == m);
  p.spacing = l_avg(p.points);
  std::tie(p.far, p.far_beyond) = labels(distances_to(ref, p.points), bbox_diagonal(ref), p.spacing);
  return p;
}

/// A mesh of CGAL's data set (libcgal-demo); the test fails when the data set is absent.
Surface_mesh test_mesh(const char* name) {
  std::optional<Surface_mesh> m = load_development_mesh(name);
  if (!m)
    FAIL("CGAL data set not found (ICON_DATA_DIR/meshes/"
         << name << ".off) (CGAL's data set: libcgal-demo, installed by scripts/install-dependencies.sh)");
  return *m;
}

// ------------------------------------------------------------------------------------------------

/// Algorithm 3 written out with brute-force sorts (distance, index), the engine's definition.
void brute_force(const Vec3_array& x, std::size_t k, unsigned T, std::vector<double>& shift,
                 std::vector<double>& dbar) {
  const std::size_t n = x.size();
  shift.assign(n, 0.0);
  dbar.assign(n, 0.0);
  std::vector<ICon::internal::Neighbor> all(n);
  auto knn = [&](const Vec3& y) {
    for (std::size_t j = 0; j < n; ++j) all[j] = {ICon::internal::Index(j), ICon::internal::squared_distance(x[j], y)};
    std::sort(all.begin(), all.end(), ICon::internal::Neighbor_less());
  };
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 y = x[i];
    knn(y);
    for (unsigned t = 0; t < T; ++t) {
      Vec3 s = Vec3::Zero();
      for (std::size_t j = 0; j < k; ++j) s += x[all[j].index];
      y = s / double(k);
      knn(y);
    }
    double d = 0.0;
    for (std::size_t j = 0; j < k; ++j) d += std::sqrt(all[j].squared_distance);
    dbar[i] = d / double(k);
    shift[i] = std::sqrt(ICon::internal::squared_distance(y, x[i]));
  }
}

TEST_CASE("mean shift: the engine equals a brute-force Algorithm 3, bit for bit", "[outliers]") {
  // A noisy sphere with uniform outliers, a small cluster and exact duplicates (ties).
  std::vector<Point_3> pts;
  for (const auto& p : sample_shape(Sphere{Point_3(0, 0, 0), 1.0}, 1500, 3)) pts.push_back(p.first);
  add_uniform_outliers(pts, 40, 5);
  add_clustered_outliers(pts, 1, 8, 6);
  for (std::size_t i = 0; i < 30; ++i) pts.push_back(pts[7 * i]);
  Vec3_array x;
  for (const Point_3& p : pts) x.emplace_back(p.x(), p.y(), p.z());
  for (const std::size_t k : {std::size_t(2), std::size_t(20), std::size_t(35)}) {
    for (const unsigned T : {1u, 3u}) {
      std::vector<double> shift, dbar;
      brute_force(x, k, T, shift, dbar);
      ICon::internal::Kd_tree tree;
      tree.build(x.data(), x.size());
      ICon::internal::Mean_shift_settings s;
      s.k = k;
      s.iterations = T;
      ICon::internal::Mean_shift_result r;
      ICon::internal::Progress progress(ICon::parameters::default_values());
      REQUIRE(ICon::internal::mean_shift_outliers<CGAL::Parallel_tag>(x, tree, nullptr, s, r, progress));
      std::size_t mismatches = 0, flagged = 0;
      for (std::size_t i = 0; i < x.size(); ++i) {
        mismatches += r.shift[i] != shift[i] || r.mean_distance[i] != dbar[i];
        mismatches += r.outlier[i] != (shift[i] > 3.0 * dbar[i]);
        flagged += r.outlier[i];
      }
      CHECK(mismatches == 0);
      if (k == 20 && T == 3) {
        // The outliers lie 2% of the diagonal or more from the sphere; the ones beyond about s = 3 mean
        // neighbour distances (the detection scale) are flagged, and nothing else.
        CHECK(flagged >= 10);
        CHECK(flagged <= 48);
        CHECK(r.tree_queries < r.queries / 2);  // most queries answered from the candidates
        std::printf("  engine vs brute force, k = 20, T = 3: %zu flagged, %zu of %zu later queries on the tree\n",
                    flagged, r.tree_queries, r.queries);
      }
      // Only flagged points are tested; every point is a neighbour.
      std::vector<std::uint8_t> test(x.size(), 0);
      for (std::size_t i = 0; i < x.size(); i += 3) test[i] = 1;
      ICon::internal::Mean_shift_result rt;
      REQUIRE(ICon::internal::mean_shift_outliers<CGAL::Sequential_tag>(x, tree, test.data(), s, rt, progress));
      std::size_t test_mismatches = 0;
      for (std::size_t i = 0; i < x.size(); ++i)
        test_mismatches +=
            test[i] ? (rt.outlier[i] != r.outlier[i] || rt.shift[i] != r.shift[i]) : (rt.outlier[i] != 0);
      CHECK(test_mismatches == 0);
    }
  }
}

TEST_CASE("mean shift: injected outliers on WLOP particles, beside CGAL::remove_outliers", "[outliers]") {
  const Surface_mesh mesh = test_mesh("cow");
  const Mesh_reference ref(mesh);
  struct Case {
    const char* name;
    double fraction;
    std::size_t clusters;
    bool checked;  // sparse outliers: recall and precision required
    double percentage = 10.0;
    std::size_t views = 6, resolution = 110;
    double noise = 0.002;
  };
  const Case cases[] = {{"1% uniform", 0.01, 0, true},
                        {"5% uniform", 0.05, 0, true},
                        {"20% uniform", 0.20, 0, false},
                        {"2% + 6 clusters of 30", 0.02, 6, true},
                        {"5% uniform, 5% particles", 0.05, 0, true, 5.0},
                        // Denser particles, so denser outlier particles: some far ones have other
                        // outliers among their k nearest and hold their mean (reported, not required).
                        {"5% uniform, 20% particles", 0.05, 0, false, 20.0},
                        // The README demo's scan: 4 views of 200^2 rays, noise 0.25%, 2% + 3 x 30.
                        {"demo: 2% + 3 x 30, 20% part.", 0.02, 3, true, 20.0, 4, 200, 0.0025}};
  std::printf("mean shift on WLOP particles (10%% of a scan of the cow unless said, k = 20, T = 3, s = 3):\n");
  for (const Case& c : cases) {
    Scanner_options opt;
    opt.n_viewpoints = c.views;
    opt.grid_resolution = c.resolution;
    opt.depth_noise = c.noise;
    opt.outlier_fraction = c.fraction;
    opt.n_clusters = c.clusters;
    opt.cluster_size = 30;
    opt.seed = 21;
    const Scan s = scan(mesh, opt);
    const Particles p = relaxed_particles(s, ref, c.percentage);
    const std::vector<std::uint8_t> o = ours(p.points);
    std::size_t count = 0;
    for (auto f : o) count += f;
    const Scores so = score(o, p.far, p.far_beyond);
    const Scores sc = score(cgal_removing(p.points, count), p.far, p.far_beyond);
    report(c.name, so, sc);
    INFO(c.name);
    if (c.checked) {
      CHECK(so.recall_far() >= 0.95);
      CHECK(so.precision() >= 0.95);
    }
    // Same number removed: at least as many true outliers as CGAL's.
    CHECK(so.true_positives >= sc.true_positives);
    if (c.fraction == 0.05 && c.percentage == 10.0) {
      // The factor s: smaller removes more (section 3.2.3); the precision stays.
      std::size_t previous = 0;
      for (const double f : {3.0, 2.5, 2.0, 1.5}) {
        auto v = with_indices(p.points);
        auto it = ICon::remove_outliers_by_mean_shift(v, 20,
                                                      ICon::parameters::point_map(Indexed_pmap()).mean_shift_factor(f));
        const Scores sf = score(removed_flags(v, std::size_t(it - v.begin())), p.far, p.far_beyond);
        std::printf("    5%% uniform, s = %.1f: removed %zu P %.4f R %.4f R_far %.4f\n", f, sf.removed, sf.precision(),
                    sf.recall(), sf.recall_far());
        CHECK(sf.removed >= previous);
        previous = sf.removed;
      }
    }
  }
}

TEST_CASE("mean shift: injected outliers on raw scans, beside CGAL::remove_outliers", "[outliers]") {
  const Surface_mesh mesh = test_mesh("bear");
  std::printf("mean shift on raw scans (bear, k = 20, T = 3, s = 3):\n");
  struct Case {
    const char* name;
    double fraction;
    std::size_t clusters;
  };
  const Case cases[] = {
      {"1% uniform", 0.01, 0}, {"5% uniform", 0.05, 0}, {"20% uniform", 0.20, 0}, {"2% + 6 clusters of 30", 0.02, 6}};
  const Mesh_reference ref(mesh);
  for (const Case& c : cases) {
    const Scan s = scan_with(mesh, c.fraction, c.clusters, 22, 0.002, 90);
    const std::vector<std::uint8_t> o = ours(s.points);
    std::size_t count = 0;
    for (auto f : o) count += f;
    const auto [far, iso] = labels(distances_to(ref, s.points), bbox_diagonal(ref), l_avg(s.points));
    const Scores so = score(o, far, iso);
    const Scores sc = score(cgal_removing(s.points, count), far, iso);
    report(c.name, so, sc);
    INFO(c.name);
    // Raw scans hold many outliers per surface spacing: an outlier's k nearest are often other
    // outliers, whose mean does not reach the surface (the limitation of section 3.2.3), so only
    // the precision is required here; Algorithm 3 is meant for the sparse particle sets.
    CHECK(so.precision() >= 0.95);
  }
}

TEST_CASE("mean shift: detail preservation on clean scans of thin shapes", "[outliers]") {
  // Bound: 0.5% of the points (issue 9). Thin plate (thickness 1% of its side), a thin torus tube,
  // and CGAL's elk and diplodocus (legs, antlers, tail) when the data set is there.
  std::vector<std::pair<std::string, Surface_mesh>> meshes;
  meshes.emplace_back("thin plate 1 x 1 x 0.01", make_box_mesh(Point_3(-0.5, -0.5, -0.005), Point_3(0.5, 0.5, 0.005)));
  meshes.emplace_back("torus R = 1, r = 0.05", make_torus_mesh(Point_3(0, 0, 0), 1.0, 0.05, 96, 12));
  for (const char* name : {"elk", "diplodocus"}) meshes.emplace_back(name, test_mesh(name));
  constexpr double bound = 0.005;
  std::printf("detail preservation (clean scans, depth noise 0.1%% of the diagonal; removed fraction):\n");
  for (const auto& [name, mesh] : meshes) {
    const Scan s = scan_with(mesh, 0.0, 0, 23, 0.001, 110);
    const Mesh_reference ref(mesh);
    const std::vector<std::uint8_t> o = ours(s.points);
    const Particles p = relaxed_particles(s, ref);
    const std::vector<std::uint8_t> op = ours(p.points);
    const double f_scan = double(std::count(o.begin(), o.end(), 1)) / double(o.size());
    const double f_part = double(std::count(op.begin(), op.end(), 1)) / double(op.size());
    std::printf("  %-26s scan %6zu points: %.4f %% | WLOP particles %5zu: %.4f %%\n", name.c_str(), o.size(),
                100 * f_scan, op.size(), 100 * f_part);
    INFO(name);
    CHECK(f_scan < bound);
    CHECK(f_part < bound);
  }
}

TEST_CASE("mean shift: options are read (iterations, factor) and k matters", "[outliers]") {
  std::vector<Point_3> pts;
  for (const auto& p : sample_shape(Torus{Point_3(0, 0, 0), Vector_3(0, 0, 1), 1.0, 0.3}, 4000, 4))
    pts.push_back(p.first);
  add_gaussian_noise_relative(pts, 0.002, 9);
  add_uniform_outliers(pts, 100, 5);
  auto count_removed = [&](auto np, unsigned k) {
    std::vector<Point_3> v = pts;
    return std::size_t(v.end() - ICon::remove_outliers_by_mean_shift(v, k, np));
  };
  const std::size_t base = count_removed(ICon::parameters::default_values(), 20);
  CHECK(base == count_removed(ICon::parameters::number_of_iterations(3).mean_shift_factor(3.0), 20));
  CHECK(count_removed(ICon::parameters::mean_shift_factor(1.0), 20) > base);  // smaller s removes more
  CHECK(count_removed(ICon::parameters::mean_shift_factor(10.0), 20) < base);
  CHECK(count_removed(ICon::parameters::number_of_iterations(1), 20) != base);
  CHECK(count_removed(ICon::parameters::default_values(), 8) != base);
}

TEST_CASE("mean shift: deterministic for any concurrency tag and thread count, stable partition", "[outliers]") {
  const Scan s = scan_with(make_torus_mesh(), 0.05, 2, 31, 0.003, 100);
  std::vector<Point_3> ref = s.points;
  auto it0 = ICon::remove_outliers_by_mean_shift<CGAL::Sequential_tag>(ref, 20);
  const std::size_t kept = std::size_t(it0 - ref.begin());
  REQUIRE(kept < s.size());
  REQUIRE(kept > s.size() / 2);
  // Stable: kept points first in input order, then the removed ones in input order.
  std::vector<std::uint8_t> f = ours(s.points);
  std::vector<Point_3> expected;
  for (int pass = 0; pass < 2; ++pass)
    for (std::size_t i = 0; i < s.size(); ++i)
      if (f[i] == pass) expected.push_back(s.points[i]);
  CHECK(ref == expected);
  for (int threads : {1, 2, 3}) {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    std::vector<Point_3> v = s.points;
    auto it = ICon::remove_outliers_by_mean_shift<CGAL::Parallel_tag>(v, 20);
    CHECK(std::size_t(it - v.begin()) == kept);
    CHECK(v == ref);
  }
}

TEST_CASE("mean shift: invariant under scaling by 1000 and translation by 1e6", "[outliers]") {
  const Scan s = scan_with(make_torus_mesh(), 0.03, 1, 32, 0.003, 90);
  const std::vector<std::uint8_t> f = ours(s.points);
  std::vector<Point_3> moved;
  for (const Point_3& p : s.points) moved.emplace_back(1000 * p.x() + 1e6, 1000 * p.y() - 2e6, 1000 * p.z() + 3e6);
  const std::vector<std::uint8_t> g = ours(moved);
  std::size_t differ = 0, removed = 0;
  for (std::size_t i = 0; i < f.size(); ++i) {
    differ += f[i] != g[i];
    removed += f[i];
  }
  CHECK(removed > 0);
  CHECK(differ == 0);
}

TEST_CASE("mean shift: bad input throws ICon::Invalid_input and changes nothing", "[outliers]") {
  std::vector<Point_3> pts;
  for (const auto& p : sample_shape(Sphere{Point_3(0, 0, 0), 1.0}, 200, 5)) pts.push_back(p.first);
  const std::vector<Point_3> original = pts;
  using ICon::parameters::mean_shift_factor;
  using ICon::parameters::number_of_iterations;
  auto throws = [&](auto&& call) {
    CHECK_THROWS_AS(call(), ICon::Invalid_input);
    CHECK(pts == original);
  };
  throws([&] { ICon::remove_outliers_by_mean_shift(pts, 200); });   // k = size
  throws([&] { ICon::remove_outliers_by_mean_shift(pts, 1000); });  // k > size
  throws([&] { ICon::remove_outliers_by_mean_shift(pts, 1); });
  throws([&] { ICon::remove_outliers_by_mean_shift(pts, 0); });
  throws([&] { ICon::remove_outliers_by_mean_shift(pts, unsigned(-1)); });
  throws([&] { ICon::remove_outliers_by_mean_shift(pts, 20, number_of_iterations(0)); });
  throws([&] { ICon::remove_outliers_by_mean_shift(pts, 20, number_of_iterations(-1)); });
  throws([&] { ICon::remove_outliers_by_mean_shift(pts, 20, mean_shift_factor(0.0)); });
  throws([&] { ICon::remove_outliers_by_mean_shift(pts, 20, mean_shift_factor(-3.0)); });
  throws([&] { ICon::remove_outliers_by_mean_shift(pts, 20, mean_shift_factor(std::nan(""))); });
  throws([&] { ICon::remove_outliers_by_mean_shift(pts, 20, mean_shift_factor(HUGE_VAL)); });
  std::vector<Point_3> empty;
  CHECK_THROWS_AS(ICon::remove_outliers_by_mean_shift(empty, 20), ICon::Invalid_input);
  std::vector<Point_3> same(50, Point_3(1, 2, 3));
  CHECK_THROWS_AS(ICon::remove_outliers_by_mean_shift(same, 20), ICon::Invalid_input);
  std::vector<Point_3> with_nan = pts;
  with_nan[17] = Point_3(0, std::nan(""), 0);
  const std::vector<Point_3> nan_copy = with_nan;
  CHECK_THROWS_AS(ICon::remove_outliers_by_mean_shift(with_nan, 20), ICon::Invalid_input);
  CHECK(std::equal(with_nan.begin(), with_nan.end(), nan_copy.begin(), [](const Point_3& a, const Point_3& b) {
    return a.x() == b.x() && a.z() == b.z();  // the NaN compares unequal to itself
  }));
  try {
    ICon::remove_outliers_by_mean_shift(pts, 300);
  } catch (const ICon::Invalid_input& e) {
    CHECK(std::string(e.what()).find("ICon::remove_outliers_by_mean_shift: k") == 0);
  }
}

TEST_CASE("mean shift: cancel throws Operation_cancelled and leaves the range unchanged, progress", "[outliers]") {
  const Scan s = scan_with(make_torus_mesh(), 0.05, 0, 33, 0.003, 90);
  std::vector<Point_3> v = s.points;
  std::vector<double> seen;
  std::function<bool(double)> stop_half = [&](double f) {
    seen.push_back(f);
    return f < 0.5;
  };
  CHECK_THROWS_AS(ICon::remove_outliers_by_mean_shift(v, 20, ICon::parameters::callback(stop_half)),
                  ICon::Operation_cancelled);
  CHECK(v == s.points);
  REQUIRE(seen.size() >= 2);
  CHECK(std::is_sorted(seen.begin(), seen.end()));
  seen.clear();
  std::function<bool(double)> go_on = [&](double f) {
    seen.push_back(f);
    return true;
  };
  auto it = ICon::remove_outliers_by_mean_shift(v, 20, ICon::parameters::callback(go_on));
  CHECK(it != v.end());
  CHECK(seen.front() == 0.0);
  CHECK(seen.back() == 1.0);
  CHECK(std::is_sorted(seen.begin(), seen.end()));
}

// A user's own point type with its own maps and an outlier flag.
struct My_point {
  double xyz[3];
  int id;
  bool outlier;
};
struct My_point_map {
  using key_type = My_point;
  using value_type = Point_3;
  using reference = Point_3;
  using category = boost::readable_property_map_tag;
  friend Point_3 get(const My_point_map&, const My_point& p) { return Point_3(p.xyz[0], p.xyz[1], p.xyz[2]); }
};
struct My_flag_map {
  using key_type = My_point;
  using value_type = bool;
  using reference = bool;
  using category = boost::read_write_property_map_tag;
  friend bool get(const My_flag_map&, const My_point& p) { return p.outlier; }
  friend void put(const My_flag_map&, My_point& p, bool b) { const_cast<My_point&>(p).outlier = b; }
};

TEST_CASE("mean shift: vector of points, pairs, tuples, user struct, Point_set_3 with and without normals",
          "[outliers]") {
  const Scan s = scan_with(make_torus_mesh(), 0.05, 0, 34, 0.003, 80);
  const std::vector<std::uint8_t> expected = ours(s.points);
  const std::size_t n_removed = std::size_t(std::count(expected.begin(), expected.end(), 1));
  REQUIRE(n_removed > 0);
  std::vector<Point_3> kept_expected;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (!expected[i]) kept_expected.push_back(s.points[i]);

  {  // pairs with normals (normals travel with their points)
    std::vector<Point_with_normal> v = s.points_with_normals();
    auto it = ICon::remove_outliers_by_mean_shift(
        v, 20, ICon::parameters::point_map(CGAL::First_of_pair_property_map<Point_with_normal>()));
    REQUIRE(std::size_t(v.end() - it) == n_removed);
    std::size_t bad = 0, j = 0;
    for (std::size_t i = 0; i < s.size(); ++i)
      if (!expected[i]) bad += v[j].first != s.points[i] || v[j].second != s.normals[i], ++j;
    CHECK(bad == 0);
  }
  {  // tuples
    using T = std::tuple<Point_3, Vector_3, int>;
    std::vector<T> v;
    for (std::size_t i = 0; i < s.size(); ++i) v.emplace_back(s.points[i], s.normals[i], int(i));
    auto it = ICon::remove_outliers_by_mean_shift(v, 20,
                                                  ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, T>()));
    REQUIRE(std::size_t(v.end() - it) == n_removed);
    std::size_t bad = 0;
    for (auto r = it; r != v.end(); ++r) bad += !expected[std::size_t(std::get<2>(*r))];
    CHECK(bad == 0);
  }
  {  // user struct: outlier_map writes flags, nothing moves
    std::vector<My_point> v;
    for (std::size_t i = 0; i < s.size(); ++i)
      v.push_back(My_point{{s.points[i].x(), s.points[i].y(), s.points[i].z()}, int(i), false});
    auto it = ICon::remove_outliers_by_mean_shift(
        v, 20, ICon::parameters::point_map(My_point_map()).outlier_map(My_flag_map()));
    CHECK(it == v.end());
    std::size_t bad = 0;
    for (std::size_t i = 0; i < v.size(); ++i) bad += v[i].id != int(i) || v[i].outlier != bool(expected[i]);
    CHECK(bad == 0);
  }
  {  // Point_set_3 with normals: partition, then remove
    CGAL::Point_set_3<Point_3, Vector_3> ps(true);
    for (std::size_t i = 0; i < s.size(); ++i) ps.insert(s.points[i], s.normals[i]);
    auto it = ICon::remove_outliers_by_mean_shift(ps, 20);
    ps.remove(it, ps.end());
    ps.collect_garbage();
    REQUIRE(ps.size() == kept_expected.size());
    std::size_t bad = 0, j = 0;
    for (std::size_t i = 0; i < s.size(); ++i)
      if (!expected[i]) {
        const auto idx = *(ps.begin() + std::ptrdiff_t(j++));
        bad += ps.point(idx) != s.points[i] || ps.normal(idx) != s.normals[i];
      }
    CHECK(bad == 0);
  }
  {  // Point_set_3 without normals, flags into a property map of the set
    CGAL::Point_set_3<Point_3, Vector_3> ps(false);
    for (const Point_3& p : s.points) ps.insert(p);
    auto flags = ps.add_property_map<bool>("outlier", false).first;
    auto it = ICon::remove_outliers_by_mean_shift(ps, 20, ICon::parameters::extend(ps.parameters()).outlier_map(flags));
    CHECK(it == ps.end());
    std::size_t bad = 0, i = 0;
    for (auto idx : ps) bad += flags[idx] != bool(expected[i++]);
    CHECK(bad == 0);
    CHECK(!ps.has_normal_map());
  }
}

}  // namespace

}  // namespace test_remove_outliers_by_mean_shift_cpp
