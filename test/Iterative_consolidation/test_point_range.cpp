// Tests of include/Iterative_consolidation/internal/point_range.h: one adapter serves the five kinds
// of range users have (vector of points, of pairs, of tuples, a user struct with its own property
// maps, CGAL::Point_set_3), resolving maps and kernel as CGAL does.
#include <Iterative_consolidation/internal/point_range.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Point_set_3.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/property_map.h>

#include <catch2/catch.hpp>

#include <array>
#include <cstdint>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_point_range_cpp {

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Vector = K::Vector_3;
using ICon::internal::Point_range_access;
using ICon::internal::Vec3;
using ICon::internal::Vec3_array;

// A user's own point type: float coordinates, a normal and a colour, with property maps of its own.
struct Scan_point {
  float xyz[3];
  float nxyz[3];
  std::array<std::uint8_t, 3> rgb;
};
struct Scan_point_map {
  using key_type = Scan_point;
  using value_type = Point;
  using reference = Point;
  using category = boost::read_write_property_map_tag;
  friend Point get(const Scan_point_map&, const Scan_point& p) { return Point(p.xyz[0], p.xyz[1], p.xyz[2]); }
  friend void put(const Scan_point_map&, Scan_point& p, const Point& q) {
    p.xyz[0] = float(q.x());
    p.xyz[1] = float(q.y());
    p.xyz[2] = float(q.z());
  }
};
struct Scan_normal_map {
  using key_type = Scan_point;
  using value_type = Vector;
  using reference = Vector;
  using category = boost::read_write_property_map_tag;
  friend Vector get(const Scan_normal_map&, const Scan_point& p) { return Vector(p.nxyz[0], p.nxyz[1], p.nxyz[2]); }
  friend void put(const Scan_normal_map&, Scan_point& p, const Vector& n) {
    p.nxyz[0] = float(n.x());
    p.nxyz[1] = float(n.y());
    p.nxyz[2] = float(n.z());
  }
};

const Vec3_array reference_points = {{1, 2, 3}, {-4, 0.5, 6}, {7, -8, 9.25}, {0, 0, 0}};
const Vec3_array new_normals = {{0, 0, 1}, {1, 0, 0}, {0, -1, 0}, {0, 0, -1}};

// The round trip every operator does: read points, write normals, read them back.
template <typename Range, typename NP>
void check_round_trip(Range& range, const NP& np) {
  Point_range_access<Range, NP> access(range, np);
  REQUIRE(access.size() == reference_points.size());
  Vec3_array pts;
  access.read_points(pts);
  REQUIRE(pts.size() == reference_points.size());
  for (std::size_t i = 0; i < pts.size(); ++i) CHECK(pts[i] == reference_points[i]);
  if constexpr (Point_range_access<Range, NP>::may_have_normals()) {
    REQUIRE(access.has_normals());
    access.write_normals(new_normals);
    Vec3_array ns;
    access.read_normals(ns);
    for (std::size_t i = 0; i < ns.size(); ++i) CHECK(ns[i] == new_normals[i]);
  }
  using GT = typename Point_range_access<Range, NP>::Geom_traits;
  STATIC_REQUIRE(std::is_same<typename GT::FT, double>::value);
}

}  // namespace

TEST_CASE("point_range: std::vector<Point_3>, identity map, kernel deduced", "[point_range]") {
  std::vector<Point> v;
  for (const Vec3& p : reference_points) v.emplace_back(p.x(), p.y(), p.z());
  const auto np = ICon::parameters::default_values();
  check_round_trip(v, np);
  using A = Point_range_access<std::vector<Point>, std::decay_t<decltype(np)>>;
  STATIC_REQUIRE(std::is_same<A::Geom_traits, K>::value);
  STATIC_REQUIRE(std::is_same<A::Point_map, CGAL::Identity_property_map<Point>>::value);
}

TEST_CASE("point_range: std::vector<std::pair<Point_3, Vector_3>>", "[point_range]") {
  using Pwn = std::pair<Point, Vector>;
  std::vector<Pwn> v;
  for (const Vec3& p : reference_points) v.emplace_back(Point(p.x(), p.y(), p.z()), Vector(9, 9, 9));
  const auto np = ICon::parameters::point_map(CGAL::First_of_pair_property_map<Pwn>())
                      .normal_map(CGAL::Second_of_pair_property_map<Pwn>());
  check_round_trip(v, np);
  CHECK(v[2].second == Vector(0, -1, 0));
}

TEST_CASE("point_range: std::vector<std::tuple<Point_3, Vector_3, int>>", "[point_range]") {
  using Tup = std::tuple<Point, Vector, int>;
  std::vector<Tup> v;
  int id = 0;
  for (const Vec3& p : reference_points) v.emplace_back(Point(p.x(), p.y(), p.z()), Vector(0, 0, 0), id++);
  const auto np = ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, Tup>())
                      .normal_map(CGAL::Nth_of_tuple_property_map<1, Tup>());
  check_round_trip(v, np);
  CHECK(std::get<2>(v[3]) == 3);  // the payload is untouched
  CHECK(std::get<1>(v[1]) == Vector(1, 0, 0));
}

TEST_CASE("point_range: a user struct with float coordinates and a colour", "[point_range]") {
  std::vector<Scan_point> v;
  for (const Vec3& p : reference_points)
    v.push_back(Scan_point{{float(p.x()), float(p.y()), float(p.z())}, {0, 0, 0}, {10, 20, 30}});
  const auto np = ICon::parameters::point_map(Scan_point_map()).normal_map(Scan_normal_map());
  check_round_trip(v, np);
  CHECK(v[0].rgb == std::array<std::uint8_t, 3>{10, 20, 30});
  CHECK(v[0].nxyz[2] == 1.0f);
}

TEST_CASE("point_range: CGAL::Point_set_3 with its own maps", "[point_range]") {
  CGAL::Point_set_3<Point> ps;
  ps.add_normal_map();
  for (const Vec3& p : reference_points) ps.insert(Point(p.x(), p.y(), p.z()));
  check_round_trip(ps, ps.parameters());
  check_round_trip(ps, ICon::parameters::extend(ps.parameters()).repulsion_weight(0.3));
  CHECK(ps.normal(*(ps.begin() + 1)) == Vector(1, 0, 0));

  // Read-only access to a const Point_set_3 (the reference range of WLOP and of
  // orient_normals_from_reference): CGAL's helper is specialised for the non-const type only.
  const CGAL::Point_set_3<Point>& cps = ps;
  using A = Point_range_access<const CGAL::Point_set_3<Point>, ICon::parameters::Default_named_parameters>;
  STATIC_REQUIRE(A::may_have_normals());
  CHECK(A(cps, ICon::parameters::default_values()).has_normals());
  STATIC_REQUIRE(std::is_same<A::Point_3, Point>::value);
  A access(cps, ICon::parameters::default_values());
  Vec3_array pts, normals;
  access.read_points(pts);
  access.read_normals(normals);
  REQUIRE(pts.size() == ps.size());
  std::size_t i = 0;
  for (auto it = ps.begin(); it != ps.end(); ++it, ++i) {
    CHECK(pts[i] == Vec3(ps.point(*it).x(), ps.point(*it).y(), ps.point(*it).z()));
    CHECK(normals[i] == Vec3(ps.normal(*it).x(), ps.normal(*it).y(), ps.normal(*it).z()));
  }
}

TEST_CASE("point_range: a caller's geom_traits is the kernel used", "[point_range]") {
  using SC = CGAL::Simple_cartesian<double>;
  std::vector<SC::Point_3> v = {SC::Point_3(1, 2, 3)};
  const auto np = ICon::parameters::geom_traits(SC());
  using A = Point_range_access<std::vector<SC::Point_3>, std::decay_t<decltype(np)>>;
  STATIC_REQUIRE(std::is_same<A::Geom_traits, SC>::value);
  A access(v, np);
  Vec3_array pts;
  access.read_points(pts);
  CHECK(pts[0] == Vec3(1, 2, 3));
}

TEST_CASE("point_range: the local frame removes large offsets exactly", "[point_range]") {
  // A georeferenced scan: offsets of 1e6 with millimetre detail.
  Vec3_array pts = {{1e6 + 0.001, 2e6 - 0.002, 5e5}, {1e6 + 1.25, 2e6 + 3.5, 5e5 + 0.75}, {1e6, 2e6, 5e5 - 2}};
  const Vec3_array original = pts;
  const auto frame = ICon::internal::make_local_frame(pts);
  ICon::internal::to_local(frame, pts);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    CHECK(pts[i].norm() < 10.0);                   // local coordinates are small
    CHECK(frame.to_world(pts[i]) == original[i]);  // and the round trip is exact
    CHECK(pts[i] + frame.origin == original[i]);
  }
  // differences are preserved exactly
  CHECK((pts[1] - pts[0]) == (original[1] - original[0]));
}

}  // namespace test_point_range_cpp
