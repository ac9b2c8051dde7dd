// Tests of include/Iterative_consolidation/internal/validation.h: each kind of bad input raises
// ICon::Invalid_input with a message naming the problem.
#include <Iterative_consolidation/internal/validation.h>

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_validation_cpp {

using Catch::Matchers::Contains;
using ICon::Invalid_input;
using ICon::internal::check_points;
using ICon::internal::Input_requirements;
using ICon::internal::Vec3;
using ICon::internal::Vec3_array;

namespace {
Vec3_array grid(int n, double z = 0.0) {
  Vec3_array pts;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) pts.emplace_back(i, j, z + 0.01 * ((i * 7 + j * 3) % 5));
  return pts;
}
}  // namespace

TEST_CASE("validation: a good point set passes every check", "[validation]") {
  Input_requirements req;
  req.min_points = 10;
  req.min_distinct_points = 10;
  req.require_not_collinear = true;
  CHECK_NOTHROW(check_points("op", grid(5), req));
  // a planar set is a valid surface sample
  Vec3_array plane;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) plane.emplace_back(i, j, 0.0);
  CHECK_NOTHROW(check_points("op", plane, req));
}

TEST_CASE("validation: empty range", "[validation]") {
  CHECK_THROWS_WITH(check_points("wlop", Vec3_array{}, Input_requirements{}), "ICon::wlop: the point range is empty");
}

TEST_CASE("validation: too few points", "[validation]") {
  Input_requirements req;
  req.min_points = 30;
  CHECK_THROWS_AS(check_points("pca", grid(5), req), Invalid_input);
  CHECK_THROWS_WITH(check_points("pca", grid(5), req), Contains("needs at least 30 points, got 25"));
}

TEST_CASE("validation: NaN and infinite coordinates are named with their index", "[validation]") {
  for (double bad : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                     -std::numeric_limits<double>::infinity()}) {
    Vec3_array pts = grid(4);
    pts[7].y() = bad;
    CHECK_THROWS_WITH(check_points("op", pts, Input_requirements{}), Contains("point 7 has a non-finite coordinate"));
  }
}

TEST_CASE("validation: coincident points (zero extent)", "[validation]") {
  Vec3_array pts(50, Vec3(1e6, -3.0, 2.5));
  CHECK_THROWS_WITH(check_points("op", pts, Input_requirements{}), Contains("all 50 points coincide"));
}

TEST_CASE("validation: too few distinct points (duplicates)", "[validation]") {
  Vec3_array pts;
  for (int copy = 0; copy < 20; ++copy)
    for (int i = 0; i < 3; ++i) pts.emplace_back(i, i * i, 1.0);
  Input_requirements req;
  req.min_distinct_points = 4;
  CHECK_THROWS_WITH(check_points("op", pts, req), Contains("needs at least 4 distinct points, got 3"));
  req.min_distinct_points = 3;
  CHECK_NOTHROW(check_points("op", pts, req));
}

TEST_CASE("validation: collinear points, at any scale and offset", "[validation]") {
  Input_requirements req;
  req.require_not_collinear = true;
  for (double scale : {1e-6, 1.0, 1e6}) {
    Vec3_array line;
    for (int i = 0; i < 100; ++i) line.emplace_back(1e5 + scale * i, 2e5 + 2 * scale * i, -scale * i);
    CHECK_THROWS_WITH(check_points("pca", line, req), Contains("collinear"));
    // a set that leaves the line, even by 1e-4 of its length, is accepted
    line[50] += Vec3(0, 0, 1e-2 * scale);
    CHECK_NOTHROW(check_points("pca", line, req));
  }
  CHECK(ICon::internal::planarity_spread(grid(6)) > 0.5);
  // exactly collinear up to the rounding of the coordinates, whose spread the eigen solver reports
  // at ~1e-8, not 0
  Vec3_array rounded;
  for (int i = 0; i < 1000; ++i) rounded.emplace_back(0.1 * i, 0.2 * i, -0.3 * i);
  CHECK_THROWS_WITH(check_points("pca", rounded, req), Contains("collinear"));
}

TEST_CASE("validation: parameter checks", "[validation]") {
  CHECK_NOTHROW(ICon::internal::require(true, "wlop", "unused"));
  CHECK_THROWS_WITH(ICon::internal::require(0.6 < 0.5, "wlop", "repulsion_weight must be in [0, 0.5), got 0.6"),
                    "ICon::wlop: repulsion_weight must be in [0, 0.5), got 0.6");
}

TEST_CASE("validation: non-finite normals", "[validation]") {
  Vec3_array normals(5, Vec3(0, 0, 1));
  normals[3] = Vec3(std::nan(""), 0, 1);
  CHECK_THROWS_WITH(ICon::internal::check_finite("op", normals, "normal"), Contains("normal 3 has a non-finite"));
}

}  // namespace test_validation_cpp
