// Tests of include/Iterative_consolidation/compute_deformation_scale.h (thesis Eq. 4.1,
// ALGORITHMS.md section 8.1): values against brute force, range [0, 1], continuity (Lipschitz
// bound 1 / dist(S, H)), determinism, bad input, range types.
#include <Iterative_consolidation/compute_deformation_scale.h>

#include "support/deformation_fixtures.h"
#include "test_helpers.h"

#include <CGAL/property_map.h>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_compute_deformation_scale_cpp {

using namespace ICon_test;
using ICon::Deformation_role;

namespace {
std::vector<double> scale(const Region_cloud& c) {
  std::vector<double> t;
  ICon::compute_deformation_scale(c.pwn, CGAL::make_property_map(c.roles), std::back_inserter(t), pwn_point_np());
  return t;
}
}  // namespace

TEST_CASE("compute_deformation_scale: Eq. 4.1 against brute force, in [0, 1], continuous", "[deformation]") {
  const Region_cloud c = cylinder_cloud(6000);
  const std::vector<double> t = scale(c);
  REQUIRE(t.size() == c.pwn.size());
  std::vector<std::size_t> s, h, d;
  for (std::size_t i = 0; i < c.roles.size(); ++i)
    (c.roles[i] == Deformation_role::STATIC_REGION   ? s
     : c.roles[i] == Deformation_role::HANDLE_REGION ? h
                                                     : d)
        .push_back(i);
  auto nearest = [&](const Point_3& p, const std::vector<std::size_t>& set) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t j : set) best = std::min(best, CGAL::squared_distance(p, c.pwn[j].first));
    return std::sqrt(best);
  };
  double err = 0, tmin = 1, tmax = 0;
  for (std::size_t i : s) CHECK(t[i] == 0.0);
  for (std::size_t i : h) CHECK(t[i] == 1.0);
  for (std::size_t i : d) {
    const double ds = nearest(c.pwn[i].first, s), dh = nearest(c.pwn[i].first, h);
    err = std::max(err, std::abs(t[i] - ds / (ds + dh)));
    tmin = std::min(tmin, t[i]);
    tmax = std::max(tmax, t[i]);
  }
  // Continuity: d_S and d_H are 1-Lipschitz and d_S + d_H >= dist(S, H), so
  // |t(p) - t(q)| <= |p - q| / dist(S, H) for p, q in D.
  double gap = std::numeric_limits<double>::infinity();
  for (std::size_t i : s) gap = std::min(gap, nearest(c.pwn[i].first, h));
  double worst_ratio = 0;
  for (std::size_t a = 0; a < d.size(); a += 3)
    for (std::size_t b = a + 1; b < d.size(); b += 5) {
      const double dist = std::sqrt(CGAL::squared_distance(c.pwn[d[a]].first, c.pwn[d[b]].first));
      if (dist > 0) worst_ratio = std::max(worst_ratio, std::abs(t[d[a]] - t[d[b]]) * gap / dist);
    }
  INFO("|D| " << d.size() << ": t in [" << tmin << ", " << tmax << "], max error vs brute force " << err
              << ", max |dt| dist(S,H) / |dp| = " << worst_ratio << " (bound 1)");
  CHECK(err <= 1e-15);
  CHECK(tmin >= 0.0);
  CHECK(tmax <= 1.0);
  CHECK(tmin < 0.05);
  CHECK(tmax > 0.95);
  CHECK(worst_ratio <= 1.0 + 1e-12);
}

TEST_CASE("compute_deformation_scale: deterministic, bad input, range types", "[deformation]") {
  const Region_cloud c = cylinder_cloud(20000);
  const auto roles = CGAL::make_property_map(c.roles);
  std::vector<double> a, b;
  ICon::compute_deformation_scale<CGAL::Sequential_tag>(c.pwn, roles, std::back_inserter(a), pwn_point_np());
  ICon::compute_deformation_scale<CGAL::Parallel_tag>(c.pwn, roles, std::back_inserter(b), pwn_point_np());
  CHECK(a == b);

  std::vector<double> out;
  std::vector<Deformation_role> no_h = c.roles, no_s = c.roles, bad = c.roles;
  for (auto& r : no_h)
    if (r == Deformation_role::HANDLE_REGION) r = Deformation_role::STATIC_REGION;
  for (auto& r : no_s)
    if (r == Deformation_role::STATIC_REGION) r = Deformation_role::HANDLE_REGION;
  bad[3] = static_cast<Deformation_role>(3);
  CHECK_THROWS_AS(
      ICon::compute_deformation_scale(c.pwn, CGAL::make_property_map(no_h), std::back_inserter(out), pwn_point_np()),
      ICon::Invalid_input);
  CHECK_THROWS_AS(
      ICon::compute_deformation_scale(c.pwn, CGAL::make_property_map(no_s), std::back_inserter(out), pwn_point_np()),
      ICon::Invalid_input);
  CHECK_THROWS_AS(
      ICon::compute_deformation_scale(c.pwn, CGAL::make_property_map(bad), std::back_inserter(out), pwn_point_np()),
      ICon::Invalid_input);
  Point_with_normal_vector nan_pts = c.pwn;
  nan_pts[0].first = Point_3(0, 0, std::numeric_limits<double>::quiet_NaN());
  CHECK_THROWS_AS(ICon::compute_deformation_scale(nan_pts, roles, std::back_inserter(out), pwn_point_np()),
                  ICon::Invalid_input);
  CHECK(out.empty());

  auto run = [&](const auto& range, const auto& np) {
    std::vector<double> t;
    ICon::compute_deformation_scale(range, roles, std::back_inserter(t), np);
    return t;
  };
  CHECK(run(points_only(c.pwn), ICon::parameters::default_values()) == a);
  CHECK(run(as_tuples(c.pwn), ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, Tuple_pwn>())) == a);
  CHECK(run(as_user_points(c.pwn), ICon::parameters::point_map(User_point_map())) == a);
  CHECK(run(as_point_set(c.pwn, true), ICon::parameters::default_values()) == a);
  CHECK(run(as_point_set(c.pwn, false), ICon::parameters::default_values()) == a);
}

}  // namespace test_compute_deformation_scale_cpp
