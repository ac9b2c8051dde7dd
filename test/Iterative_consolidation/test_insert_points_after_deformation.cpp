// Tests of include/Iterative_consolidation/insert_points_after_deformation.h (thesis Algorithm 5,
// ALGORITHMS.md section 8.4): the strip stretched by 3 gets its gaps back under 2 kmd, inserted
// points are on the chords and never closer than 0.5 kmd, the output equals a brute-force
// reference, normals, determinism, bad input, range types.
#include <Iterative_consolidation/build_insertion_table.h>
#include <Iterative_consolidation/deform_points.h>
#include <Iterative_consolidation/insert_points_after_deformation.h>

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
namespace test_insert_points_after_deformation_cpp {

using namespace ICon_test;
using ICon::Deformation;
using ICon::Deformation_role;

namespace {

// The largest gap of a planar sampling (z = 0) over the rectangle [x0, x1] x [y0, y1]: the
// diameter of the largest empty disk centred there, 2 max_q min_p |q - p|, by brute force on a
// query grid of step `step` (its error is at most step / sqrt(2) on the radius).
double largest_gap(const std::vector<Point_3>& cloud, double x0, double x1, double y0, double y1, double step) {
  double worst = 0;
  for (double x = x0; x <= x1; x += step)
    for (double y = y0; y <= y1; y += step) {
      double best = std::numeric_limits<double>::infinity();
      for (const Point_3& p : cloud) {
        const double dx = p.x() - x, dy = p.y() - y;
        best = std::min(best, dx * dx + dy * dy + p.z() * p.z());
      }
      worst = std::max(worst, std::sqrt(best));
    }
  return 2.0 * worst;
}

struct Stretched_strip {
  Region_cloud before;
  Point_with_normal_vector after;
  ICon::Insertion_table table;
  Point_with_normal_vector inserted;
};

// 60 x 12 grid of spacing 0.1: S = x < 0.5, H = x > 5.5, D (5 units) stretched by 3 by moving H by
// 10 along x with the linear shape function.
Stretched_strip stretch_strip() {
  Stretched_strip s;
  s.before = strip_cloud(60, 12, 0.1, 0.5, 5.5);
  s.table = ICon::build_insertion_table(s.before.pwn, CGAL::make_property_map(s.before.roles), pwn_np());
  s.after = s.before.pwn;
  ICon::deform_points(s.after, CGAL::make_property_map(s.before.roles), Deformation::translation_by(Vector_3(10, 0, 0)),
                      pwn_np());
  ICon::insert_points_after_deformation(s.after, s.table, std::back_inserter(s.inserted), pwn_np());
  return s;
}

}  // namespace

TEST_CASE("insert_points_after_deformation: a strip stretched by 3 gets its gaps under 2 kmd", "[deformation]") {
  const Stretched_strip s = stretch_strip();
  const double kmd = s.table.mean_distance();
  // D spans x in [0.5, 5.5] before and [0.5, 15.5] after; rows of points at y = 0.05 .. 1.15.
  const double step = 0.01;
  const double gap_undeformed = largest_gap(points_only(s.before.pwn), 0.5, 5.5, 0.05, 1.15, step);
  std::vector<Point_3> all = points_only(s.after);
  const double gap_stretched = largest_gap(all, 0.5, 15.5, 0.05, 1.15, step);
  for (const auto& p : s.inserted) all.push_back(p.first);
  const double gap_after = largest_gap(all, 0.5, 15.5, 0.05, 1.15, step);
  std::size_t d_count = 0;
  for (auto r : s.before.roles) d_count += r == Deformation_role::DEFORM_REGION;
  // Closest pair among the inserted points, and closest inserted point to a range point.
  double closest_inserted = std::numeric_limits<double>::infinity(), closest_old = closest_inserted;
  for (std::size_t a = 0; a < s.inserted.size(); ++a) {
    for (std::size_t b = a + 1; b < s.inserted.size(); ++b)
      closest_inserted = std::min(closest_inserted, CGAL::squared_distance(s.inserted[a].first, s.inserted[b].first));
    for (const auto& p : s.after)
      closest_old = std::min(closest_old, CGAL::squared_distance(s.inserted[a].first, p.first));
  }
  closest_inserted = std::sqrt(closest_inserted);
  closest_old = std::sqrt(closest_old);
  INFO("|D| " << d_count << ", kmd " << kmd << ", inserted " << s.inserted.size() << ", largest gap in D: undeformed "
              << gap_undeformed / kmd << " kmd, stretched " << gap_stretched / kmd << " kmd, after insertion "
              << gap_after / kmd << " kmd; closest inserted pair " << closest_inserted / kmd
              << " kmd, closest inserted-to-old " << closest_old / kmd << " kmd");
  CHECK(gap_stretched > 2.0 * kmd);  // the stretch opened gaps a no-op insertion would leave
  CHECK(gap_after <= 2.0 * kmd);
  CHECK(closest_inserted > 0.5 * kmd);
  CHECK(closest_old > 0.5 * kmd);
  CHECK(s.inserted.size() > d_count);  // about two new points per old one (factor 3)

  // Without a deformation nothing is inserted (the jittered grid has no edge above 2 kmd).
  std::vector<Point_with_normal> none;
  ICon::insert_points_after_deformation(s.before.pwn, s.table, std::back_inserter(none), pwn_np());
  CHECK(none.empty());
}

TEST_CASE("insert_points_after_deformation: the output equals a brute-force Algorithm 5", "[deformation]") {
  const Stretched_strip s = stretch_strip();
  const double kmd = s.table.mean_distance();
  // Reference: candidates in edge order, dropped within 0.5 kmd of a range point or an accepted one.
  Point_with_normal_vector ref;
  std::size_t on_chords = 0;
  for (const auto& e : s.table.edges()) {
    const Point_3 &pi = s.after[e.first].first, &pj = s.after[e.second].first;
    const double dis = std::sqrt(CGAL::squared_distance(pi, pj));
    if (!(dis > 2 * kmd)) continue;
    const std::size_t n = std::size_t(std::floor(dis / (2 * kmd)));
    for (std::size_t k = 1; k <= n; ++k) {
      const double t = double(k) / double(n + 1);
      const Point_3 c = pi + t * (pj - pi);
      bool near = false;
      for (const auto& p : s.after) near = near || CGAL::squared_distance(p.first, c) <= 0.25 * kmd * kmd;
      for (const auto& p : ref) near = near || CGAL::squared_distance(p.first, c) <= 0.25 * kmd * kmd;
      if (!near)
        ref.emplace_back(c, detail::normalized((1 - t) * s.after[e.first].second + t * s.after[e.second].second));
    }
  }
  REQUIRE(ref.size() == s.inserted.size());
  double err = 0, nerr = 0;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    err = std::max(err, std::sqrt(CGAL::squared_distance(ref[i].first, s.inserted[i].first)));
    nerr = std::max(nerr, std::sqrt((ref[i].second - s.inserted[i].second).squared_length()));
    ++on_chords;
  }
  INFO(on_chords << " inserted points, largest distance to the reference (on its chord) " << err);
  CHECK(err <= 1e-12);
  CHECK(nerr <= 1e-14);
}

TEST_CASE("insert_points_after_deformation: bent cylinder, interpolated unit normals, determinism", "[deformation]") {
  const Region_cloud c = cylinder_cloud(6000, 3.0, 1.0, 2.0);
  const auto roles = CGAL::make_property_map(c.roles);
  const auto table = ICon::build_insertion_table(c.pwn, roles, pwn_np());
  Point_with_normal_vector bent = c.pwn;
  Deformation d = Deformation::rotation_about(Point_3(0, 0, 1.0), Point_3(1, 0, 1.0), 1.2);
  d.translation = {0, 0, 2.0};
  ICon::deform_points(bent, roles, d, pwn_np());
  std::vector<Point_with_normal> added;
  ICon::insert_points_after_deformation(bent, table, std::back_inserter(added), pwn_np());
  double unit = 0;
  for (const auto& p : added) unit = std::max(unit, std::abs(std::sqrt(p.second.squared_length()) - 1.0));
  INFO(added.size() << " points inserted on the bent and stretched cylinder");
  CHECK(added.size() > 500);
  CHECK(unit <= 1e-15);

  std::vector<Point_with_normal> seq, par;
  ICon::insert_points_after_deformation<CGAL::Sequential_tag>(bent, table, std::back_inserter(seq), pwn_np());
  ICon::insert_points_after_deformation<CGAL::Parallel_tag>(bent, table, std::back_inserter(par), pwn_np());
  REQUIRE(seq.size() == par.size());
  for (std::size_t i = 0; i < seq.size(); ++i) {
    CHECK(same_bits(seq[i].first, par[i].first));
    CHECK(same_bits(seq[i].second, par[i].second));
  }
}

TEST_CASE("insert_points_after_deformation: bad input throws Invalid_input and writes nothing", "[deformation]") {
  const Stretched_strip s = stretch_strip();
  auto expect_throw = [&](const Point_with_normal_vector& pts) {
    std::vector<Point_with_normal> out;
    CHECK_THROWS_AS(ICon::insert_points_after_deformation(pts, s.table, std::back_inserter(out), pwn_np()),
                    ICon::Invalid_input);
    CHECK(out.empty());
  };
  Point_with_normal_vector shorter(s.after.begin(), s.after.end() - 1);
  expect_throw(shorter);
  Point_with_normal_vector nan_pt = s.after, zero_n = s.after, far = s.after;
  nan_pt[7].first = Point_3(0, std::numeric_limits<double>::quiet_NaN(), 0);
  zero_n[7].second = Vector_3(0, 0, 0);
  for (std::size_t i = 0; i < far.size(); ++i)
    if (s.before.roles[i] == Deformation_role::DEFORM_REGION) {
      far[i].first = Point_3(1e9, 0, 0);
      break;
    }
  expect_throw(nan_pt);
  expect_throw(zero_n);
  expect_throw(far);
  // A point set without normal property cannot give normals to the pairs it would output.
  const Point_set ps = as_point_set(s.after, false);
  std::vector<Point_with_normal> out;
  CHECK_THROWS_AS(ICon::insert_points_after_deformation(ps, s.table, std::back_inserter(out)), ICon::Invalid_input);
}

TEST_CASE("insert_points_after_deformation: the five range types give the same points", "[deformation]") {
  const Stretched_strip s = stretch_strip();
  auto same_points = [&](const std::vector<Point_3>& got) {
    REQUIRE(got.size() == s.inserted.size());
    for (std::size_t i = 0; i < got.size(); ++i) CHECK(same_bits(got[i], s.inserted[i].first));
  };
  auto same_pairs = [&](const std::vector<Point_with_normal>& got) {
    REQUIRE(got.size() == s.inserted.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
      CHECK(same_bits(got[i].first, s.inserted[i].first));
      CHECK(same_bits(got[i].second, s.inserted[i].second));
    }
  };
  std::vector<Point_3> p1;
  ICon::insert_points_after_deformation(points_only(s.after), s.table, std::back_inserter(p1));
  same_points(p1);
  std::vector<Point_with_normal> p2, p3, p4;
  const auto tup = as_tuples(s.after);
  ICon::insert_points_after_deformation(tup, s.table, std::back_inserter(p2),
                                        ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, Tuple_pwn>())
                                            .normal_map(CGAL::Nth_of_tuple_property_map<1, Tuple_pwn>()));
  same_pairs(p2);
  const auto user = as_user_points(s.after);
  ICon::insert_points_after_deformation(user, s.table, std::back_inserter(p3),
                                        ICon::parameters::point_map(User_point_map()).normal_map(User_normal_map()));
  same_pairs(p3);
  const Point_set ps = as_point_set(s.after, true);
  ICon::insert_points_after_deformation(ps, s.table, std::back_inserter(p4));
  same_pairs(p4);
  std::vector<Point_3> p5;
  const Point_set ps_plain = as_point_set(s.after, false);
  // A point set without normals: pass its range of points.
  ICon::insert_points_after_deformation(ps_plain.points(), s.table, std::back_inserter(p5));
  same_points(p5);
}

}  // namespace test_insert_points_after_deformation_cpp
