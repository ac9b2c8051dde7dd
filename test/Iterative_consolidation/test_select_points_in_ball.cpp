// Tests of include/Iterative_consolidation/select_points_in_ball.h (thesis section 4.2, second
// tool): against brute force, inclusive radius, offsets, bad input, range types.
#include <Iterative_consolidation/select_points_in_ball.h>

#include "support/deformation_fixtures.h"

#include <CGAL/property_map.h>

#include <catch2/catch.hpp>

#include <iterator>
#include <limits>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_select_points_in_ball_cpp {

using namespace ICon_test;

TEST_CASE("select_points_in_ball: equals brute force, inclusive, at any offset", "[deformation]") {
  const Region_cloud c = cylinder_cloud(20000);
  for (const Vector_3& off : {Vector_3(0, 0, 0), Vector_3(1e6, -3e6, 2e5)}) {
    std::vector<Point_3> pts = points_only(c.pwn);
    for (auto& p : pts) p = p + off;
    for (std::size_t q : {0u, 77u, 12345u}) {
      const Point_3 centre = pts[q];
      for (double r : {0.0, 0.05, 0.3, 10.0}) {
        std::vector<std::size_t> got, ref;
        ICon::select_points_in_ball(pts, centre, r, std::back_inserter(got));
        for (std::size_t i = 0; i < pts.size(); ++i) {
          const double dx = pts[i].x() - centre.x(), dy = pts[i].y() - centre.y(), dz = pts[i].z() - centre.z();
          if (dx * dx + dy * dy + dz * dz <= r * r) ref.push_back(i);
        }
        CHECK(got == ref);
        CHECK(!got.empty());  // the centre itself, radius 0 included
      }
    }
  }
  // Inclusive at exactly the radius.
  const std::vector<Point_3> line = {Point_3(0, 0, 0), Point_3(1, 0, 0), Point_3(2, 0, 0)};
  std::vector<std::size_t> got;
  ICon::select_points_in_ball(line, Point_3(0, 0, 0), 1.0, std::back_inserter(got));
  CHECK(got == std::vector<std::size_t>{0, 1});
}

TEST_CASE("select_points_in_ball: bad input, range types", "[deformation]") {
  const Region_cloud c = cylinder_cloud(2000);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::size_t> out;
  CHECK_THROWS_AS(ICon::select_points_in_ball(points_only(c.pwn), Point_3(nan, 0, 0), 1.0, std::back_inserter(out)),
                  ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::select_points_in_ball(points_only(c.pwn), Point_3(0, 0, 0), -1.0, std::back_inserter(out)),
                  ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::select_points_in_ball(points_only(c.pwn), Point_3(0, 0, 0), nan, std::back_inserter(out)),
                  ICon::Invalid_input);
  CHECK(out.empty());
  const Point_3 centre = c.pwn[10].first;
  std::vector<std::size_t> ref;
  ICon::select_points_in_ball(points_only(c.pwn), centre, 0.4, std::back_inserter(ref));
  auto run = [&](const auto& range, const auto& np) {
    std::vector<std::size_t> o;
    ICon::select_points_in_ball(range, centre, 0.4, std::back_inserter(o), np);
    return o;
  };
  CHECK(run(c.pwn, ICon::parameters::point_map(CGAL::First_of_pair_property_map<Point_with_normal>())) == ref);
  CHECK(run(as_tuples(c.pwn), ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, Tuple_pwn>())) == ref);
  CHECK(run(as_user_points(c.pwn), ICon::parameters::point_map(User_point_map())) == ref);
  CHECK(run(as_point_set(c.pwn, true), ICon::parameters::default_values()) == ref);
  CHECK(run(as_point_set(c.pwn, false), ICon::parameters::default_values()) == ref);
  std::vector<std::size_t> seq;
  ICon::select_points_in_ball<CGAL::Sequential_tag>(points_only(c.pwn), centre, 0.4, std::back_inserter(seq));
  CHECK(seq == ref);
}

TEST_CASE("select_points_in_ball: an empty range selects nothing, bad arguments still throw", "[deformation]") {
  const std::vector<Point_3> empty;
  std::vector<std::size_t> out;
  ICon::select_points_in_ball(empty, Point_3(0, 0, 0), 1.0, std::back_inserter(out));
  CHECK(out.empty());
  CHECK_THROWS_AS(ICon::select_points_in_ball(empty, Point_3(0, 0, 0), -1.0, std::back_inserter(out)),
                  ICon::Invalid_input);
}

}  // namespace test_select_points_in_ball_cpp
