// Tests of include/Iterative_consolidation/deform_points.h (thesis section 4.1, ALGORITHMS.md
// section 8.2): exactness of the rigid handle and the static region, the formula on D against an
// independent rotation, normals, the tools and options, determinism, invariance, bad input, and
// the five range types.
#include <Iterative_consolidation/compute_deformation_scale.h>
#include <Iterative_consolidation/deform_points.h>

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
namespace test_deform_points_cpp {

using namespace ICon_test;
using ICon::Deformation;
using ICon::Deformation_role;

namespace {

// Every length of the cylinder fixture is O(1): rounding of one deformation is a few ulps of it.
constexpr double position_tol = 1e-13;

std::vector<double> scale_of(const Point_with_normal_vector& pwn, const std::vector<Deformation_role>& roles) {
  std::vector<double> t;
  ICon::compute_deformation_scale(pwn, CGAL::make_property_map(roles), std::back_inserter(t),
                                  ICon::parameters::point_map(CGAL::First_of_pair_property_map<Point_with_normal>()));
  return t;
}

Deformation bend_and_stretch() {
  Deformation d = Deformation::rotation_about(Point_3(0, 0, 1.5), Point_3(1, 0, 1.5), 0.7);
  d.translation = {0.3, 0.1, 0.5};
  return d;
}

double axis_distance(const Point_3& p, const Point_3& c, const Vector_3& a_unit) {
  const Vector_3 d = p - c;
  const Vector_3 r = d - (d * a_unit) * a_unit;
  return std::sqrt(r.squared_length());
}

}  // namespace

TEST_CASE("deform_points: S bit for bit, H rigid by exactly (v, alpha), D by the formula", "[deformation]") {
  const Region_cloud cloud = cylinder_cloud(6000);
  const Deformation d = bend_and_stretch();
  const std::vector<double> t = scale_of(cloud.pwn, cloud.roles);
  Point_with_normal_vector out = cloud.pwn;
  ICon::deform_points(out, CGAL::make_property_map(cloud.roles), d, pwn_np());

  std::size_t s = 0, h = 0, dd = 0;
  double h_err = 0, d_err = 0, n_err = 0, unit_err = 0, moved_h = 0;
  const Vector_3 a(1, 0, 0);
  for (std::size_t i = 0; i < out.size(); ++i) {
    const Point_3& p = cloud.pwn[i].first;
    if (cloud.roles[i] == Deformation_role::STATIC_REGION) {
      ++s;
      CHECK(same_bits(out[i].first, p));
      CHECK(same_bits(out[i].second, cloud.pwn[i].second));
      continue;
    }
    const double b = cloud.roles[i] == Deformation_role::HANDLE_REGION ? 1.0 : t[i];
    const double e = std::sqrt(CGAL::squared_distance(out[i].first, expected_position(d, b, p)));
    const Vector_3 n_exp = quaternion_rotate(a, d.angle * b, cloud.pwn[i].second);
    n_err = std::max(n_err, std::sqrt((out[i].second - n_exp).squared_length()));
    unit_err = std::max(unit_err, std::abs(std::sqrt(out[i].second.squared_length()) - 1.0));
    if (cloud.roles[i] == Deformation_role::HANDLE_REGION) {
      ++h;
      h_err = std::max(h_err, e);
      moved_h = std::max(moved_h, std::sqrt(CGAL::squared_distance(out[i].first, p)));
    } else {
      ++dd;
      d_err = std::max(d_err, e);
    }
  }
  INFO("S " << s << " H " << h << " D " << dd << " max errors: H " << h_err << " D " << d_err << " normals " << n_err
            << " |n|-1 " << unit_err);
  REQUIRE(s > 1000);
  REQUIRE(h > 1000);
  REQUIRE(dd > 1000);
  CHECK(moved_h > 0.5);  // a no-op would fail the formula checks
  CHECK(h_err <= position_tol);
  CHECK(d_err <= position_tol);
  CHECK(n_err <= 1e-14);
  CHECK(unit_err <= 1e-15);

  // H is rigid: its pairwise distances are preserved.
  std::vector<std::size_t> hs;
  for (std::size_t i = 0; i < out.size(); ++i)
    if (cloud.roles[i] == Deformation_role::HANDLE_REGION) hs.push_back(i);
  double rigid_err = 0;
  for (std::size_t j = 1; j < hs.size(); j += 7) {
    const double before = std::sqrt(CGAL::squared_distance(cloud.pwn[hs[j]].first, cloud.pwn[hs[0]].first));
    const double after = std::sqrt(CGAL::squared_distance(out[hs[j]].first, out[hs[0]].first));
    rigid_err = std::max(rigid_err, std::abs(after - before));
  }
  CHECK(rigid_err <= position_tol);
}

TEST_CASE("deform_points: a pure rotation preserves the distances to the axis and the axial coordinate",
          "[deformation]") {
  const Region_cloud cloud = cylinder_cloud(4000);
  // Twisting: rotation about the bar's own axis; bending: about a transverse axis.
  for (const auto& axis : {std::make_pair(Point_3(0, 0, 0), Point_3(0, 0, 1)),
                           std::make_pair(Point_3(0.2, -0.1, 1.5), Point_3(1.2, 0.3, 1.9))}) {
    const Deformation d = Deformation::rotation_about(axis.first, axis.second, 1.3);
    Point_with_normal_vector out = cloud.pwn;
    ICon::deform_points(out, CGAL::make_property_map(cloud.roles), d, pwn_np());
    const Vector_3 a = detail::normalized(axis.second - axis.first);
    double err = 0, axial = 0, moved = 0;
    for (std::size_t i = 0; i < out.size(); ++i) {
      const Point_3& p = cloud.pwn[i].first;
      err = std::max(err, std::abs(axis_distance(out[i].first, axis.first, a) - axis_distance(p, axis.first, a)));
      axial = std::max(axial, std::abs((out[i].first - axis.first) * a - (p - axis.first) * a));
      moved = std::max(moved, std::sqrt(CGAL::squared_distance(out[i].first, p)));
    }
    INFO("axis distance error " << err << ", axial error " << axial << ", largest move " << moved);
    CHECK(moved > 0.3);
    CHECK(err <= position_tol);
    CHECK(axial <= position_tol);
  }
}

TEST_CASE("deform_points: shape functions scale the motion of D by beta(t)", "[deformation]") {
  const Region_cloud cloud = cylinder_cloud(3000);
  const std::vector<double> t = scale_of(cloud.pwn, cloud.roles);
  const Deformation d = Deformation::translation_by(Vector_3(0, 0, 2));
  auto check = [&](auto beta_option, auto beta) {
    Point_with_normal_vector out = cloud.pwn;
    ICon::deform_points(out, CGAL::make_property_map(cloud.roles), d, pwn_np().shape_function(beta_option));
    double err = 0;
    for (std::size_t i = 0; i < out.size(); ++i) {
      const double b = cloud.roles[i] == Deformation_role::DEFORM_REGION
                           ? beta(t[i])
                           : (cloud.roles[i] == Deformation_role::HANDLE_REGION ? 1.0 : 0.0);
      err = std::max(err, std::abs(out[i].first.z() - cloud.pwn[i].first.z() - 2.0 * b));
      CHECK(out[i].first.x() == cloud.pwn[i].first.x());
    }
    CHECK(err <= position_tol);
  };
  check(ICon::Shape_function::LINEAR, [](double x) { return x; });
  check(ICon::Shape_function::SQUARE, [](double x) { return x * x; });
  check(ICon::Shape_function::SQUARE_ROOT, [](double x) { return std::sqrt(x); });
  check(ICon::Shape_function::SMOOTHSTEP, [](double x) { return x * x * (3 - 2 * x); });
  auto sine = [](double x) { return std::sin(0.5 * pi * x); };
  check(sine, sine);
}

TEST_CASE("deform_points: the screen-plane constraint removes the motion along the view direction", "[deformation]") {
  const Region_cloud cloud = cylinder_cloud(2000);
  const Deformation d = Deformation::translation_by(Vector_3(0.4, 0.3, 1.0));
  Point_with_normal_vector out = cloud.pwn;
  const Vector_3 view(0, 1, 1);  // not unit on purpose
  ICon::deform_points(out, CGAL::make_property_map(cloud.roles), d, pwn_np().view_direction(view));
  const Vector_3 u = view / std::sqrt(2.0);
  const Vector_3 v_expected = Vector_3(0.4, 0.3, 1.0) - (Vector_3(0.4, 0.3, 1.0) * u) * u;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (cloud.roles[i] != Deformation_role::HANDLE_REGION) continue;
    const Vector_3 m = out[i].first - cloud.pwn[i].first;
    CHECK(std::abs(m * u) <= position_tol);
    CHECK(std::sqrt((m - v_expected).squared_length()) <= position_tol);
  }
}

TEST_CASE("deform_points: deformation_scale given equals the computed field", "[deformation]") {
  const Region_cloud cloud = cylinder_cloud(3000);
  const std::vector<double> t = scale_of(cloud.pwn, cloud.roles);
  Point_with_normal_vector a = cloud.pwn, b = cloud.pwn;
  ICon::deform_points(a, CGAL::make_property_map(cloud.roles), bend_and_stretch(), pwn_np());
  ICon::deform_points(b, CGAL::make_property_map(cloud.roles), bend_and_stretch(),
                      pwn_np().deformation_scale(std::cref(t)));
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(same_bits(a[i].first, b[i].first));
    CHECK(same_bits(a[i].second, b[i].second));
  }
}

TEST_CASE("deform_points: re-estimated normals are PCA normals signed like the rotated ones", "[deformation]") {
  const Region_cloud cloud = cylinder_cloud(8000);
  const Deformation d = Deformation::rotation_about(Point_3(0, 0, 1.5), Point_3(1, 0, 1.5), 0.6);
  Point_with_normal_vector rotated = cloud.pwn, reestimated = cloud.pwn;
  ICon::deform_points(rotated, CGAL::make_property_map(cloud.roles), d, pwn_np());
  ICon::deform_points(reestimated, CGAL::make_property_map(cloud.roles), d,
                      pwn_np().normal_update(ICon::Deformation_normals::REESTIMATE));
  double max_angle = 0, unit = 0;
  for (std::size_t i = 0; i < rotated.size(); ++i) {
    CHECK(same_bits(rotated[i].first, reestimated[i].first));
    if (cloud.roles[i] != Deformation_role::DEFORM_REGION) {
      CHECK(same_bits(rotated[i].second, reestimated[i].second));
      continue;
    }
    const double c = std::clamp(rotated[i].second * reestimated[i].second, -1.0, 1.0);
    max_angle = std::max(max_angle, std::acos(c));
    unit = std::max(unit, std::abs(std::sqrt(reestimated[i].second.squared_length()) - 1.0));
  }
  INFO("largest angle between rotated and re-estimated normals in D: " << max_angle * 180 / pi << " deg");
  CHECK(max_angle < pi / 2);           // same sign everywhere
  CHECK(max_angle * 180 / pi < 30.0);  // measured 19.8 deg: the largest at the bend, where PCA sees the curvature
  CHECK(unit <= 1e-14);
}

TEST_CASE("deform_points: bit-identical for every concurrency tag", "[deformation]") {
  const Region_cloud cloud = cylinder_cloud(20000);
  Point_with_normal_vector a = cloud.pwn, b = cloud.pwn;
  ICon::deform_points<CGAL::Sequential_tag>(a, CGAL::make_property_map(cloud.roles), bend_and_stretch(),
                                            pwn_np().normal_update(ICon::Deformation_normals::REESTIMATE));
  ICon::deform_points<CGAL::Parallel_tag>(b, CGAL::make_property_map(cloud.roles), bend_and_stretch(),
                                          pwn_np().normal_update(ICon::Deformation_normals::REESTIMATE));
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(same_bits(a[i].first, b[i].first));
    CHECK(same_bits(a[i].second, b[i].second));
  }
}

TEST_CASE("deform_points: invariant under scaling by 1000 and translation by 1e6", "[deformation]") {
  const Region_cloud cloud = cylinder_cloud(3000);
  const double s = 1000.0;
  const Vector_3 off(1e6, -2e6, 1e6);
  Point_with_normal_vector big = cloud.pwn, ref = cloud.pwn;
  for (auto& x : big) x.first = Point_3(0, 0, 0) + s * (x.first - CGAL::ORIGIN) + off;
  Deformation d = bend_and_stretch();
  ICon::deform_points(ref, CGAL::make_property_map(cloud.roles), d, pwn_np());
  Deformation db = d;
  for (int k = 0; k < 3; ++k) {
    db.translation[k] = s * d.translation[k];
    db.axis_point[k] = s * d.axis_point[k] + off[k];
  }
  ICon::deform_points(big, CGAL::make_property_map(cloud.roles), db, pwn_np());
  double err = 0, nerr = 0;
  for (std::size_t i = 0; i < big.size(); ++i) {
    const Point_3 back = Point_3(0, 0, 0) + ((big[i].first - off) - CGAL::ORIGIN) / s;
    err = std::max(err, std::sqrt(CGAL::squared_distance(back, ref[i].first)));
    nerr = std::max(nerr, std::sqrt((big[i].second - ref[i].second).squared_length()));
  }
  INFO("max difference after undoing the transform: " << err << " (unit-size shape), normals " << nerr);
  CHECK(err <= 1e-9);  // coordinates of 1e6 carry 1e-10 of rounding, / 1000 plus the offset's
  CHECK(nerr <= 1e-12);
}

TEST_CASE("deform_points: bad input throws Invalid_input and changes nothing", "[deformation]") {
  const Region_cloud cloud = cylinder_cloud(500);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto expect_throw = [&](const std::vector<Deformation_role>& roles, const Deformation& d, auto np,
                          Point_with_normal_vector pts) {
    const Point_with_normal_vector before = pts;
    CHECK_THROWS_AS(ICon::deform_points(pts, CGAL::make_property_map(roles), d, np), ICon::Invalid_input);
    for (std::size_t i = 0; i < pts.size(); ++i) {
      CHECK(same_bits(pts[i].first, before[i].first));
      CHECK(same_bits(pts[i].second, before[i].second));
    }
  };
  const Deformation good = bend_and_stretch();
  std::vector<Deformation_role> no_h = cloud.roles, no_s = cloud.roles, bad_value = cloud.roles;
  for (auto& r : no_h)
    if (r == Deformation_role::HANDLE_REGION) r = Deformation_role::DEFORM_REGION;
  for (auto& r : no_s)
    if (r == Deformation_role::STATIC_REGION) r = Deformation_role::DEFORM_REGION;
  bad_value[17] = static_cast<Deformation_role>(5);
  expect_throw(no_h, good, pwn_np(), cloud.pwn);
  expect_throw(no_s, good, pwn_np(), cloud.pwn);
  expect_throw(bad_value, good, pwn_np(), cloud.pwn);
  Deformation zero_axis = good;
  zero_axis.axis_direction = {0, 0, 0};
  expect_throw(cloud.roles, zero_axis, pwn_np(), cloud.pwn);
  for (int k = 0; k < 4; ++k) {
    Deformation bad = good;
    if (k == 0) bad.translation[1] = nan;
    if (k == 1) bad.axis_point[2] = std::numeric_limits<double>::infinity();
    if (k == 2) bad.axis_direction[0] = nan;
    if (k == 3) bad.angle = nan;
    expect_throw(cloud.roles, bad, pwn_np(), cloud.pwn);
  }
  Point_with_normal_vector nan_point = cloud.pwn, zero_normal = cloud.pwn;
  nan_point[3].first = Point_3(nan, 0, 0);
  zero_normal[9].second = Vector_3(0, 0, 0);
  expect_throw(cloud.roles, good, pwn_np(), nan_point);
  expect_throw(cloud.roles, good, pwn_np(), zero_normal);
  expect_throw(cloud.roles, good, pwn_np().view_direction(Vector_3(0, 0, 0)), cloud.pwn);
  expect_throw(cloud.roles, good, pwn_np().shape_function([](double x) { return 0.5 * x; }), cloud.pwn);
  expect_throw(cloud.roles, good, pwn_np().shape_function([](double x) { return x + 0.1; }), cloud.pwn);
  expect_throw(cloud.roles, good, pwn_np().shape_function([](double x) { return (x > 0 && x < 1) ? std::log(-x) : x; }),
               cloud.pwn);
  const std::vector<double> short_t(10, 0.5);
  expect_throw(cloud.roles, good, pwn_np().deformation_scale(short_t), cloud.pwn);
  std::vector<double> out_of_range = scale_of(cloud.pwn, cloud.roles);
  for (std::size_t i = 0; i < out_of_range.size(); ++i)
    if (cloud.roles[i] == Deformation_role::DEFORM_REGION) {
      out_of_range[i] = 1.5;
      break;
    }
  expect_throw(cloud.roles, good, pwn_np().deformation_scale(out_of_range), cloud.pwn);
  expect_throw(cloud.roles, good, pwn_np().normal_update(ICon::Deformation_normals::REESTIMATE).number_of_neighbors(-1),
               cloud.pwn);
  expect_throw(cloud.roles, good, pwn_np().normal_update(ICon::Deformation_normals::REESTIMATE).number_of_neighbors(1),
               cloud.pwn);
  std::vector<Point_3> empty;
  // One role, never read: CGAL::make_property_map(v) takes &v[0], undefined on an empty vector
  // (UBSan reports it).
  const std::vector<Deformation_role> one_role{Deformation_role::STATIC_REGION};
  CHECK_THROWS_AS(ICon::deform_points(empty, CGAL::make_property_map(one_role), good), ICon::Invalid_input);
}

TEST_CASE("deform_points: the five range types give the same result", "[deformation]") {
  const Region_cloud cloud = cylinder_cloud(1500);
  const Deformation d = bend_and_stretch();
  const auto roles = CGAL::make_property_map(cloud.roles);
  Point_with_normal_vector ref = cloud.pwn;
  ICon::deform_points(ref, roles, d, pwn_np());

  std::vector<Point_3> pts = points_only(cloud.pwn);
  ICon::deform_points(pts, roles, d);
  for (std::size_t i = 0; i < pts.size(); ++i) CHECK(same_bits(pts[i], ref[i].first));

  std::vector<Tuple_pwn> tup = as_tuples(cloud.pwn);
  ICon::deform_points(tup, roles, d,
                      ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, Tuple_pwn>())
                          .normal_map(CGAL::Nth_of_tuple_property_map<1, Tuple_pwn>()));
  for (std::size_t i = 0; i < tup.size(); ++i) {
    CHECK(same_bits(std::get<0>(tup[i]), ref[i].first));
    CHECK(same_bits(std::get<1>(tup[i]), ref[i].second));
  }

  std::vector<User_point> user = as_user_points(cloud.pwn);
  ICon::deform_points(user, roles, d, ICon::parameters::point_map(User_point_map()).normal_map(User_normal_map()));
  for (std::size_t i = 0; i < user.size(); ++i) {
    CHECK(same_bits(get(User_point_map(), user[i]), ref[i].first));
    CHECK(same_bits(get(User_normal_map(), user[i]), ref[i].second));
  }

  for (bool with_normals : {true, false}) {
    Point_set ps = as_point_set(cloud.pwn, with_normals);
    ICon::deform_points(ps, roles, d, ICon::parameters::extend(ps.parameters()));
    std::size_t i = 0;
    for (auto it = ps.begin(); it != ps.end(); ++it, ++i) {
      CHECK(same_bits(ps.point(*it), ref[i].first));
      if (with_normals) CHECK(same_bits(ps.normal(*it), ref[i].second));
    }
  }
}

TEST_CASE("deform_points: tiny and huge (non-unit) normals come out unit", "[deformation]") {
  Region_cloud cloud = cylinder_cloud(500);
  for (std::size_t i = 0; i < cloud.pwn.size(); ++i)
    cloud.pwn[i].second = (i % 2 ? 1e-150 : 1e150) * cloud.pwn[i].second;
  Point_with_normal_vector out = cloud.pwn;
  ICon::deform_points(out, CGAL::make_property_map(cloud.roles), bend_and_stretch(), pwn_np());
  double unit = 0;
  for (std::size_t i = 0; i < out.size(); ++i)
    if (cloud.roles[i] != Deformation_role::STATIC_REGION)
      unit = std::max(unit, std::abs(std::sqrt(out[i].second.squared_length()) - 1.0));
  CHECK(unit <= 1e-15);
}

}  // namespace test_deform_points_cpp
