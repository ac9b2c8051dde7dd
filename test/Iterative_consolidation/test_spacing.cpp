// Tests of include/Iterative_consolidation/internal/spacing.h against brute force and against
// CGAL::compute_average_spacing.
#include <Iterative_consolidation/internal/spacing.h>
#include <Iterative_consolidation/internal/random.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/compute_average_spacing.h>

#include <tbb/global_control.h>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_spacing_cpp {

using namespace ICon::internal;

namespace {
// Points on a unit sphere with an offset: the spacings are those of a surface sampling.
Vec3_array sphere_points(std::size_t n, std::uint64_t seed, Vec3 offset = Vec3::Zero()) {
  Random rng(seed);
  Vec3_array pts;
  while (pts.size() < n) {
    Vec3 v(2 * rng.uniform01() - 1, 2 * rng.uniform01() - 1, 2 * rng.uniform01() - 1);
    const double r = v.norm();
    if (r > 1e-3 && r <= 1.0) pts.push_back(offset + v / r);
  }
  return pts;
}

std::vector<double> brute_sorted_distances(const Vec3_array& pts, std::size_t i) {
  std::vector<double> d;
  for (std::size_t j = 0; j < pts.size(); ++j)
    if (j != i) d.push_back((pts[j] - pts[i]).norm());
  std::sort(d.begin(), d.end());
  return d;
}
}  // namespace

TEST_CASE("spacing: mean kNN spacing equals brute force", "[spacing]") {
  const Vec3_array pts = sphere_points(800, 3);
  Kd_tree tree(pts.data(), pts.size());
  const std::size_t k = 20;
  double brute = 0.0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const auto d = brute_sorted_distances(pts, i);
    double s = 0.0;
    for (std::size_t j = 0; j < k; ++j) s += d[j];
    brute += s / k;
  }
  brute /= pts.size();
  CHECK(mean_knn_spacing<CGAL::Parallel_tag>(pts, tree, k) == Approx(brute).epsilon(1e-12));
}

TEST_CASE("spacing: cgal_average_spacing reproduces CGAL::compute_average_spacing", "[spacing]") {
  using K = CGAL::Exact_predicates_inexact_constructions_kernel;
  const Vec3_array pts = sphere_points(3000, 11, Vec3(10, -5, 2));
  std::vector<K::Point_3> cgal_pts;
  for (const Vec3& p : pts) cgal_pts.emplace_back(p.x(), p.y(), p.z());
  Kd_tree tree(pts.data(), pts.size());
  for (unsigned k : {6u, 12u}) {
    const double theirs = CGAL::compute_average_spacing<CGAL::Sequential_tag>(cgal_pts, k);
    const double ours = cgal_average_spacing<CGAL::Parallel_tag>(pts, tree, k);
    CHECK(ours == Approx(theirs).epsilon(1e-12));
    // and the relation to the self-excluding definition
    CHECK(ours == Approx(mean_knn_spacing<CGAL::Sequential_tag>(pts, tree, k) * k / (k + 1.0)).epsilon(1e-12));
  }
}

TEST_CASE("spacing: positive nearest-neighbour distance skips duplicates", "[spacing]") {
  // A 10x10 grid with spacing 0.5, every point present three times.
  Vec3_array pts;
  for (int copy = 0; copy < 3; ++copy)
    for (int i = 0; i < 10; ++i)
      for (int j = 0; j < 10; ++j) pts.emplace_back(0.5 * i, 0.5 * j, 0.0);
  Kd_tree tree(pts.data(), pts.size());
  const auto st = nearest_neighbor_stats<CGAL::Parallel_tag>(pts, tree);
  CHECK(st.counted == pts.size());
  CHECK(st.mean == Approx(0.5).epsilon(1e-14));
  CHECK(st.median == Approx(0.5).epsilon(1e-14));
  // plain nearest-neighbour distance (duplicates included) would be 0: the guard matters
  Knn_buffer buf;
  tree.knn_excluding(pts[0], 0, 1, buf);
  CHECK(buf[0].squared_distance == 0.0);

  // points with nothing but duplicates are left out of the statistics
  Vec3_array dup(5, Vec3(1, 2, 3));
  Kd_tree dtree(dup.data(), dup.size());
  CHECK(nearest_neighbor_stats<CGAL::Sequential_tag>(dup, dtree).counted == 0);
}

TEST_CASE("spacing: mean and median of nearest distances equal brute force", "[spacing]") {
  const Vec3_array pts = sphere_points(501, 5);
  Kd_tree tree(pts.data(), pts.size());
  std::vector<double> nn;
  for (std::size_t i = 0; i < pts.size(); ++i) nn.push_back(brute_sorted_distances(pts, i).front());
  double mean = 0.0;
  for (double d : nn) mean += d;
  mean /= nn.size();
  std::sort(nn.begin(), nn.end());
  const auto st = nearest_neighbor_stats<CGAL::Parallel_tag>(pts, tree);
  CHECK(st.mean == Approx(mean).epsilon(1e-12));
  CHECK(st.median == nn[250]);
}

TEST_CASE("spacing: results are bit-identical for any thread count", "[spacing]") {
  const Vec3_array pts = sphere_points(20000, 9, Vec3(1e6, 1e6, 0));
  Kd_tree tree(pts.data(), pts.size());
  const double seq = mean_knn_spacing<CGAL::Sequential_tag>(pts, tree, 20);
  const auto seq_nn = nearest_neighbor_stats<CGAL::Sequential_tag>(pts, tree);
  for (int threads : {1, 2, 4}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    CHECK(mean_knn_spacing<CGAL::Parallel_tag>(pts, tree, 20) == seq);
    const auto par_nn = nearest_neighbor_stats<CGAL::Parallel_tag>(pts, tree);
    CHECK(par_nn.mean == seq_nn.mean);
    CHECK(par_nn.median == seq_nn.median);
  }
}

TEST_CASE("spacing: bounding box and diagonal", "[spacing]") {
  const Vec3_array pts = {{0, 0, 0}, {3, 0, -1}, {1, 4, 0}, {2, 2, 11}};
  const Bounding_box b = bounding_box(pts);
  CHECK(b.min == Vec3(0, 0, -1));
  CHECK(b.max == Vec3(3, 4, 11));
  CHECK(b.diagonal() == Approx(std::sqrt(9.0 + 16.0 + 144.0)));
  CHECK(b.centre() == Vec3(1.5, 2, 5));
  CHECK(bounding_box(Vec3_array{}).empty());
  CHECK(bounding_box(Vec3_array{}).diagonal() == 0.0);
}

}  // namespace test_spacing_cpp
