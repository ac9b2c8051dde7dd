// Tests of include/Iterative_consolidation/build_insertion_table.h (thesis Eq. 4.2, ALGORITHMS.md
// section 8.4): kmd and the symmetrised 6-NN edges against brute force, options, determinism,
// bad input, range types.
#include <Iterative_consolidation/build_insertion_table.h>

#include "support/deformation_fixtures.h"
#include "test_helpers.h"

#include <CGAL/property_map.h>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_build_insertion_table_cpp {

using namespace ICon_test;
using ICon::Deformation_role;

namespace {

// Brute force: kmd and the undirected edges from each point of D to its k nearest other points of
// the whole cloud (ties by index).
std::pair<double, std::set<std::pair<std::uint32_t, std::uint32_t>>> brute_table(const Region_cloud& c, std::size_t k) {
  std::vector<std::size_t> d;
  for (std::size_t i = 0; i < c.pwn.size(); ++i)
    if (c.roles[i] == Deformation_role::DEFORM_REGION) d.push_back(i);
  std::set<std::pair<std::uint32_t, std::uint32_t>> edges;
  double sum = 0;
  for (std::size_t a : d) {
    std::vector<std::pair<double, std::size_t>> all;
    for (std::size_t b = 0; b < c.pwn.size(); ++b)
      if (b != a) all.emplace_back(CGAL::squared_distance(c.pwn[a].first, c.pwn[b].first), b);
    std::sort(all.begin(), all.end());
    double s = 0;
    for (std::size_t q = 0; q < k; ++q) {
      s += std::sqrt(all[q].first);
      edges.emplace(std::uint32_t(std::min(a, all[q].second)), std::uint32_t(std::max(a, all[q].second)));
    }
    sum += s / double(k);
  }
  return {sum / double(d.size()), edges};
}

}  // namespace

TEST_CASE("build_insertion_table: kmd and undirected 6-NN edges equal brute force", "[deformation]") {
  const Region_cloud c = cylinder_cloud(2500);
  for (std::size_t k : {6u, 3u}) {
    const ICon::Insertion_table t = ICon::build_insertion_table(c.pwn, CGAL::make_property_map(c.roles),
                                                                pwn_point_np().number_of_neighbors(int(k)));
    const auto ref = brute_table(c, k);
    INFO("k = " << k << ": kmd " << t.mean_distance() << " (brute force " << ref.first << "), edges "
                << t.edges().size() << " (brute force " << ref.second.size() << ")");
    CHECK(t.number_of_points() == c.pwn.size());
    CHECK(t.number_of_neighbors() == k);
    CHECK(std::abs(t.mean_distance() - ref.first) <= 1e-14 * ref.first);
    const std::set<std::pair<std::uint32_t, std::uint32_t>> got(t.edges().begin(), t.edges().end());
    CHECK(got == ref.second);
    CHECK(got.size() == t.edges().size());  // each undirected edge once
    CHECK(std::is_sorted(t.edges().begin(), t.edges().end()));
    for (const auto& e : t.edges()) {
      CHECK(e.first < e.second);
      CHECK((c.roles[e.first] == Deformation_role::DEFORM_REGION ||
             c.roles[e.second] == Deformation_role::DEFORM_REGION));
    }
  }
}

TEST_CASE("build_insertion_table: deterministic across tags, H and S may be empty", "[deformation]") {
  const Region_cloud c = cylinder_cloud(20000);
  const auto a =
      ICon::build_insertion_table<CGAL::Sequential_tag>(c.pwn, CGAL::make_property_map(c.roles), pwn_point_np());
  const auto b =
      ICon::build_insertion_table<CGAL::Parallel_tag>(c.pwn, CGAL::make_property_map(c.roles), pwn_point_np());
  CHECK(a.edges() == b.edges());
  CHECK(std::memcmp(&a.graph().kmd, &b.graph().kmd, sizeof(double)) == 0);
  const std::vector<Deformation_role> all_d(c.pwn.size(), Deformation_role::DEFORM_REGION);
  CHECK_NOTHROW(ICon::build_insertion_table(c.pwn, CGAL::make_property_map(all_d), pwn_point_np()));
}

TEST_CASE("build_insertion_table: bad input throws Invalid_input", "[deformation]") {
  const Region_cloud c = cylinder_cloud(300);
  const auto roles = CGAL::make_property_map(c.roles);
  const std::vector<Deformation_role> no_d(c.pwn.size(), Deformation_role::STATIC_REGION);
  CHECK_THROWS_AS(ICon::build_insertion_table(c.pwn, CGAL::make_property_map(no_d), pwn_point_np()),
                  ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::build_insertion_table(c.pwn, roles, pwn_point_np().number_of_neighbors(0)),
                  ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::build_insertion_table(c.pwn, roles, pwn_point_np().number_of_neighbors(-3)),
                  ICon::Invalid_input);
  Point_with_normal_vector nan_pts = c.pwn;
  nan_pts[2].first = Point_3(std::numeric_limits<double>::quiet_NaN(), 0, 0);
  CHECK_THROWS_AS(ICon::build_insertion_table(nan_pts, roles, pwn_point_np()), ICon::Invalid_input);
  std::vector<Deformation_role> bad = c.roles;
  bad[0] = static_cast<Deformation_role>(9);
  CHECK_THROWS_AS(ICon::build_insertion_table(c.pwn, CGAL::make_property_map(bad), pwn_point_np()),
                  ICon::Invalid_input);
  Point_with_normal_vector same(10, Point_with_normal(Point_3(1, 2, 3), Vector_3(0, 0, 1)));
  const std::vector<Deformation_role> d10(10, Deformation_role::DEFORM_REGION);
  CHECK_THROWS_AS(ICon::build_insertion_table(same, CGAL::make_property_map(d10), pwn_point_np()), ICon::Invalid_input);
  const std::vector<Point_3> empty;
  CHECK_THROWS_AS(ICon::build_insertion_table(empty, CGAL::make_property_map(d10)), ICon::Invalid_input);
}

TEST_CASE("build_insertion_table: the five range types give the same table", "[deformation]") {
  const Region_cloud c = cylinder_cloud(1000);
  const auto roles = CGAL::make_property_map(c.roles);
  const auto ref = ICon::build_insertion_table(c.pwn, roles, pwn_point_np());
  CHECK(ICon::build_insertion_table(points_only(c.pwn), roles).edges() == ref.edges());
  const auto tup = as_tuples(c.pwn);
  CHECK(ICon::build_insertion_table(tup, roles,
                                    ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, Tuple_pwn>()))
            .edges() == ref.edges());
  const auto user = as_user_points(c.pwn);
  CHECK(ICon::build_insertion_table(user, roles, ICon::parameters::point_map(User_point_map())).edges() == ref.edges());
  for (bool with_normals : {true, false}) {
    const Point_set ps = as_point_set(c.pwn, with_normals);
    CHECK(ICon::build_insertion_table(ps, roles).edges() == ref.edges());
  }
}

}  // namespace test_build_insertion_table_cpp
