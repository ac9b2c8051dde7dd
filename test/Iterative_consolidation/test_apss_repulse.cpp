// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Tests of ICon::apss_repulse (APSS-based repulsion, thesis Eqs. 3.11-3.17, issue 10): a sphere
// with a dense cap and a sparse remainder (uniformity, coverage, particles into the sparse
// region, distance to the sphere, against no repulsion), a plane with a hole (the plane-limit
// move), static particles, determinism, order independence, bad input, cancel, range types.
#include <Iterative_consolidation/apss_repulse.h>

#include <support/shapes.h>
#include "test_helpers.h"

#include <CGAL/Point_set_3.h>
#include <CGAL/property_map.h>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <numeric>
#include <tuple>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_apss_repulse_cpp {

namespace {

using namespace ICon_test;

/// Unit sphere: `dense` particles on the cap z > 0.5 (a quarter of the area), `sparse` on the rest,
/// exact outward normals.
Point_with_normal_vector dense_cap_sphere(std::size_t dense, std::size_t sparse, std::uint64_t seed) {
  Random rng(seed);
  Point_with_normal_vector out;
  std::size_t d = 0, s = 0;
  while (d < dense || s < sparse) {
    const Vector_3 u = rng.unit_vector();
    const bool cap = u.z() > 0.5;
    if (cap && d < dense) {
      out.emplace_back(CGAL::ORIGIN + u, u);
      ++d;
    }
    if (!cap && s < sparse) {
      out.emplace_back(CGAL::ORIGIN + u, u);
      ++s;
    }
  }
  return out;
}

struct Repulsion_uniformity {
  double cv = 0.0;               ///< coefficient of variation of the nearest-neighbour distance
  double coverage = 0.0;         ///< fraction of a uniform probe set within `radius` of a particle
  double sparse_fraction = 0.0;  ///< particles outside the cap
  double max_surface = 0.0;      ///< max | |x| - 1 |
};

Repulsion_uniformity measure(const Point_with_normal_vector& p, double coverage_radius) {
  Repulsion_uniformity u;
  const std::size_t n = p.size();
  std::vector<double> nn(n, std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) {
      const double d = CGAL::squared_distance(p[i].first, p[j].first);
      nn[i] = std::min(nn[i], d);
      nn[j] = std::min(nn[j], d);
    }
  double mean = 0.0, m2 = 0.0;
  for (double& d : nn) {
    d = std::sqrt(d);
    mean += d;
  }
  mean /= double(n);
  for (double d : nn) m2 += (d - mean) * (d - mean);
  u.cv = std::sqrt(m2 / double(n)) / mean;
  const auto probes = sample_shape(Sphere(Point_3(0, 0, 0), 1.0), 10000, 99);
  std::size_t covered = 0;
  for (const auto& q : probes) {
    double best = std::numeric_limits<double>::infinity();
    for (const auto& x : p) best = std::min(best, CGAL::squared_distance(q.first, x.first));
    covered += best <= coverage_radius * coverage_radius;
  }
  u.coverage = double(covered) / double(probes.size());
  std::size_t sparse = 0;
  for (const auto& x : p) {
    sparse += x.first.z() <= 0.5;
    u.max_surface = std::max(u.max_surface, std::abs(std::sqrt((x.first - CGAL::ORIGIN).squared_length()) - 1.0));
  }
  u.sparse_fraction = double(sparse) / double(n);
  return u;
}

}  // namespace

TEST_CASE("apss_repulse: a sphere with a dense cap becomes more uniform and stays on the sphere", "[apss]") {
  const auto input = dense_cap_sphere(1200, 800, 1);
  const double ideal_spacing = std::sqrt(4.0 * pi / 2000.0);  // uniform spacing of 2000 particles
  const Repulsion_uniformity none = measure(input, ideal_spacing);
  std::cout << "[apss] repulsion, dense cap sphere (1200 + 800): passes 0: CV " << none.cv << ", coverage "
            << none.coverage << ", outside the cap " << none.sparse_fraction << "\n";
  Repulsion_uniformity prev = none;
  for (unsigned passes : {2u, 10u, 30u}) {
    auto p = input;
    ICon::apss_repulse(p, pwn_np().number_of_iterations(passes));
    const Repulsion_uniformity u = measure(p, ideal_spacing);
    std::cout << "[apss] repulsion passes " << passes << ": CV " << u.cv << ", coverage " << u.coverage
              << ", outside the cap " << u.sparse_fraction << ", max distance to the sphere " << u.max_surface << "\n";
    INFO("passes " << passes);
    CHECK(u.cv < prev.cv);
    CHECK(u.coverage > prev.coverage);
    CHECK(u.sparse_fraction > prev.sparse_fraction);
    CHECK(u.max_surface < 1e-9);  // exact normals: the APSS of a sphere sampling is the sphere
    // Normals re-estimated, outward.
    double worst = 0.0;
    for (const auto& x : p) {
      const Vector_3 r = (x.first - CGAL::ORIGIN) / std::sqrt((x.first - CGAL::ORIGIN).squared_length());
      worst = std::max(worst, std::acos(std::clamp(r * x.second, -1.0, 1.0)) * 180.0 / pi);
    }
    CHECK(worst < 10.0);
    prev = u;
  }
}

TEST_CASE("apss_repulse: a plane with a hole: exact plane-limit moves into the hole", "[apss]") {
  Random rng(5);
  Point_with_normal_vector p;
  const double offset = 1e6;
  while (p.size() < 2000) {
    const double x = rng.uniform(-1, 1), y = rng.uniform(-1, 1);
    if (x * x + y * y < 0.3 * 0.3) continue;
    p.emplace_back(Point_3(offset + x, offset + y, offset), Vector_3(0, 0, 1));
  }
  auto hole_radius = [&](const Point_with_normal_vector& q) {
    double r = std::numeric_limits<double>::infinity();
    for (const auto& x : q) r = std::min(r, std::hypot(x.first.x() - offset, x.first.y() - offset));
    return r;
  };
  const double before = hole_radius(p);
  ICon::apss_repulse(p, pwn_np().number_of_iterations(10));
  const double after = hole_radius(p);
  double off_plane = 0.0;
  for (const auto& x : p) off_plane = std::max(off_plane, std::abs(x.first.z() - offset));
  std::cout << "[apss] repulsion, plane with a hole of radius 0.3 at +1e6: empty radius " << before << " -> " << after
            << " after 10 passes, max off-plane " << off_plane << "\n";
  CHECK(after < before - 0.02);
  CHECK(off_plane < 1e-9);
  double worst_normal = 0.0;
  for (const auto& x : p) worst_normal = std::max(worst_normal, std::abs(x.second.z() - 1.0));
  CHECK(worst_normal < 1e-12);
}

TEST_CASE("apss_repulse: static particles do not move but push", "[apss]") {
  const auto input = dense_cap_sphere(600, 400, 2);
  std::vector<std::tuple<Point_3, Vector_3, bool>> t;
  for (const auto& p : input) t.emplace_back(p.first, p.second, p.first.x() > 0.0);
  ICon::apss_repulse(t, ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, decltype(t)::value_type>())
                            .normal_map(CGAL::Nth_of_tuple_property_map<1, decltype(t)::value_type>())
                            .particle_is_static_map(CGAL::Nth_of_tuple_property_map<2, decltype(t)::value_type>())
                            .number_of_iterations(3));
  std::size_t moved = 0, statics_moved = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    const bool st = std::get<2>(t[i]);
    const bool same = std::get<0>(t[i]) == input[i].first && std::get<1>(t[i]) == input[i].second;
    if (st)
      statics_moved += !same;
    else
      moved += !same;
  }
  CHECK(statics_moved == 0);
  CHECK(moved > 300);
  // All static: nothing moves.
  auto all = t;
  for (auto& e : all) std::get<2>(e) = true;
  const auto all0 = all;
  ICon::apss_repulse(all, ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, decltype(t)::value_type>())
                              .normal_map(CGAL::Nth_of_tuple_property_map<1, decltype(t)::value_type>())
                              .particle_is_static_map(CGAL::Nth_of_tuple_property_map<2, decltype(t)::value_type>()));
  CHECK(all == all0);
}

TEST_CASE("apss_repulse: deterministic across tags, independent of the order, scale and offset", "[apss]") {
  auto input = dense_cap_sphere(900, 600, 3);
  add_normal_noise(input, 3.0, 4);
  auto seq = input, par = input;
  ICon::apss_repulse<CGAL::Sequential_tag>(seq, pwn_np());
  ICon::apss_repulse<CGAL::Parallel_tag>(par, pwn_np());
  CHECK(same_bits(seq, par));
  auto rev = input;
  std::reverse(rev.begin(), rev.end());
  ICon::apss_repulse(rev, pwn_np());
  std::reverse(rev.begin(), rev.end());
  double worst_order = 0.0;
  for (std::size_t i = 0; i < rev.size(); ++i)
    worst_order = std::max(worst_order, std::sqrt(CGAL::squared_distance(rev[i].first, seq[i].first)));
  // Positions are bit-identical (canonical order of every sum); the normal re-estimation breaks kNN
  // distance ties by index, which only duplicates could meet.
  CHECK(worst_order == 0.0);

  const double scale = 1000.0;
  const Vector_3 offset(1e6, 2e6, -1e6);
  auto moved = input;
  for (auto& p : moved) p.first = Point_3(p.first.x() * scale, p.first.y() * scale, p.first.z() * scale) + offset;
  ICon::apss_repulse(moved, pwn_np());
  double worst = 0.0;
  for (std::size_t i = 0; i < moved.size(); ++i) {
    const Point_3 back((moved[i].first.x() - offset.x()) / scale, (moved[i].first.y() - offset.y()) / scale,
                       (moved[i].first.z() - offset.z()) / scale);
    worst = std::max(worst, std::sqrt(CGAL::squared_distance(back, seq[i].first)));
  }
  std::cout << "[apss] repulsion x1000 and +1e6: max position difference " << worst << "\n";
  CHECK(worst < 1e-8);
}

TEST_CASE("apss_repulse: bad input throws before anything is modified, cancel leaves it", "[apss]") {
  auto p = dense_cap_sphere(300, 200, 6);
  const auto p0 = p;
  auto expect_throw = [&](auto&& f, const char* what) {
    INFO(what);
    CHECK_THROWS_AS(f(), ICon::Invalid_input);
    CHECK(same_bits(p, p0));
  };
  expect_throw([&] { ICon::apss_repulse(p, pwn_np().neighbor_radius(0.0)); }, "h = 0");
  expect_throw([&] { ICon::apss_repulse(p, pwn_np().neighbor_radius(-0.1)); }, "h < 0");
  expect_throw([&] { ICon::apss_repulse(p, pwn_np().repulsion_weight(0.5)); }, "mu = 0.5");
  expect_throw([&] { ICon::apss_repulse(p, pwn_np().repulsion_weight(-0.1)); }, "mu < 0");
  expect_throw([&] { ICon::apss_repulse(p, pwn_np().repulsion_angle_factor(-0.1)); }, "kappa < 0");
  expect_throw([&] { ICon::apss_repulse(p, pwn_np().repulsion_angle_factor(std::nan(""))); }, "kappa NaN");
  expect_throw([&] { ICon::apss_repulse(p, pwn_np().number_of_iterations(-1)); }, "passes -1");
  auto two = Point_with_normal_vector(p.begin(), p.begin() + 2);
  CHECK_THROWS_AS(ICon::apss_repulse(two, pwn_np()), ICon::Invalid_input);
  auto zero = p;
  zero[5].second = Vector_3(0, 0, 0);
  const auto zero0 = zero;
  CHECK_THROWS_WITH(ICon::apss_repulse(zero, pwn_np()), Catch::Contains("normal 5 is zero"));
  CHECK(same_bits(zero, zero0));
  Point_with_normal_vector same(10, Point_with_normal(Point_3(1, 2, 3), Vector_3(0, 0, 1)));
  CHECK_THROWS_AS(ICon::apss_repulse(same, pwn_np()), ICon::Invalid_input);
  CGAL::Point_set_3<Point_3, Vector_3> ps;
  for (const auto& x : p) ps.insert(x.first);
  CHECK_THROWS_WITH(ICon::apss_repulse(ps), Catch::Contains("no normal map"));

  // 0 passes: unchanged. Cancel: unchanged.
  ICon::apss_repulse(p, pwn_np().number_of_iterations(0));
  CHECK(same_bits(p, p0));
  CHECK_THROWS_AS(
      ICon::apss_repulse(p, pwn_np().callback(std::function<bool(double)>([](double f) { return f < 0.4; }))),
      ICon::Operation_cancelled);
  CHECK(same_bits(p, p0));
}

TEST_CASE("apss_repulse: Point_set_3 with normals gives the pairs' result", "[apss]") {
  const auto input = dense_cap_sphere(300, 200, 7);
  auto expected = input;
  ICon::apss_repulse(expected, pwn_np());
  CGAL::Point_set_3<Point_3, Vector_3> ps;
  ps.add_normal_map();
  for (const auto& x : input) ps.insert(x.first, x.second);
  ICon::apss_repulse(ps);
  bool same = true;
  std::size_t i = 0;
  for (auto it = ps.begin(); it != ps.end(); ++it, ++i)
    same = same && ps.point(*it) == expected[i].first && ps.normal(*it) == expected[i].second;
  CHECK(same);
}

TEST_CASE("apss_repulse engine: normals signed from a reference point set (Algorithm 2)", "[apss]") {
  using namespace ICon::internal;
  const auto input = dense_cap_sphere(600, 400, 8);
  Vec3_array particles, normals, ref_points, ref_normals;
  for (const auto& p : input) {
    particles.emplace_back(p.first.x(), p.first.y(), p.first.z());
    normals.emplace_back(p.second.x(), p.second.y(), p.second.z());
  }
  for (const auto& p : sample_shape(Sphere(Point_3(0, 0, 0), 1.0), 5000, 9)) {
    ref_points.emplace_back(p.first.x(), p.first.y(), p.first.z());
    ref_normals.emplace_back(p.second.x(), p.second.y(), p.second.z());
  }
  Kd_tree ref_tree;
  ref_tree.build(ref_points.data(), ref_points.size());
  Apss_repulsion_settings s;
  s.l_avg = order_independent_mean_knn_spacing<CGAL::Sequential_tag>(particles, 20);
  s.h = 2.0 * s.l_avg;
  std::vector<std::uint8_t> none;
  ICon::parameters::Default_named_parameters np;
  Progress progress(np);
  // Without a reference the re-estimated normals keep the previous sign (outward here).
  auto p1 = particles;
  auto n1 = normals;
  REQUIRE(apss_repulse_particles<CGAL::Parallel_tag>(p1, n1, none, s, Apss_orientation_reference{}, progress));
  std::size_t outward = 0;
  for (std::size_t i = 0; i < p1.size(); ++i) outward += n1[i].dot(p1[i]) > 0.0;
  CHECK(outward == p1.size());
  // With the reference (outward) the sign follows P even where a particle's normal had been flipped
  // after the passes: run with all normals flipped inward (a consistent inward APSS, so positions
  // are the same) and check the output is outward.
  auto p2 = particles;
  auto n2 = normals;
  for (auto& n : n2) n = -n;
  REQUIRE(apss_repulse_particles<CGAL::Parallel_tag>(p2, n2, none, s,
                                                     Apss_orientation_reference{&ref_normals, &ref_tree}, progress));
  outward = 0;
  double worst = 0.0;
  for (std::size_t i = 0; i < p2.size(); ++i) {
    outward += n2[i].dot(p2[i]) > 0.0;
    worst = std::max(worst, (p2[i] - p1[i]).norm());
  }
  CHECK(outward == p2.size());
  CHECK(worst < 1e-12);
}

namespace {
struct Particle {
  double p[3];
  float n[3];
  bool pinned;
};
struct Particle_point_map {
  using key_type = Particle;
  using value_type = Point_3;
  using reference = Point_3;
  using category = boost::read_write_property_map_tag;
  friend Point_3 get(const Particle_point_map&, const Particle& q) { return Point_3(q.p[0], q.p[1], q.p[2]); }
  friend void put(const Particle_point_map&, Particle& q, const Point_3& v) {
    q.p[0] = v.x();
    q.p[1] = v.y();
    q.p[2] = v.z();
  }
};
struct Particle_normal_map {
  using key_type = Particle;
  using value_type = Vector_3;
  using reference = Vector_3;
  using category = boost::read_write_property_map_tag;
  friend Vector_3 get(const Particle_normal_map&, const Particle& q) { return Vector_3(q.n[0], q.n[1], q.n[2]); }
  friend void put(const Particle_normal_map&, Particle& q, const Vector_3& v) {
    q.n[0] = float(v.x());
    q.n[1] = float(v.y());
    q.n[2] = float(v.z());
  }
};
struct Particle_pinned_map {
  using key_type = Particle;
  using value_type = bool;
  using reference = bool;
  using category = boost::readable_property_map_tag;
  friend bool get(const Particle_pinned_map&, const Particle& q) { return q.pinned; }
};
}  // namespace

TEST_CASE("apss_repulse: a user struct with float normals and its own constrained map", "[apss]") {
  const auto input = dense_cap_sphere(300, 200, 10);
  std::vector<Particle> user;
  Point_with_normal_vector pairs;
  std::vector<unsigned char> pinned;
  for (std::size_t i = 0; i < input.size(); ++i) {
    const auto& x = input[i];
    Particle q{{x.first.x(), x.first.y(), x.first.z()},
               {float(x.second.x()), float(x.second.y()), float(x.second.z())},
               i % 3 == 0};
    user.push_back(q);
    pairs.emplace_back(x.first, Vector_3(q.n[0], q.n[1], q.n[2]));
    pinned.push_back(q.pinned);
  }
  ICon::apss_repulse(user, ICon::parameters::point_map(Particle_point_map())
                               .normal_map(Particle_normal_map())
                               .particle_is_static_map(Particle_pinned_map()));
  // The pairs with the same (float) normals and a constrained map keyed by the pair (its index).
  std::vector<std::tuple<Point_3, Vector_3, bool>> t;
  for (std::size_t i = 0; i < pairs.size(); ++i) t.emplace_back(pairs[i].first, pairs[i].second, pinned[i] != 0);
  using T = std::tuple<Point_3, Vector_3, bool>;
  ICon::apss_repulse(t, ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, T>())
                            .normal_map(CGAL::Nth_of_tuple_property_map<1, T>())
                            .particle_is_static_map(CGAL::Nth_of_tuple_property_map<2, T>()));
  bool same = true;
  for (std::size_t i = 0; i < user.size(); ++i)
    same = same && Point_3(user[i].p[0], user[i].p[1], user[i].p[2]) == std::get<0>(t[i]) &&
           user[i].n[0] == float(std::get<1>(t[i]).x());
  CHECK(same);
  for (std::size_t i = 0; i < user.size(); i += 3)
    CHECK(Point_3(user[i].p[0], user[i].p[1], user[i].p[2]) == input[i].first);
}

TEST_CASE("apss_repulse: the documented defaults are the code's", "[apss]") {
  const auto input = dense_cap_sphere(400, 300, 11);
  auto a = input, b = input;
  ICon::apss_repulse(a, pwn_np());
  ICon::apss_repulse(b,
                     pwn_np().number_of_iterations(2).repulsion_weight(0.45).repulsion_angle_factor(1.0 / (2.0 * pi)));
  CHECK(same_bits(a, b));
}

TEST_CASE("apss_repulse: orientation_reference signs the re-estimated normals from a reference set", "[apss]") {
  const auto input = dense_cap_sphere(600, 400, 8);
  const auto reference = sample_shape(Sphere(Point_3(0, 0, 0), 1.0), 5000, 9);  // outward normals
  auto inward = input;
  for (auto& p : inward) p.second = -p.second;
  auto count_outward = [](const Point_with_normal_vector& p) {
    std::size_t n = 0;
    for (const auto& x : p) n += (x.first - CGAL::ORIGIN) * x.second > 0.0;
    return n;
  };
  // Without the option the re-estimated normals keep the particles' (inward) sign.
  auto plain = inward;
  ICon::apss_repulse(plain, pwn_np());
  CHECK(count_outward(plain) == 0);
  // With an outward reference every normal comes out outward; the positions are those of the
  // inward run (a consistently oriented APSS does not depend on the sign of its normals).
  auto signed_by_ref = inward;
  ICon::apss_repulse(signed_by_ref, pwn_np().orientation_reference(reference));
  CHECK(count_outward(signed_by_ref) == signed_by_ref.size());
  double worst = 0.0, worst_normal = 0.0;
  for (std::size_t i = 0; i < plain.size(); ++i) {
    worst = std::max(worst, std::sqrt(CGAL::squared_distance(plain[i].first, signed_by_ref[i].first)));
    worst_normal = std::max(worst_normal, std::sqrt((plain[i].second + signed_by_ref[i].second).squared_length()));
  }
  CHECK(worst == 0.0);          // the reference only changes signs: positions bit for bit
  CHECK(worst_normal < 1e-12);  // and the normals are the negated ones
  // The documented default of orientation_neighbors (18) is the code's; another k still orients.
  auto k18 = inward, k1 = inward;
  ICon::apss_repulse(k18, pwn_np().orientation_reference(reference).orientation_neighbors(18));
  CHECK(same_bits(k18, signed_by_ref));
  ICon::apss_repulse(k1, pwn_np().orientation_reference(reference).orientation_neighbors(1));
  CHECK(count_outward(k1) == k1.size());
  // Deterministic across tags with the option.
  auto seq = inward, par = inward;
  ICon::apss_repulse<CGAL::Sequential_tag>(seq, pwn_np().orientation_reference(reference));
  ICon::apss_repulse<CGAL::Parallel_tag>(par, pwn_np().orientation_reference(reference));
  CHECK(same_bits(seq, par));
  CHECK(same_bits(seq, signed_by_ref));
  // Point_set_3 particles with a Point_set_3 reference: the pairs' result.
  CGAL::Point_set_3<Point_3, Vector_3> ps, ref_ps;
  ps.add_normal_map();
  ref_ps.add_normal_map();
  for (const auto& x : inward) ps.insert(x.first, x.second);
  for (const auto& x : reference) ref_ps.insert(x.first, x.second);
  ICon::apss_repulse(ps, ICon::parameters::orientation_reference(ref_ps));
  bool same = true;
  std::size_t i = 0;
  for (auto it = ps.begin(); it != ps.end(); ++it, ++i)
    same = same && ps.point(*it) == signed_by_ref[i].first && ps.normal(*it) == signed_by_ref[i].second;
  CHECK(same);
}

TEST_CASE("apss_repulse: a bad orientation_reference throws before anything is modified", "[apss]") {
  auto p = dense_cap_sphere(300, 200, 12);
  const auto p0 = p;
  const auto reference = sample_shape(Sphere(Point_3(0, 0, 0), 1.0), 500, 13);
  auto expect_throw = [&](auto&& f, const char* what, const char* message) {
    INFO(what);
    CHECK_THROWS_WITH(f(), Catch::Contains(message));
    CHECK_THROWS_AS(f(), ICon::Invalid_input);
    CHECK(same_bits(p, p0));
  };
  const Point_with_normal_vector empty;
  expect_throw([&] { ICon::apss_repulse(p, pwn_np().orientation_reference(empty)); }, "empty", "is empty");
  auto zero = reference;
  zero[7].second = Vector_3(0, 0, 0);
  expect_throw([&] { ICon::apss_repulse(p, pwn_np().orientation_reference(zero)); }, "zero normal",
               "orientation_reference normal 7 is zero");
  auto nan_point = reference;
  nan_point[3].first = Point_3(std::nan(""), 0, 0);
  expect_throw([&] { ICon::apss_repulse(p, pwn_np().orientation_reference(nan_point)); }, "NaN point",
               "orientation_reference point");
  auto nan_normal = reference;
  nan_normal[4].second = Vector_3(0, std::numeric_limits<double>::infinity(), 0);
  expect_throw([&] { ICon::apss_repulse(p, pwn_np().orientation_reference(nan_normal)); }, "inf normal",
               "orientation_reference normal");
  expect_throw([&] { ICon::apss_repulse(p, pwn_np().orientation_reference(reference).orientation_neighbors(0)); },
               "k_ref = 0", "orientation_neighbors");
  expect_throw([&] { ICon::apss_repulse(p, pwn_np().orientation_reference(reference).orientation_neighbors(-1)); },
               "k_ref = -1", "orientation_neighbors");
  CGAL::Point_set_3<Point_3, Vector_3> ps, no_normals;
  ps.add_normal_map();
  for (const auto& x : p) ps.insert(x.first, x.second);
  for (const auto& x : reference) no_normals.insert(x.first);
  const auto ps0 = std::vector<Point_3>(ps.points().begin(), ps.points().end());
  CHECK_THROWS_WITH(ICon::apss_repulse(ps, ICon::parameters::orientation_reference(no_normals)),
                    Catch::Contains("orientation_reference has no normals"));
  CHECK(std::equal(ps0.begin(), ps0.end(), ps.points().begin()));
}

}  // namespace test_apss_repulse_cpp
