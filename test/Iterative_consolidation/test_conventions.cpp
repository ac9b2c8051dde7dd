// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The conventions every operator follows (doc/Iterative_consolidation/index.md, "Conventions"),
// checked across the operators, with one regression test per defect found by the conventions
// issue: the crash on a CGAL::Point_set_3 without normals, the hang on number_of_iterations(-1),
// the garbage from all-zero normals, the false "collinear" at extreme scales, the cancel that was
// reported in three different ways, and the defaults documented but not checked against the code.
#include <Iterative_consolidation/estimate_orientation_aware_normals.h>
#include <Iterative_consolidation/estimate_pca_normals.h>
#include <Iterative_consolidation/orient_normals.h>
#include <Iterative_consolidation/orient_normals_from_reference.h>
#include <Iterative_consolidation/wlop_simplify_and_regularize.h>
#include <Iterative_consolidation/remove_outliers_by_mean_shift.h>
#include <Iterative_consolidation/remove_points_far_from_reference.h>
#include <Iterative_consolidation/apss_project.h>
#include <Iterative_consolidation/apss_repulse.h>
#include <Iterative_consolidation/upsample_point_set.h>
#include <Iterative_consolidation/internal/random.h>

#include <support/metrics.h>
#include <support/shapes.h>

#include <CGAL/Point_set_3.h>
#include <CGAL/property_map.h>

#include <catch2/catch.hpp>

#include <functional>
#include <string>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_conventions_cpp {

namespace {

using namespace ICon_test;
using Pmap = CGAL::First_of_pair_property_map<Point_with_normal>;
using Nmap = CGAL::Second_of_pair_property_map<Point_with_normal>;

auto pn() {
  return ICon::parameters::point_map(Pmap()).normal_map(Nmap());
}

std::vector<Point_3> points_of(const Point_with_normal_vector& pwn) {
  std::vector<Point_3> out;
  for (const auto& p : pwn) out.push_back(p.first);
  return out;
}

template <class F>
std::string message_of(F&& f) {
  try {
    f();
  } catch (const ICon::Invalid_input& e) {
    return e.what();
  }
  return "";
}

struct Sample {
  double xyz[3];
};
struct Sample_map {  // get() takes the element by non-const reference, as some user code does
  using key_type = Sample;
  using value_type = Point_3;
  using reference = Point_3;
  using category = boost::readable_property_map_tag;
  friend Point_3 get(const Sample_map&, Sample& s) { return Point_3(s.xyz[0], s.xyz[1], s.xyz[2]); }
};

}  // namespace

TEST_CASE(
    "conventions: a CGAL::Point_set_3 without normals works where positions suffice, and is refused clearly elsewhere",
    "[conventions]") {
  const Point_with_normal_vector pwn = sample_shape(Sphere(), 3000, 3);
  CGAL::Point_set_3<Point_3> ps;  // no normal property, as IO::read_points gives for an .xyz
  for (const auto& p : pwn) ps.insert(p.first);
  REQUIRE_FALSE(ps.has_normal_map());

  // WLOP: positions only (this crashed in read_normals).
  std::vector<Point_3> particles;
  ICon::wlop_simplify_and_regularize(ps, std::back_inserter(particles));
  REQUIRE(particles.size() == 150);
  double worst = 0.0;
  for (const Point_3& p : particles)
    worst = std::max(worst, std::abs(std::sqrt(CGAL::to_double((p - CGAL::ORIGIN).squared_length())) - 1.0));
  CHECK(worst < 0.02);  // on the unit sphere (spacing about 0.06)
  // The same particles as from a vector of the same points.
  std::vector<Point_3> from_vector, plain = points_of(pwn);
  ICon::wlop_simplify_and_regularize(plain, std::back_inserter(from_vector));
  CHECK(from_vector == particles);
  // Asking for (point, normal) pairs without normals is refused before anything is done.
  std::vector<Point_with_normal> pairs;
  CHECK_THROWS_AS(ICon::wlop_simplify_and_regularize(ps, std::back_inserter(pairs)), ICon::Invalid_input);

  // Reading it never adds a normal property (CGAL 6.0's non-const Point_set_3::normal_map() would).
  CHECK_FALSE(ps.has_normal_map());
  // Functions that need normals say so.
  const std::string m = message_of([&] { ICon::orient_normals(ps, 12); });
  CHECK(m.find("ICon::orient_normals") == 0);
  CHECK(m.find("normal map") != std::string::npos);
  CHECK_THROWS_AS(ICon::estimate_pca_normals(ps, 12), ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::estimate_orientation_aware_normals(ps, 12), ICon::Invalid_input);
  Point_with_normal_vector reference = pwn;
  CHECK_THROWS_AS(ICon::orient_normals_from_reference(reference, ps, 12, pn()), ICon::Invalid_input);
  CHECK_FALSE(ps.has_normal_map());  // the refused calls did not add one either
  // And with the normal property added, the same calls run.
  ps.add_normal_map();
  ICon::estimate_pca_normals(ps, 12);
  ICon::orient_normals(ps, 12);
  std::size_t outward = 0;
  for (auto it = ps.begin(); it != ps.end(); ++it) outward += (ps.normal(*it) * (ps.point(*it) - CGAL::ORIGIN) > 0);
  CHECK(outward == ps.size());
}

TEST_CASE("conventions: counts are range-checked before any conversion (no hang on -1)", "[conventions]") {
  Point_with_normal_vector pwn = sample_shape(Sphere(), 2000, 4);
  const Point_with_normal_vector before = pwn;
  std::vector<Point_3> points = points_of(pwn), out;
  for (const long bad : {-1L, 2000000L}) {
    CHECK_THROWS_AS(ICon::wlop_simplify_and_regularize(points, std::back_inserter(out),
                                                       ICon::parameters::number_of_iterations(bad)),
                    ICon::Invalid_input);
    CHECK_THROWS_AS(ICon::estimate_orientation_aware_normals(pwn, 12, pn().number_of_iterations(bad)),
                    ICon::Invalid_input);
    CHECK_THROWS_AS(ICon::orient_normals(pwn, 12, pn().number_of_iterations(bad)), ICon::Invalid_input);
    CHECK_THROWS_AS(ICon::wlop_simplify_and_regularize(points, std::back_inserter(out),
                                                       ICon::parameters::normal_update_period(bad)),
                    ICon::Invalid_input);
  }
  CHECK_THROWS_AS(ICon::orient_normals(pwn, 12, pn().number_of_iterations(0)), ICon::Invalid_input);  // was clamped
  CHECK_THROWS_AS(ICon::orient_normals(pwn, 12, pn().number_of_iterations(1.5)), ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::orient_normals_from_reference(pwn, before, 12, pn().orientation_neighbors(0), pn()),
                  ICon::Invalid_input);
  // Real options: NaN, infinity and values outside the documented interval.
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  for (const double bad : {nan, inf, -0.1, 0.5})
    CHECK_THROWS_AS(
        ICon::wlop_simplify_and_regularize(points, std::back_inserter(out), ICon::parameters::repulsion_weight(bad)),
        ICon::Invalid_input);
  for (const double bad : {nan, inf, -1.0, 0.0}) {
    CHECK_THROWS_AS(ICon::estimate_pca_normals(pwn, 12, pn().neighbor_radius(bad)), ICon::Invalid_input);
    CHECK_THROWS_AS(ICon::orient_normals_from_reference(pwn, before, 12, pn().neighbor_radius(bad), pn()),
                    ICon::Invalid_input);
    CHECK_THROWS_AS(
        ICon::wlop_simplify_and_regularize(points, std::back_inserter(out), ICon::parameters::neighbor_radius(bad)),
        ICon::Invalid_input);
  }
  CHECK(out.empty());
  CHECK(pwn == before);
  // The message names the option, its range and the value.
  const std::string m = message_of([&] {
    ICon::wlop_simplify_and_regularize(points, std::back_inserter(out), ICon::parameters::number_of_iterations(-1));
  });
  CHECK(m == "ICon::wlop_simplify_and_regularize: number_of_iterations must be an integer in [0, 1000000], got -1");
}

TEST_CASE("conventions: normals are validated the same way everywhere (all-zero normals refused)", "[conventions]") {
  Point_with_normal_vector zero = sample_shape(Sphere(), 2000, 5);
  for (auto& p : zero) p.second = CGAL::NULL_VECTOR;  // what an .xyz read with a normal map gives
  const Point_with_normal_vector before = zero;
  std::vector<Point_with_normal> out;
  const std::string m = message_of([&] { ICon::wlop_simplify_and_regularize(zero, std::back_inserter(out), pn()); });
  CHECK(m.find("ICon::wlop_simplify_and_regularize: every normal is zero") == 0);
  CHECK_THROWS_AS(ICon::orient_normals(zero, 12, pn()), ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::estimate_orientation_aware_normals(zero, 12, pn()), ICon::Invalid_input);
  Point_with_normal_vector particles = sample_shape(Sphere(), 500, 6);
  CHECK_THROWS_AS(ICon::orient_normals_from_reference(particles, zero, 12, pn(), pn()), ICon::Invalid_input);
  // One zero normal among good ones: named by its index.
  Point_with_normal_vector one = sample_shape(Sphere(), 2000, 5);
  one[7].second = CGAL::NULL_VECTOR;
  CHECK(message_of([&] { ICon::orient_normals(one, 12, pn()); }).find("normal 7 is zero") != std::string::npos);
  CHECK(message_of([&] {
          ICon::wlop_simplify_and_regularize(one, std::back_inserter(out), pn());
        }).find("normal 7 is zero") != std::string::npos);
  CHECK(out.empty());
  CHECK(zero == before);
}

TEST_CASE("conventions: extreme scales give the true reason, not 'collinear'", "[conventions]") {
  const Point_with_normal_vector unit = sample_shape(Sphere(), 1000, 7);
  for (const double scale : {1e160, 1e-300}) {
    Point_with_normal_vector scaled;
    for (const auto& p : unit)
      scaled.emplace_back(Point_3(p.first.x() * scale, p.first.y() * scale, p.first.z() * scale), p.second);
    const std::string m = message_of([&] { ICon::estimate_pca_normals(scaled, 12, pn()); });
    INFO(m);
    CHECK(m.find("collinear") == std::string::npos);
    CHECK(m.find("extent") != std::string::npos);
    CHECK(m.find(scale > 1 ? "overflow" : "underflow") != std::string::npos);
  }
  // Within the accepted extents, scale does not change the result (relative thresholds only).
  for (const double scale : {1e-120, 1e120}) {
    Point_with_normal_vector a = unit, b;
    for (const auto& p : unit)
      b.emplace_back(Point_3(p.first.x() * scale, p.first.y() * scale, p.first.z() * scale), p.second);
    ICon::estimate_pca_normals(a, 12, pn());
    ICon::estimate_pca_normals(b, 12, pn());
    double worst = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, 1.0 - std::abs(a[i].second * b[i].second));
    CHECK(worst < 1e-12);
  }
}

TEST_CASE("conventions: every long operator reports a cancel with Operation_cancelled and changes nothing",
          "[conventions]") {
  Point_with_normal_vector pwn = sample_shape(Sphere(), 3000, 8);
  ICon::estimate_pca_normals(pwn, 12, pn());
  ICon::orient_normals(pwn, 12, pn());
  const Point_with_normal_vector before = pwn;
  const std::function<bool(double)> stop = [](double) { return false; };
  Point_with_normal_vector particles(pwn.begin(), pwn.begin() + 300);
  const Point_with_normal_vector particles_before = particles;
  std::vector<Point_with_normal> out;
  CHECK_THROWS_AS(ICon::estimate_pca_normals(pwn, 12, pn().callback(stop)), ICon::Operation_cancelled);
  CHECK_THROWS_AS(ICon::estimate_orientation_aware_normals(pwn, 12, pn().callback(stop)), ICon::Operation_cancelled);
  CHECK_THROWS_AS(ICon::orient_normals(pwn, 12, pn().callback(stop)), ICon::Operation_cancelled);
  CHECK_THROWS_AS(ICon::orient_normals(
                      pwn, 12, pn().callback(stop).orientation_policy(ICon::Orientation_policy::PRIORITY_PROPAGATION)),
                  ICon::Operation_cancelled);
  CHECK_THROWS_AS(ICon::orient_normals_from_reference(particles, pwn, 12, pn().callback(stop), pn()),
                  ICon::Operation_cancelled);
  CHECK_THROWS_AS(ICon::wlop_simplify_and_regularize(pwn, std::back_inserter(out), pn().callback(stop)),
                  ICon::Operation_cancelled);
  // Cancels late in the run too (after the last report but one).
  int calls = 0;
  const std::function<bool(double)> late = [&calls](double f) {
    ++calls;
    return f < 1.0;
  };
  CHECK_THROWS_AS(ICon::wlop_simplify_and_regularize(pwn, std::back_inserter(out), pn().callback(late)),
                  ICon::Operation_cancelled);
  CHECK(calls > 30);
  CHECK(out.empty());
  CHECK(pwn == before);
  CHECK(particles == particles_before);
  try {
    ICon::orient_normals(pwn, 12, pn().callback(stop));
  } catch (const ICon::Operation_cancelled& e) {
    CHECK(std::string(e.what()) == "ICon::orient_normals: cancelled by the callback");
  }
}

TEST_CASE("conventions: the documented defaults are the code's (explicit defaults give the same bits)",
          "[conventions]") {
  Point_with_normal_vector pwn = sample_shape(Torus(), 4000, 9);
  add_gaussian_noise_relative(pwn, 0.002, 10);
  ICon::estimate_pca_normals(pwn, 18, pn());
  ICon::orient_normals(pwn, 18, pn());
  std::vector<Point_with_normal> by_default, explicit_defaults;
  ICon::wlop_simplify_and_regularize(pwn, std::back_inserter(by_default), pn());
  // wlop.md's table: select_percentage 5, number_of_iterations 35, repulsion_weight 0.45,
  // normal_update_period 10, orientation_aware with normals, WLOP kernel with input density, seed
  // 20120901.
  ICon::wlop_simplify_and_regularize(pwn, std::back_inserter(explicit_defaults),
                                     pn().select_percentage(5.0)
                                         .number_of_iterations(35)
                                         .repulsion_weight(0.45)
                                         .normal_update_period(10)
                                         .orientation_aware(true)
                                         .wlop_kernel(ICon::Wlop_kernel::WLOP)
                                         .require_uniform_sampling(true)
                                         .random_seed(20120901u));
  CHECK(by_default == explicit_defaults);
  // A different value of each changes the result (the option is read).
  std::vector<Point_with_normal> other;
  ICon::wlop_simplify_and_regularize(pwn, std::back_inserter(other), pn().repulsion_weight(0.3));
  CHECK(other != by_default);
  other.clear();
  ICon::wlop_simplify_and_regularize(pwn, std::back_inserter(other), pn().random_seed(7u));
  CHECK(other != by_default);

  // orient_normals_from_reference: orientation_neighbors 18, neighbor_radius L_avg (h = 2 L_avg).
  Point_with_normal_vector a(pwn.begin(), pwn.begin() + 400), b = a;
  ICon::orient_normals_from_reference(a, pwn, 12, pn(), pn());
  ICon::orient_normals_from_reference(b, pwn, 12, pn().orientation_neighbors(18), pn());
  CHECK(a == b);
  // OAPCA: one pass; orient_normals: one round, MST policy, no flip.
  Point_with_normal_vector c = pwn, d = pwn;
  ICon::estimate_orientation_aware_normals(c, 12, pn());
  ICon::estimate_orientation_aware_normals(d, 12, pn().number_of_iterations(1));
  CHECK(c == d);
  ICon::orient_normals(c, 12, pn());
  ICon::orient_normals(d, 12,
                       pn().number_of_iterations(1).flip_orientation(false).orientation_policy(
                           ICon::Orientation_policy::MINIMUM_SPANNING_TREE));
  CHECK(c == d);
}

TEST_CASE("conventions: the seeded random subset is fixed (golden values)", "[conventions]") {
  // The initial particles of every WLOP run depend on this draw: it must not change silently
  // between versions or platforms (std::mt19937_64 and the rejection sampling are specified).
  ICon::internal::Random rng(ICon::internal::default_random_seed);
  const std::vector<std::size_t> subset = ICon::internal::random_subset(1000, 8, rng);
  const std::vector<std::size_t> golden = {6, 100, 156, 528, 555, 759, 947, 993};
  CHECK(subset == golden);
}

TEST_CASE("conventions: a hand-written lvalue property map with a non-const key works on a non-const range",
          "[conventions]") {
  std::vector<Sample> samples;
  for (const auto& p : sample_shape(Sphere(), 2000, 11))
    samples.push_back(Sample{{p.first.x(), p.first.y(), p.first.z()}});
  std::vector<Point_3> out;
  ICon::wlop_simplify_and_regularize(samples, std::back_inserter(out), ICon::parameters::point_map(Sample_map()));
  CHECK(out.size() == 100);
}

TEST_CASE("conventions: the later operators report a cancel the same way and change nothing", "[conventions]") {
  Point_with_normal_vector pwn = sample_shape(Sphere(), 3000, 12);
  const Point_with_normal_vector before = pwn;
  const std::function<bool(double)> stop = [](double) { return false; };
  std::vector<Point_with_normal> out;
  CHECK_THROWS_AS(ICon::remove_outliers_by_mean_shift(pwn, 20, pn().callback(stop)), ICon::Operation_cancelled);
  Point_with_normal_vector reference(pwn.begin(), pwn.begin() + 1500);
  CHECK_THROWS_AS(ICon::remove_points_far_from_reference(pwn, reference, pn().callback(stop), pn()),
                  ICon::Operation_cancelled);
  CHECK_THROWS_AS(ICon::apss_project(pwn, pn().callback(stop)), ICon::Operation_cancelled);
  CHECK_THROWS_AS(ICon::apss_repulse(pwn, pn().callback(stop)), ICon::Operation_cancelled);
  CHECK_THROWS_AS(ICon::upsample_point_set(pwn, std::back_inserter(out), pn().callback(stop)),
                  ICon::Operation_cancelled);
  CHECK(out.empty());
  CHECK(pwn == before);
  // And a count given as -1 is refused, never converted.
  CHECK_THROWS_AS(ICon::apss_project(pwn, pn().number_of_iterations(-1)), ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::apss_repulse(pwn, pn().number_of_iterations(-1)), ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::remove_outliers_by_mean_shift(pwn, 20, pn().number_of_iterations(-1)), ICon::Invalid_input);
  CHECK(pwn == before);
}

}  // namespace test_conventions_cpp
