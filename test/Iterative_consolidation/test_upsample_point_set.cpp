// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Tests of ICon::upsample_point_set (interpolatory sqrt(3)-like refinement on PN triangles, issue
// 11): interpolation and smoothness on a sphere and a torus, hole filling on a planar and a
// spherical patch, adaptive (static) points, count mode, the comparison with
// CGAL::edge_aware_upsample_point_set, determinism, scale/offset invariance, bad input, cancel and
// the five range types.
#include <Iterative_consolidation/upsample_point_set.h>

#include <support/metrics.h>
#include <support/shapes.h>
#include "test_helpers.h"

#include <CGAL/Point_set_3.h>
#include <CGAL/edge_aware_upsample_point_set.h>
#include <CGAL/property_map.h>

#include <tbb/global_control.h>

#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <iostream>
#include <limits>
#include <tuple>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_upsample_point_set_cpp {

namespace {

using namespace ICon_test;
using Pmap = CGAL::First_of_pair_property_map<Point_with_normal>;
using Nmap = CGAL::Second_of_pair_property_map<Point_with_normal>;

const auto pn = ICon::parameters::point_map(Pmap()).normal_map(Nmap());

std::vector<Point_3> points_of(const Point_with_normal_vector& pwn) {
  std::vector<Point_3> out;
  for (const auto& p : pwn) out.push_back(p.first);
  return out;
}

/// Mean positive nearest-neighbour distance (T-3.18, E8), brute force over a kd-tree.
/// Jittered hexagonal-ish grid on the square [-1, 1]^2 (z = 0), spacing `s`, without the points
/// within `hole_r` of `hole_c` (2D): a planar scan with a known hole.
Point_with_normal_vector planar_grid(double s, const Point_3& hole_c, double hole_r, std::uint64_t seed) {
  Random rng(seed);
  Point_with_normal_vector out;
  const int n = int(std::floor(2.0 / s));
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) {
      const double x = -1.0 + i * s + rng.uniform(-0.15, 0.15) * s + ((j % 2) ? 0.5 * s : 0.0);
      const double y = -1.0 + j * s * 0.8660254037844386 + rng.uniform(-0.15, 0.15) * s;
      if (x > 1.0 || y > 1.0) continue;
      const double dx = x - hole_c.x(), dy = y - hole_c.y();
      if (dx * dx + dy * dy < hole_r * hole_r) continue;
      out.emplace_back(Point_3(x, y, 0), Vector_3(0, 0, 1));
    }
  return out;
}

/// Fraction of the samples (of a region) with a cloud point within `tau`.
double coverage(const std::vector<Point_3>& samples, const std::vector<Point_3>& cloud, double tau) {
  const std::vector<double> d = nearest_within(cloud, samples, tau);
  std::size_t n = 0;
  for (double x : d) n += std::isfinite(x) ? 1 : 0;
  return samples.empty() ? 0.0 : double(n) / double(samples.size());
}

/// Largest distance from the samples (of a region) to the cloud: the radius of the largest
/// uncovered disk the region still has.
double largest_gap(const std::vector<Point_3>& samples, const std::vector<Point_3>& cloud, double search) {
  const std::vector<double> d = nearest_within(cloud, samples, search);
  double m = 0;
  for (double x : d) m = std::max(m, x);
  return m;
}

struct Refinement_quality {
  double max_distance = 0, mean_distance = 0, max_normal_degrees = 0;
  double nn_min = 0, nn_mean = 0, nn_p99 = 0;  // of the new points, over the whole set
};

template <class Shape>
Refinement_quality measure(const Shape& shape, const Point_with_normal_vector& in,
                           const Point_with_normal_vector& out) {
  Refinement_quality q;
  double sum = 0;
  for (const auto& p : out) {
    const double d = shape.distance(p.first);
    q.max_distance = std::max(q.max_distance, d);
    sum += d;
    const double c = detail::clamp(detail::normalized(p.second) * shape.normal(p.first), -1.0, 1.0);
    q.max_normal_degrees = std::max(q.max_normal_degrees, std::acos(c) * 180.0 / pi);
  }
  q.mean_distance = out.empty() ? 0.0 : sum / double(out.size());
  std::vector<Point_3> all = points_of(in);
  for (const auto& p : out) all.push_back(p.first);
  const std::vector<double> nn = nearest_neighbour_distances(all);
  std::vector<double> nn_new(nn.begin() + std::ptrdiff_t(in.size()), nn.end());
  if (!nn_new.empty()) {
    q.nn_min = *std::min_element(nn_new.begin(), nn_new.end());
    q.nn_mean = detail::mean_of(nn_new);
    q.nn_p99 = detail::quantile(nn_new, 0.99);
  }
  return q;
}

/// A user point type with its own property maps (float normals).
struct My_point {
  double xyz[3];
  float n[3];
};
struct My_pmap {
  using key_type = My_point;
  using value_type = Point_3;
  using reference = Point_3;
  using category = boost::readable_property_map_tag;
  friend Point_3 get(My_pmap, const My_point& p) { return Point_3(p.xyz[0], p.xyz[1], p.xyz[2]); }
};
struct My_nmap {
  using key_type = My_point;
  using value_type = Vector_3;
  using reference = Vector_3;
  using category = boost::readable_property_map_tag;
  friend Vector_3 get(My_nmap, const My_point& p) { return Vector_3(p.n[0], p.n[1], p.n[2]); }
};

}  // namespace

TEST_CASE("upsample: refines a coarse sphere and torus onto the smooth surface at the target spacing", "[upsample]") {
  const Sphere sphere;
  const Torus torus(Point_3(0, 0, 0), Vector_3(0, 0, 1), 1.0, 0.35);
  struct Case {
    const char* name;
    Point_with_normal_vector in;
    double dist_over_target;
    double degrees;
  };
  // Random (uneven) coarse samplings with exact normals. Tolerances: PN triangles reproduce a
  // sphere to O(rho^4) (rho the edge over the curvature radius); the coarse edges here are up to
  // 0.25 radius, the measured worst distance is 0.05 (sphere) and 0.15 (torus, minor radius 0.35)
  // of the target, and normals within 0.6 and 2.0 degrees.
  Case cases[] = {{"sphere", sample_shape(sphere, 500, 3), 0.1, 1.5},
                  {"torus", sample_shape(torus, 1500, 3), 0.25, 4.0}};
  for (Case& c : cases) {
    const Point_with_normal_vector copy = c.in;
    const double target = 0.5 * p_min(points_of(c.in));
    Point_with_normal_vector out;
    ICon::upsample_point_set(c.in, std::back_inserter(out), pn.target_spacing(target));
    INFO(c.name << ": " << out.size() << " new points, target " << target);
    const Refinement_quality q = c.name[0] == 's' ? measure(sphere, c.in, out) : measure(torus, c.in, out);
    std::cout << "[upsample] " << c.name << ": " << c.in.size() << " -> +" << out.size() << " points; distance max "
              << q.max_distance / target << ", mean " << q.mean_distance / target << " target; normal max "
              << q.max_normal_degrees << " deg; NN of new points min " << q.nn_min / target << ", mean "
              << q.nn_mean / target << ", p99 " << q.nn_p99 / target << " target\n";
    CHECK(out.size() > 10 * c.in.size());  // the density grows about (2 * 1.5)^2-fold
    CHECK(q.max_distance < c.dist_over_target * target);
    CHECK(q.max_normal_degrees < c.degrees);
    // Spacing band: no new point closer than half the target (the separation rule), and the
    // refinement stops within one sqrt(3) step below the target: mean in [0.55, 0.8] target.
    CHECK(q.nn_min >= 0.5 * target * (1 - 1e-9));
    CHECK(q.nn_mean > 0.55 * target);
    CHECK(q.nn_mean < 0.8 * target);
    CHECK(q.nn_p99 < 1.05 * target);
    CHECK(same_bits(c.in, copy));  // originals unchanged, bit for bit
  }
}

TEST_CASE("upsample: fills a circular hole of a few spacings in a plane and a sphere", "[upsample]") {
  SECTION("plane") {
    const double s = 0.05, hole_r = 2.0 * s;  // hole of 4 spacings across
    const Point_3 c(0.1, -0.05, 0);
    const Point_with_normal_vector in = planar_grid(s, c, hole_r, 11);
    Point_with_normal_vector out;
    ICon::upsample_point_set(in, std::back_inserter(out), pn);
    std::vector<Point_3> all = points_of(in), disk;
    for (const auto& p : out) all.push_back(p.first);
    for (const auto& p : out) CHECK(std::abs(p.first.z()) < 1e-12);  // on the plane
    Random rng(5);
    while (disk.size() < 4000) {
      const double x = rng.uniform(-hole_r, hole_r), y = rng.uniform(-hole_r, hole_r);
      if (x * x + y * y < hole_r * hole_r) disk.emplace_back(c.x() + x, c.y() + y, 0.0);
    }
    const double before = largest_gap(disk, points_of(in), 10 * s);
    const double after = largest_gap(disk, all, 10 * s);
    const double cov_before = coverage(disk, points_of(in), 0.6 * s), cov_after = coverage(disk, all, 0.6 * s);
    std::cout << "[upsample] planar hole of radius " << hole_r / s << " spacings: largest gap " << before / s << " -> "
              << after / s << " spacings, covered within 0.6 spacing " << cov_before << " -> " << cov_after
              << ", within 1 spacing " << coverage(disk, points_of(in), s) << " -> " << coverage(disk, all, s) << ", "
              << out.size() << " new points\n";
    CHECK(before > 1.8 * s);
    CHECK(after < 1.2 * s);
    CHECK(cov_before < 0.4);
    CHECK(coverage(disk, all, s) > 0.99);  // an intact hexagonal sampling: every point within s / sqrt(3)
  }
  SECTION("sphere") {
    const Point_with_normal_vector in = sphere_spiral(3000, 0.12);  // spacing ~0.065, cap radius 0.12
    const double s = p_min(points_of(in));
    Point_with_normal_vector out;
    ICon::upsample_point_set(in, std::back_inserter(out), pn);
    std::vector<Point_3> all = points_of(in), cap;
    double worst = 0;
    for (const auto& p : out) {
      all.push_back(p.first);
      worst = std::max(worst, Sphere().distance(p.first));
    }
    for (const auto& p : sample_shape(Sphere(), 200000, 6))
      if (std::acos(p.first.z()) < 0.12) cap.push_back(p.first);
    const double before = largest_gap(cap, points_of(in), 1.0);
    const double after = largest_gap(cap, all, 1.0);
    const double cov_before = coverage(cap, points_of(in), 0.6 * s), cov_after = coverage(cap, all, 0.6 * s);
    std::cout << "[upsample] spherical hole of radius " << 0.12 / s << " spacings: largest gap " << before / s << " -> "
              << after / s << " spacings, covered within 0.6 spacing " << cov_before << " -> " << cov_after
              << ", within 1 spacing " << coverage(cap, points_of(in), s) << " -> " << coverage(cap, all, s)
              << ", new points within " << worst / s << " spacing of the sphere\n";
    CHECK(before > 1.5 * s);
    CHECK(after < 1.2 * s);
    CHECK(cov_before < 0.4);
    CHECK(coverage(cap, all, s) > 0.99);
    CHECK(worst < 0.05 * s);
  }
}

TEST_CASE("upsample: versus CGAL::edge_aware_upsample_point_set on the same input and count", "[upsample]") {
  // A sphere sampled evenly with two holes of about 4 spacings across; both methods get the same
  // oriented input and the same total count (ours at its default spacing), EAR with the parameters
  // of CGAL's own example (sharpness 25, edge sensitivity 0, neighbor radius 3 spacings).
  const double cap = 0.20;  // 4 spacings
  Point_with_normal_vector in;
  for (const auto& p : sphere_spiral(4000)) {
    const double a1 = std::acos(detail::clamp(p.first.z(), -1.0, 1.0));
    const double a2 = std::acos(detail::clamp(p.first.x(), -1.0, 1.0));
    if (a1 >= cap && a2 >= cap) in.push_back(p);
  }
  const double s = p_min(points_of(in));
  Point_with_normal_vector ours, ear;
  ICon::upsample_point_set(in, std::back_inserter(ours), pn.target_spacing(0.5 * s));
  const std::size_t total = in.size() + ours.size();
  CGAL::edge_aware_upsample_point_set<CGAL::Parallel_if_available_tag>(in, std::back_inserter(ear),
                                                                       CGAL::parameters::point_map(Pmap())
                                                                           .normal_map(Nmap())
                                                                           .sharpness_angle(25)
                                                                           .edge_sensitivity(0)
                                                                           .neighbor_radius(3 * s)
                                                                           .number_of_output_points(total));
  struct Row {
    const char* name;
    double mean_d, max_d, cv, gap, cov;
    std::size_t n;
  };
  std::vector<Point_3> holes;
  for (const auto& p : sample_shape(Sphere(), 400000, 8)) {
    const double a1 = std::acos(detail::clamp(p.first.z(), -1.0, 1.0));
    const double a2 = std::acos(detail::clamp(p.first.x(), -1.0, 1.0));
    if (a1 < cap || a2 < cap) holes.push_back(p.first);
  }
  auto row = [&](const char* name, const Point_with_normal_vector& added) {
    Row r{name, 0, 0, 0, 0, 0, added.size()};
    std::vector<Point_3> all = points_of(in);
    for (const auto& p : added) {
      const double d = Sphere().distance(p.first);
      r.mean_d += d;
      r.max_d = std::max(r.max_d, d);
      all.push_back(p.first);
    }
    r.mean_d /= std::max<std::size_t>(1, added.size());
    r.cv = uniformity(all).cv;
    r.gap = largest_gap(holes, all, 1.0);
    r.cov = coverage(holes, all, 0.6 * s);
    std::cout << "[upsample] vs EAR, " << name << ": +" << r.n << " points, distance to the sphere mean "
              << r.mean_d / s << " max " << r.max_d / s << " spacings, NN CV " << r.cv << ", largest gap in the holes "
              << r.gap / s << " spacings, hole area covered within 0.6 spacing " << r.cov << "\n";
    return r;
  };
  const Row a = row("ours", ours), b = row("EAR ", ear);
  const Row none = row("input", Point_with_normal_vector());
  CHECK(a.n > 2 * in.size());
  CHECK(b.n + 50 >= a.n);
  CHECK(none.cov < 0.2);  // the holes are there
  CHECK(a.cov > 0.995);   // ours covers the holes at the target density
  CHECK(b.cov < 0.97);    // EAR leaves part of them open
  CHECK(a.gap < 0.65 * s);
  CHECK(a.gap < b.gap);
  CHECK(a.mean_d < b.mean_d);  // PN patches are on the sphere, EAR's tangent planes are not
  CHECK(a.max_d < 0.05 * s);
  CHECK(a.cv < b.cv);
}

TEST_CASE("upsample: number_of_output_points reaches the count", "[upsample]") {
  const Point_with_normal_vector in = sample_shape(Sphere(), 800, 12);
  for (std::size_t wanted : {std::size_t(2000), std::size_t(9000)}) {
    Point_with_normal_vector out;
    ICon::upsample_point_set(in, std::back_inserter(out), pn.number_of_output_points(wanted));
    CHECK(in.size() + out.size() == wanted);
    const Refinement_quality q = measure(Sphere(), in, out);
    CHECK(q.max_distance < 0.01);
  }
}

TEST_CASE("upsample: adaptive mode, static points are neighbours but never centres", "[upsample]") {
  // Left half static, right half alive: new points only where an alive point is a vertex.
  Point_with_normal_vector in = planar_grid(0.05, Point_3(5, 5, 0), 0.0, 3);
  std::vector<std::tuple<Point_3, Vector_3, bool>> tup;
  for (const auto& p : in) tup.emplace_back(p.first, p.second, p.first.x() < 0.0);
  using T = std::tuple<Point_3, Vector_3, bool>;
  const auto np = ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, T>())
                      .normal_map(CGAL::Nth_of_tuple_property_map<1, T>())
                      .particle_is_static_map(CGAL::Nth_of_tuple_property_map<2, T>());
  Point_with_normal_vector out, all_alive;
  const double target = 0.03;
  ICon::upsample_point_set(tup, std::back_inserter(out), np.target_spacing(target));
  ICon::upsample_point_set(in, std::back_inserter(all_alive), pn.target_spacing(target));
  std::size_t deep_left = 0;
  for (const auto& p : out) deep_left += p.first.x() < -0.1 ? 1 : 0;
  CHECK(out.size() > 300);
  CHECK(deep_left == 0);  // nothing inserted away from the alive points
  CHECK(out.size() < 0.6 * all_alive.size());
}

TEST_CASE("upsample: deterministic for any concurrency tag and thread count", "[upsample]") {
  const Point_with_normal_vector in = sample_shape(Torus(Point_3(0, 0, 0), Vector_3(0, 0, 1), 1.0, 0.35), 3000, 8);
  Point_with_normal_vector ref;
  ICon::upsample_point_set<CGAL::Sequential_tag>(in, std::back_inserter(ref), pn.target_spacing(0.02));
  REQUIRE(ref.size() > 10000);
  for (int threads : {1, 2, 3, 4}) {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    Point_with_normal_vector out;
    ICon::upsample_point_set<CGAL::Parallel_tag>(in, std::back_inserter(out), pn.target_spacing(0.02));
    INFO("threads = " << threads);
    CHECK(same_bits(out, ref));
  }
}

TEST_CASE("upsample: the fans skipped as unchanged since the last pass leave the result bit-identical", "[upsample]") {
  // A plane with a hole and 30 isolated points above it (outliers): the fans of the isolated
  // points and of the rims span gaps that no candidate fills, pass after pass, and are skipped
  // (as on the 1M bench scan). The refinement engine run directly, with and without the skip.
  namespace ii = ICon::internal;
  Point_with_normal_vector in = planar_grid(0.05, Point_3(0.1, -0.05, 0), 0.4, 21);
  Random rng(4);
  for (int i = 0; i < 30; ++i)
    in.emplace_back(Point_3(rng.uniform(-0.8, 0.8), rng.uniform(-0.8, 0.8), rng.uniform(0.1, 0.5)), Vector_3(0, 0, 1));
  auto run = [&](bool reuse, ii::Refinement_report& report) {
    ii::Refinement_state st;
    for (const auto& p : in) {
      st.points.push_back(ii::Vec3(p.first.x(), p.first.y(), p.first.z()));
      st.normals.push_back(ii::Vec3(p.second.x(), p.second.y(), p.second.z()));
    }
    st.can_be_centre.assign(st.points.size(), 1);
    st.original_count = st.points.size();
    ii::Refinement_settings rs;
    rs.target_spacing = 0.03;
    rs.reuse_unchanged_fans = reuse;
    ii::Progress progress;
    report = ii::refine_points<CGAL::Parallel_tag>(st, rs, progress);
    return st.points;
  };
  ii::Refinement_report with_skip, without_skip;
  const ii::Vec3_array a = run(true, with_skip), b = run(false, without_skip);
  std::cout << "[upsample] unchanged fans: " << with_skip.reused_fans << " skipped over " << with_skip.passes
            << " passes, " << a.size() - in.size() << " points inserted\n";
  CHECK(without_skip.reused_fans == 0);
  CHECK(with_skip.reused_fans > 100);  // the skip is exercised
  CHECK(with_skip.passes == without_skip.passes);
  REQUIRE(a.size() == b.size());
  REQUIRE(a.size() > in.size() + 3000);
  CHECK(std::memcmp(a.data(), b.data(), a.size() * sizeof(ii::Vec3)) == 0);
}

TEST_CASE("upsample: invariant under scaling by 1000 and translation by 1e6", "[upsample]") {
  const Point_with_normal_vector in = sample_shape(Sphere(), 1500, 9);
  Point_with_normal_vector moved;
  const Vector_3 t(1e6, -2e6, 3e6);
  for (const auto& p : in) moved.emplace_back(Point_3(0, 0, 0) + 1000.0 * (p.first - Point_3(0, 0, 0)) + t, p.second);
  Point_with_normal_vector a, b;
  ICon::upsample_point_set(in, std::back_inserter(a), pn);
  ICon::upsample_point_set(moved, std::back_inserter(b), pn);
  REQUIRE(a.size() > 100);
  // Rounding of the offset can flip a tie in the greedy order; nearly every point must match.
  std::size_t diff = a.size() > b.size() ? a.size() - b.size() : b.size() - a.size();
  CHECK(double(diff) < 0.01 * double(a.size()));
  double worst = 0;
  for (std::size_t i = 0; i < std::min(a.size(), std::size_t(200)); ++i) {
    const Point_3 back = Point_3(0, 0, 0) + ((b[i].first - t) - Point_3(0, 0, 0)) / 1000.0;
    worst = std::max(worst, std::sqrt(CGAL::squared_distance(back, a[i].first)));
  }
  CHECK(worst < 1e-6);
}

TEST_CASE("upsample: terminates on bad and degenerate input, throws Invalid_input before writing", "[upsample]") {
  Point_with_normal_vector in = sample_shape(Sphere(), 500, 14);
  const Point_with_normal_vector copy = in;
  Point_with_normal_vector out;
  CHECK_THROWS_AS(ICon::upsample_point_set(in, std::back_inserter(out), pn.target_spacing(0.0)), ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::upsample_point_set(in, std::back_inserter(out), pn.target_spacing(-1.0)), ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::upsample_point_set(in, std::back_inserter(out), pn.number_of_output_points(400)),
                  ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::upsample_point_set(in, std::back_inserter(out), pn.number_of_output_points(-1)),
                  ICon::Invalid_input);
  CHECK_THROWS_AS(
      ICon::upsample_point_set(in, std::back_inserter(out), pn.number_of_output_points(4000).target_spacing(0.1)),
      ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::upsample_point_set(in, std::back_inserter(out), pn.number_of_neighbors(2)),
                  ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::upsample_point_set(in, std::back_inserter(out), pn.number_of_neighbors(-1)),
                  ICon::Invalid_input);
  {
    Point_with_normal_vector bad = in;
    bad[7].second = Vector_3(0, 0, 0);
    CHECK_THROWS_AS(ICon::upsample_point_set(bad, std::back_inserter(out), pn), ICon::Invalid_input);
    bad[7].second = Vector_3(0, std::numeric_limits<double>::quiet_NaN(), 0);
    CHECK_THROWS_AS(ICon::upsample_point_set(bad, std::back_inserter(out), pn), ICon::Invalid_input);
    bad = in;
    bad[3].first = Point_3(std::numeric_limits<double>::infinity(), 0, 0);
    CHECK_THROWS_AS(ICon::upsample_point_set(bad, std::back_inserter(out), pn), ICon::Invalid_input);
  }
  {
    Point_with_normal_vector two(in.begin(), in.begin() + 2), none;
    Point_with_normal_vector same(10, in[0]);
    CHECK_THROWS_AS(ICon::upsample_point_set(two, std::back_inserter(out), pn), ICon::Invalid_input);
    CHECK_THROWS_AS(ICon::upsample_point_set(none, std::back_inserter(out), pn), ICon::Invalid_input);
    CHECK_THROWS_AS(ICon::upsample_point_set(same, std::back_inserter(out), pn), ICon::Invalid_input);
  }
  {
    CGAL::Point_set_3<Point_3, Vector_3> no_normals;
    for (const auto& p : in) no_normals.insert(p.first);
    CHECK_THROWS_AS(ICon::upsample_point_set(no_normals, std::back_inserter(out)), ICon::Invalid_input);
  }
  CHECK(out.empty());
  CHECK(same_bits(in, copy));

  // Degenerate but valid inputs terminate: every point duplicated (zero NN distances), a line,
  // opposite normals, a tiny explicit target (capped output).
  {
    Point_with_normal_vector dup = in;
    dup.insert(dup.end(), in.begin(), in.end());
    Point_with_normal_vector o;
    ICon::upsample_point_set(dup, std::back_inserter(o), pn);
    CHECK(o.empty());  // every centre has a neighbour at distance 0: none refinable
  }
  {
    Point_with_normal_vector line;
    for (int i = 0; i < 50; ++i) line.emplace_back(Point_3(0.01 * i, 0, 0), Vector_3(0, 0, 1));
    Point_with_normal_vector o;
    ICon::upsample_point_set(line, std::back_inserter(o), pn.target_spacing(0.001));
    CHECK(o.empty());  // no triangle
  }
  {
    Point_with_normal_vector flip = planar_grid(0.1, Point_3(5, 5, 0), 0.0, 2);
    for (std::size_t i = 0; i < flip.size(); i += 2) flip[i].second = -flip[i].second;
    Point_with_normal_vector o;
    ICon::upsample_point_set(flip, std::back_inserter(o), pn.target_spacing(0.05));
    for (const auto& p : o) CHECK(std::abs(p.first.z()) < 1e-12);
  }
  {
    Point_with_normal_vector small = sample_shape(Sphere(), 20, 3), o;
    ICon::upsample_point_set(small, std::back_inserter(o), pn.target_spacing(1e-4));
    CHECK(o.size() <= ICon::internal::upsample_max_growth * small.size());
    CHECK(!o.empty());
  }
}

TEST_CASE("upsample: cancel throws Operation_cancelled and writes nothing", "[upsample]") {
  const Point_with_normal_vector in = sample_shape(Sphere(), 1000, 15);
  Point_with_normal_vector out;
  int calls = 0;
  const std::function<bool(double)> cb = [&](double) { return ++calls < 2; };
  CHECK_THROWS_AS(ICon::upsample_point_set(in, std::back_inserter(out), pn.target_spacing(0.01).callback(cb)),
                  ICon::Operation_cancelled);
  CHECK(out.empty());
  CHECK(calls == 2);
}

TEST_CASE("upsample: the five range types give the same points (or a clear refusal without normals)", "[upsample]") {
  const Point_with_normal_vector pwn = sample_shape(Sphere(), 1000, 23);
  Point_with_normal_vector expected;
  ICon::upsample_point_set(pwn, std::back_inserter(expected), pn);
  REQUIRE(!expected.empty());

  CGAL::Point_set_3<Point_3, Vector_3> ps;
  ps.add_normal_map();
  for (const auto& p : pwn) ps.insert(p.first, p.second);
  Point_with_normal_vector from_ps;
  ICon::upsample_point_set(ps, std::back_inserter(from_ps));
  CHECK(same_bits(from_ps, expected));

  using T = std::tuple<Point_3, Vector_3, int>;
  std::vector<T> tup;
  for (const auto& p : pwn) tup.emplace_back(p.first, p.second, 3);
  Point_with_normal_vector from_tuples;
  ICon::upsample_point_set(tup, std::back_inserter(from_tuples),
                           ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, T>())
                               .normal_map(CGAL::Nth_of_tuple_property_map<1, T>()));
  CHECK(same_bits(from_tuples, expected));

  std::vector<My_point> mine;
  for (const auto& p : pwn)
    mine.push_back(
        {{p.first.x(), p.first.y(), p.first.z()}, {float(p.second.x()), float(p.second.y()), float(p.second.z())}});
  Point_with_normal_vector from_mine;
  ICon::upsample_point_set(mine, std::back_inserter(from_mine),
                           ICon::parameters::point_map(My_pmap()).normal_map(My_nmap()));
  CHECK(from_mine.size() > expected.size() / 2);  // float normals: close, not the same bits
  CHECK(measure(Sphere(), pwn, from_mine).max_distance < 0.01);

  // Points without normals (a vector of Point_3, a Point_set_3 without normal property) are refused.
  std::vector<Point_3> bare = points_of(pwn);
  Point_with_normal_vector none;
  CHECK_THROWS_AS(ICon::upsample_point_set(bare, std::back_inserter(none)), ICon::Invalid_input);
  CGAL::Point_set_3<Point_3, Vector_3> ps_bare;
  for (const auto& p : pwn) ps_bare.insert(p.first);
  CHECK_THROWS_AS(ICon::upsample_point_set(ps_bare, std::back_inserter(none)), ICon::Invalid_input);
  CHECK(none.empty());
}

}  // namespace test_upsample_point_set_cpp
