// Tests of include/Iterative_consolidation/select_points_in_polygon.h (thesis Algorithm 4 with
// erratum E14, ALGORITHMS.md section 8.3): the documented half-open rule on edges and vertices,
// concave and self-touching polygons against brute-force references (the thesis' formula, and
// CGAL::bounded_side_2), perspective projection, front-facing filter, bad input, range types.
#include <Iterative_consolidation/select_points_in_polygon.h>

#include "support/deformation_fixtures.h"

#include <CGAL/Polygon_2_algorithms.h>
#include <CGAL/property_map.h>

#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <iterator>
#include <limits>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_select_points_in_polygon_cpp {

using namespace ICon_test;
using Point_2 = Kernel::Point_2;

namespace {

// Orthographic view onto the plane z = 0: screen (x, y) = world (x, y).
const std::array<double, 16> identity = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};

std::vector<std::size_t> select(const std::vector<Point_3>& pts, const std::vector<Point_2>& poly,
                                const std::array<double, 16>& m = identity) {
  std::vector<std::size_t> out;
  ICon::select_points_in_polygon(pts, m, poly, std::back_inserter(out));
  return out;
}

bool selected(const Point_2& q, const std::vector<Point_2>& poly) {
  return select({Point_3(q.x(), q.y(), 0)}, poly).size() == 1;
}

// The thesis' Algorithm 4 literally (floating-point intersection), flag reset per point.
bool thesis_inside(double x, double y, const std::vector<Point_2>& poly) {
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const double x1 = poly[j].x(), y1 = poly[j].y(), x2 = poly[i].x(), y2 = poly[i].y();
    if (((y1 <= y) && (y < y2)) || ((y2 <= y) && (y < y1)))
      if (x < (x2 - x1) * (y - y1) / (y2 - y1) + x1) in = !in;
  }
  return in;
}

std::vector<Point_3> random_points(std::size_t n, double lo, double hi, std::uint64_t seed) {
  Random rng(seed);
  std::vector<Point_3> p;
  for (std::size_t i = 0; i < n; ++i) p.emplace_back(rng.uniform(lo, hi), rng.uniform(lo, hi), rng.uniform(-1, 1));
  return p;
}

const std::vector<Point_2> square = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
// Concave: an L (vertices on a dyadic grid so boundary points are exact).
const std::vector<Point_2> ell = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
// Concave star with slanted edges.
const std::vector<Point_2> star = {{0, -1}, {0.25, -0.25}, {1, 0},  {0.25, 0.25},
                                   {0, 1},  {-0.25, 0.25}, {-1, 0}, {-0.25, -0.25}};
// Self-touching: two squares sharing the vertex (1, 1), one ring visiting it twice.
const std::vector<Point_2> touching = {{0, 0}, {1, 0}, {1, 1}, {2, 1}, {2, 2}, {1, 2}, {1, 1}, {0, 1}};
// Self-intersecting bow tie.
const std::vector<Point_2> bowtie = {{0, 0}, {2, 2}, {2, 0}, {0, 2}};

}  // namespace

TEST_CASE("select_points_in_polygon: points on edges and vertices follow the half-open rule", "[deformation]") {
  // Left and lower edges in, right and upper edges out; lower-left vertex in, the others out.
  CHECK(selected({0, 0.5}, square));
  CHECK(selected({0.5, 0}, square));
  CHECK_FALSE(selected({1, 0.5}, square));
  CHECK_FALSE(selected({0.5, 1}, square));
  CHECK(selected({0, 0}, square));
  CHECK_FALSE(selected({1, 0}, square));
  CHECK_FALSE(selected({1, 1}, square));
  CHECK_FALSE(selected({0, 1}, square));
  CHECK(selected({0.5, 0.5}, square));
  // The rule: selected iff (x + e, y + e^2) is strictly inside; check it on the L's boundary and
  // vertices, the perturbed point tested as an interior point (e = 2^-20, exact).
  const double e = std::ldexp(1.0, -20);
  std::size_t boundary_points = 0;
  for (double x = 0; x <= 2; x += 0.25)
    for (double y = 0; y <= 2; y += 0.25) {
      const bool on_boundary =
          CGAL::bounded_side_2(ell.begin(), ell.end(), Point_2(x, y), Kernel()) == CGAL::ON_BOUNDARY;
      if (!on_boundary) continue;
      ++boundary_points;
      const bool expected =
          CGAL::bounded_side_2(ell.begin(), ell.end(), Point_2(x + e, y + e * e), Kernel()) == CGAL::ON_BOUNDED_SIDE;
      INFO("boundary point (" << x << ", " << y << ")");
      CHECK(selected({x, y}, ell) == expected);
    }
  CHECK(boundary_points == 32);
  // On the slanted edges of the star (exact midpoints of its edges).
  for (std::size_t i = 0, j = star.size() - 1; i < star.size(); j = i++) {
    const Point_2 m((star[i].x() + star[j].x()) / 2, (star[i].y() + star[j].y()) / 2);
    const bool expected = CGAL::bounded_side_2(star.begin(), star.end(), Point_2(m.x() + e, m.y() + e * e), Kernel()) ==
                          CGAL::ON_BOUNDED_SIDE;
    CHECK(selected(m, star) == expected);
  }
  // Two polygons sharing an edge: each point on it is selected by exactly one of them.
  const std::vector<Point_2> left = {{0, 0}, {1, 0}, {1, 1}, {0, 1}}, right = {{1, 0}, {2, 0}, {2, 1}, {1, 1}};
  for (double y = 0.125; y < 1; y += 0.125) CHECK(selected({1, y}, left) != selected({1, y}, right));
}

TEST_CASE("select_points_in_polygon: concave, self-touching and self-intersecting polygons against brute force",
          "[deformation]") {
  const std::vector<Point_3> pts = random_points(20000, -1.2, 2.2, 11);
  for (const auto* poly : {&square, &ell, &star, &touching, &bowtie}) {
    const std::vector<std::size_t> got = select(pts, *poly);
    std::vector<std::size_t> ref_thesis, ref_cgal;
    const bool simple = poly != &touching && poly != &bowtie;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (thesis_inside(pts[i].x(), pts[i].y(), *poly)) ref_thesis.push_back(i);
      if (simple && CGAL::bounded_side_2(poly->begin(), poly->end(), Point_2(pts[i].x(), pts[i].y()), Kernel()) ==
                        CGAL::ON_BOUNDED_SIDE)
        ref_cgal.push_back(i);
    }
    INFO("polygon of " << poly->size() << " vertices: " << got.size() << " selected");
    CHECK(got.size() > 100);
    CHECK(got == ref_thesis);
    if (simple) CHECK(got == ref_cgal);
  }
  // Self-touching: the two squares are in, the shared vertex follows the rule: (1 + e, 1 + e^2)
  // is inside the second square, so it is in.
  CHECK(selected({0.5, 0.5}, touching));
  CHECK(selected({1.5, 1.5}, touching));
  CHECK_FALSE(selected({1.5, 0.5}, touching));
  CHECK(selected({1, 1}, touching));
  // Bow tie: the left and right triangles (meeting at (1, 1)) are in, above and below it out.
  CHECK(selected({0.5, 1}, bowtie));
  CHECK(selected({1.5, 1}, bowtie));
  CHECK_FALSE(selected({1, 0.5}, bowtie));
  CHECK_FALSE(selected({1, 1.5}, bowtie));
}

TEST_CASE("select_points_in_polygon: perspective projection and the front-facing filter", "[deformation]") {
  // A perspective camera at (0, 0, 5) looking down -z (OpenGL frustum, n = 1, f = 10, fov 90 deg),
  // as one row-major matrix projection * view.
  const double n = 1, f = 10;
  const std::array<double, 16> m = {
      1, 0, 0, 0, 0, 1, 0, 0, 0, 0, -(f + n) / (f - n), -2 * f * n / (f - n) - 5 * (-(f + n) / (f - n)), 0, 0, -1, 5};
  const Point_with_normal_vector sphere = sample_shape(Sphere(), 5000, 5);
  std::vector<Point_3> pts = points_only(sphere);
  pts.emplace_back(0, 0, 6);  // behind the eye: never selected
  const std::vector<Point_2> poly = {{-0.1, -0.1}, {0.1, -0.1}, {0.1, 0.1}, {-0.1, 0.1}};
  std::vector<std::size_t> got;
  ICon::select_points_in_polygon(pts, m, poly, std::back_inserter(got));
  std::vector<std::size_t> ref;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double w = 5 - pts[i].z();  // clip.w = -z_eye
    if (!(w > 0)) continue;
    if (thesis_inside(pts[i].x() / w, pts[i].y() / w, poly)) ref.push_back(i);
  }
  CHECK(got == ref);
  CHECK(std::find(got.begin(), got.end(), pts.size() - 1) == got.end());
  // Both caps of the unit sphere project into the square; front-facing keeps only the near cap.
  std::vector<std::size_t> front;
  ICon::select_points_in_polygon(sphere, m, poly, std::back_inserter(front),
                                 ICon::parameters::point_map(CGAL::First_of_pair_property_map<Point_with_normal>())
                                     .normal_map(CGAL::Second_of_pair_property_map<Point_with_normal>())
                                     .view_direction(Vector_3(0, 0, 2)));
  std::size_t near = 0, far = 0;
  for (std::size_t i : ref) (sphere[i < sphere.size() ? i : 0].first.z() > 0 ? near : far)++;
  INFO("in the square: " << near << " near-cap and " << far << " far-cap points; front-facing " << front.size());
  CHECK(far > 10);
  CHECK(front.size() == near);
  for (std::size_t i : front) CHECK(sphere[i].first.z() > 0);
}

TEST_CASE("select_points_in_polygon: bad input throws Invalid_input", "[deformation]") {
  const std::vector<Point_3> pts = random_points(100, 0, 1, 2);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::size_t> out;
  CHECK_THROWS_AS(
      ICon::select_points_in_polygon(pts, identity, std::vector<Point_2>{{0, 0}, {1, 1}}, std::back_inserter(out)),
      ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::select_points_in_polygon(pts, identity, std::vector<Point_2>{{0, 0}, {1, nan}, {0, 1}},
                                                 std::back_inserter(out)),
                  ICon::Invalid_input);
  std::array<double, 16> bad = identity;
  bad[5] = nan;
  CHECK_THROWS_AS(ICon::select_points_in_polygon(pts, bad, square, std::back_inserter(out)), ICon::Invalid_input);
  std::vector<Point_3> nan_pts = pts;
  nan_pts[4] = Point_3(nan, 0, 0);
  CHECK_THROWS_AS(ICon::select_points_in_polygon(nan_pts, identity, square, std::back_inserter(out)),
                  ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::select_points_in_polygon(pts, identity, square, std::back_inserter(out),
                                                 ICon::parameters::view_direction(Vector_3(0, 0, 1))),
                  ICon::Invalid_input);  // no normals
  const Point_set ps = as_point_set(Point_with_normal_vector{{Point_3(0.5, 0.5, 0), Vector_3(0, 0, 1)}}, false);
  CHECK_THROWS_AS(ICon::select_points_in_polygon(ps, identity, square, std::back_inserter(out),
                                                 ICon::parameters::view_direction(Vector_3(0, 0, 1))),
                  ICon::Invalid_input);
  CHECK(out.empty());
}

TEST_CASE("select_points_in_polygon: five range types and polygon types, tags agree", "[deformation]") {
  Point_with_normal_vector pwn;
  for (const Point_3& p : random_points(3000, -0.5, 2.5, 8)) pwn.emplace_back(p, Vector_3(0, 0, 1));
  const std::vector<std::size_t> ref = select(points_only(pwn), ell);
  const std::vector<std::array<double, 2>> ell_arrays = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
  auto run = [&](const auto& range, const auto& np) {
    std::vector<std::size_t> out;
    ICon::select_points_in_polygon(range, identity, ell_arrays, std::back_inserter(out), np);
    return out;
  };
  CHECK(run(pwn, ICon::parameters::point_map(CGAL::First_of_pair_property_map<Point_with_normal>())) == ref);
  CHECK(run(as_tuples(pwn), ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, Tuple_pwn>())) == ref);
  CHECK(run(as_user_points(pwn), ICon::parameters::point_map(User_point_map())) == ref);
  CHECK(run(as_point_set(pwn, true), ICon::parameters::default_values()) == ref);
  CHECK(run(as_point_set(pwn, false), ICon::parameters::default_values()) == ref);
  std::vector<std::size_t> seq;
  ICon::select_points_in_polygon<CGAL::Sequential_tag>(points_only(pwn), identity, ell, std::back_inserter(seq));
  CHECK(seq == ref);
}

TEST_CASE("select_points_in_polygon: read through read_operator_input: zero normals refused, empty range",
          "[deformation]") {
  Point_with_normal_vector pts;
  for (int i = 0; i < 50; ++i)
    pts.emplace_back(Point_3(0.02 * i, 0.5, 0), i % 2 ? Vector_3(0, 0, 2) : Vector_3(0, 0, -0.5));
  const auto np = ICon::parameters::point_map(CGAL::First_of_pair_property_map<Point_with_normal>())
                      .normal_map(CGAL::Second_of_pair_property_map<Point_with_normal>());
  std::vector<std::size_t> out;
  ICon::select_points_in_polygon(pts, identity, square, std::back_inserter(out), np.view_direction(Vector_3(0, 0, 1)));
  std::vector<std::size_t> expected;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (i % 2 && pts[i].first.x() >= 0 && pts[i].first.x() < 1) expected.push_back(i);
  CHECK(out == expected);  // front-facing only, non-unit normals
  auto zero = pts;
  zero[6].second = Vector_3(0, 0, 0);
  out.clear();
  CHECK_THROWS_WITH(ICon::select_points_in_polygon(zero, identity, square, std::back_inserter(out),
                                                   np.view_direction(Vector_3(0, 0, 1))),
                    Catch::Contains("normal 6 is zero"));
  CHECK(out.empty());
  const Point_with_normal_vector empty;
  ICon::select_points_in_polygon(empty, identity, square, std::back_inserter(out), np);
  CHECK(out.empty());
  CHECK_THROWS_AS(ICon::select_points_in_polygon(empty, identity, std::vector<Point_2>{{0, 0}, {1, 1}},
                                                 std::back_inserter(out), np),
                  ICon::Invalid_input);
}

}  // namespace test_select_points_in_polygon_cpp
