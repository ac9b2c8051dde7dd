// Tests of include/Iterative_consolidation/pick_point.h (thesis section 4.2, second tool): the
// front-most point under the cursor against brute force, front-facing filter, bad input, ranges.
#include <Iterative_consolidation/pick_point.h>
#include <Iterative_consolidation/select_points_in_ball.h>

#include "support/deformation_fixtures.h"

#include <CGAL/property_map.h>

#include <catch2/catch.hpp>

#include <array>
#include <iterator>
#include <limits>
#include <optional>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_pick_point_cpp {

using namespace ICon_test;
using Point_2 = Kernel::Point_2;

namespace {
// Camera at (0, 0, 5) looking down -z, OpenGL perspective n = 1, f = 10 (row-major projection * view).
constexpr double n_plane = 1, f_plane = 10;
const double a33 = -(f_plane + n_plane) / (f_plane - n_plane), a34 = -2 * f_plane * n_plane / (f_plane - n_plane);
const std::array<double, 16> camera = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, a33, a34 - 5 * a33, 0, 0, -1, 5};

std::optional<std::size_t> brute_pick(const std::vector<Point_3>& pts, double cx, double cy, double r) {
  std::optional<std::size_t> best;
  double best_depth = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double w = 5 - pts[i].z();
    if (!(w > 0)) continue;
    const double x = pts[i].x() / w, y = pts[i].y() / w, z = (a33 * pts[i].z() + a34 - 5 * a33) / w;
    if ((x - cx) * (x - cx) + (y - cy) * (y - cy) > r * r) continue;
    if (!best || z < best_depth) {
      best = i;
      best_depth = z;
    }
  }
  return best;
}
}  // namespace

TEST_CASE("pick_point: the front-most point near the cursor equals brute force", "[deformation]") {
  const Point_with_normal_vector sphere = sample_shape(Sphere(), 20000, 9);
  const std::vector<Point_3> pts = points_only(sphere);
  std::size_t found = 0;
  for (const auto& c :
       {std::make_pair(0.0, 0.0), std::make_pair(0.1, -0.05), std::make_pair(-0.17, 0.12), std::make_pair(0.9, 0.9)}) {
    const auto got = ICon::pick_point(pts, camera, Point_2(c.first, c.second), 0.01);
    const auto ref = brute_pick(pts, c.first, c.second, 0.01);
    CHECK(got == ref);
    if (got) {
      ++found;
      CHECK(pts[*got].z() > 0);  // on the near cap of the unit sphere
    }
  }
  CHECK(found == 3);  // (0.9, 0.9) misses the sphere
  // The second tool: pick, then every point within a radius of the picked one.
  const auto picked = ICon::pick_point(pts, camera, std::array<double, 2>{0.0, 0.0}, 0.01);
  REQUIRE(picked);
  std::vector<std::size_t> ball;
  ICon::select_points_in_ball(pts, pts[*picked], 0.2, std::back_inserter(ball));
  CHECK(ball.size() > 50);
}

TEST_CASE("pick_point: front-facing filter, bad input, range types", "[deformation]") {
  const Point_with_normal_vector sphere = sample_shape(Sphere(), 5000, 9);
  const auto np = ICon::parameters::point_map(CGAL::First_of_pair_property_map<Point_with_normal>())
                      .normal_map(CGAL::Second_of_pair_property_map<Point_with_normal>());
  // Seen from behind (view direction -z), the near cap faces away: the front-most front-facing
  // point is then on the far cap.
  const auto back = ICon::pick_point(sphere, camera, Point_2(0, 0), 0.02, np.view_direction(Vector_3(0, 0, -1)));
  REQUIRE(back);
  CHECK(sphere[*back].first.z() < 0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(ICon::pick_point(sphere, camera, Point_2(nan, 0), 0.01, np), ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::pick_point(sphere, camera, Point_2(0, 0), -0.01, np), ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::pick_point(points_only(sphere), camera, Point_2(0, 0), 0.01,
                                   ICon::parameters::view_direction(Vector_3(0, 0, 1))),
                  ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::pick_point(sphere, camera, Point_2(0, 0), 0.01, np.view_direction(Vector_3(0, 0, 0))),
                  ICon::Invalid_input);
  const auto ref = ICon::pick_point(points_only(sphere), camera, Point_2(0.05, 0), 0.02);
  REQUIRE(ref);
  CHECK(ICon::pick_point(sphere, camera, Point_2(0.05, 0), 0.02, np) == ref);
  CHECK(ICon::pick_point(as_tuples(sphere), camera, Point_2(0.05, 0), 0.02,
                         ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, Tuple_pwn>())) == ref);
  CHECK(ICon::pick_point(as_user_points(sphere), camera, Point_2(0.05, 0), 0.02,
                         ICon::parameters::point_map(User_point_map())) == ref);
  CHECK(ICon::pick_point(as_point_set(sphere, true), camera, Point_2(0.05, 0), 0.02) == ref);
  CHECK(ICon::pick_point(as_point_set(sphere, false), camera, Point_2(0.05, 0), 0.02) == ref);
}

TEST_CASE("pick_point: read through read_operator_input: zero normals refused, empty range picks nothing, offsets",
          "[deformation]") {
  Point_with_normal_vector sphere = sample_shape(Sphere(), 2000, 10);
  const auto np = ICon::parameters::point_map(CGAL::First_of_pair_property_map<Point_with_normal>())
                      .normal_map(CGAL::Second_of_pair_property_map<Point_with_normal>());
  // With view_direction the normals are validated as by every operator: a zero or non-finite
  // normal is refused, naming it; without view_direction the normals are not read.
  auto zero = sphere;
  zero[17].second = Vector_3(0, 0, 0);
  CHECK_THROWS_WITH(ICon::pick_point(zero, camera, Point_2(0, 0), 0.02, np.view_direction(Vector_3(0, 0, 1))),
                    Catch::Contains("normal 17 is zero"));
  auto inf = sphere;
  inf[3].second = Vector_3(0, std::numeric_limits<double>::infinity(), 0);
  CHECK_THROWS_AS(ICon::pick_point(inf, camera, Point_2(0, 0), 0.02, np.view_direction(Vector_3(0, 0, 1))),
                  ICon::Invalid_input);
  CHECK(ICon::pick_point(zero, camera, Point_2(0, 0), 0.02, np) ==
        ICon::pick_point(points_only(sphere), camera, Point_2(0, 0), 0.02));
  // Non-unit normals: the same pick as unit ones.
  auto scaled = sphere;
  for (auto& p : scaled) p.second = 1e-3 * p.second;
  CHECK(ICon::pick_point(scaled, camera, Point_2(0.05, 0), 0.02, np.view_direction(Vector_3(0, 0, -1))) ==
        ICon::pick_point(sphere, camera, Point_2(0.05, 0), 0.02, np.view_direction(Vector_3(0, 0, -1))));
  // An empty range picks nothing (and bad arguments still throw).
  const Point_with_normal_vector empty;
  CHECK(!ICon::pick_point(empty, camera, Point_2(0, 0), 0.02, np));
  CHECK(!ICon::pick_point(empty, camera, Point_2(0, 0), 0.02, np.view_direction(Vector_3(0, 0, 1))));
  CHECK_THROWS_AS(ICon::pick_point(empty, camera, Point_2(0, 0), -1.0, np), ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::pick_point(std::vector<Point_3>(), camera, Point_2(0, 0), 0.02,
                                   ICon::parameters::view_direction(Vector_3(0, 0, 1))),
                  ICon::Invalid_input);  // no normals
  // A non-const range gives the const range's pick.
  std::vector<Point_3> pts = points_only(sphere);
  const std::vector<Point_3>& cpts = pts;
  CHECK(ICon::pick_point(pts, camera, Point_2(0.1, 0.1), 0.03) ==
        ICon::pick_point(cpts, camera, Point_2(0.1, 0.1), 0.03));
  CHECK(ICon::pick_point(pts, camera, Point_2(0.1, 0.1), 0.03) == brute_pick(pts, 0.1, 0.1, 0.03));
}

}  // namespace test_pick_point_cpp
