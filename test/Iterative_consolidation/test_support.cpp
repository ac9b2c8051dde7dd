// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Tests of the test-support code itself (support/shapes.h, scanner.h, metrics.h): every later test
// trusts these generators and metrics, so each is checked against a closed-form expectation.
#include "support/metrics.h"
#include "support/scanner.h"
#include "support/shapes.h"

#include <catch2/catch.hpp>

#ifdef CGAL_LINKED_WITH_TBB
#include <tbb/task_arena.h>
#endif

#include <chrono>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_support_cpp {

using namespace ICon_test;

namespace {

std::vector<Point_3> points_of(const Point_with_normal_vector& pwn) {
  return split(pwn).first;
}

double deg(double rad) {
  return rad * 180.0 / pi;
}

/// Checks a shape's samples: on the surface, the exact normal, outward (`outside(p + eps n)` and
/// not `outside(p - eps n)` for closed shapes; pass an empty function for open ones), and that the
/// analytic closest point is never beaten by a dense sample.
template <class Shape>
void check_shape(const Shape& shape, const std::function<bool(const Point_3&)>& outside, const std::string& name) {
  INFO(name);
  const double diag = bbox_diagonal(shape);
  const Point_with_normal_vector s = sample_shape(shape, 4000, 11);
  REQUIRE(s.size() == 4000);
  double max_d = 0;
  for (const auto& p : s) max_d = std::max(max_d, shape.distance(p.first));
  CHECK(max_d < 1e-12 * diag);
  const auto ne = analytic_max_normal_error(shape, s);
  CHECK(ne.first < 1e-5);  // acos near 1 amplifies rounding: 1e-16 in the dot is ~1e-6 degrees
  CHECK(ne.second);
  double max_len_err = 0;
  for (const auto& p : s) max_len_err = std::max(max_len_err, std::abs(std::sqrt(p.second.squared_length()) - 1.0));
  CHECK(max_len_err < 1e-12);
  if (outside) {
    const double eps = 1e-4 * diag;
    std::size_t wrong = 0;
    for (const auto& p : s) wrong += (outside(p.first + eps * p.second) && !outside(p.first - eps * p.second)) ? 0 : 1;
    CHECK(wrong == 0);
  }
  // Samples within the bbox.
  CGAL::Bbox_3 b = shape.bbox();
  const double tol = 1e-9 * diag;
  std::size_t out_of_box = 0;
  for (const auto& p : s)
    out_of_box += (p.first.x() < b.xmin() - tol || p.first.x() > b.xmax() + tol || p.first.y() < b.ymin() - tol ||
                   p.first.y() > b.ymax() + tol || p.first.z() < b.zmin() - tol || p.first.z() > b.zmax() + tol);
  CHECK(out_of_box == 0);
  // Closest point: on the surface, at the reported distance, and no dense sample is closer.
  const Point_with_normal_vector dense = sample_shape(shape, 20000, 12);
  Random rng(13);
  std::size_t beaten = 0, off = 0;
  for (int k = 0; k < 200; ++k) {
    const Point_3 q(rng.uniform(b.xmin() - 0.2 * diag, b.xmax() + 0.2 * diag),
                    rng.uniform(b.ymin() - 0.2 * diag, b.ymax() + 0.2 * diag),
                    rng.uniform(b.zmin() - 0.2 * diag, b.zmax() + 0.2 * diag));
    const Closest c = shape.closest(q);
    const double d = shape.distance(q);
    off += (shape.distance(c.point) > 1e-9 * diag ||
            std::abs(std::sqrt(CGAL::squared_distance(q, c.point)) - d) > 1e-9 * diag);
    double best = 1e300;
    for (const auto& p : dense) best = std::min(best, CGAL::squared_distance(q, p.first));
    beaten += std::sqrt(best) < d - 1e-9 * diag ? 1 : 0;
  }
  CHECK(off == 0);
  CHECK(beaten == 0);
}

template <class Pred>
double fraction_where(const Point_with_normal_vector& s, const Pred& pred) {
  std::size_t n = 0;
  for (const auto& p : s) n += pred(p) ? 1 : 0;
  return double(n) / double(s.size());
}

}  // namespace

TEST_CASE("support: Random is reproducible across platforms and well distributed", "[support]") {
  Random a(1), b(1), c(2);
  // Pinned values: our distributions do not depend on the standard library's.
  CHECK(a.uniform() == 0x1.122deafddb434p-3);
  CHECK(a.normal() == -0x1.085cfc241a5ap-1);
  CHECK(a.next() == 387828560950575246ull);
  (void)b.uniform();
  (void)b.normal();
  (void)b.next();
  bool differ = false;
  for (int i = 0; i < 10; ++i) {
    const double x = b.uniform();
    CHECK(x == a.uniform());
    differ = differ || x != c.uniform();
  }
  CHECK(differ);

  Random r(3);
  const int n = 200000;
  double su = 0, sn = 0, sn2 = 0, umin = 1, umax = 0;
  for (int i = 0; i < n; ++i) {
    const double u = r.uniform();
    umin = std::min(umin, u), umax = std::max(umax, u);
    su += u;
    const double g = r.normal();
    sn += g, sn2 += g * g;
  }
  CHECK(umin >= 0.0);
  CHECK(umax < 1.0);
  CHECK(su / n == Approx(0.5).margin(0.003));
  CHECK(sn / n == Approx(0.0).margin(0.01));
  CHECK(sn2 / n == Approx(1.0).margin(0.015));
  std::size_t counts[7] = {0};
  for (int i = 0; i < 70000; ++i) ++counts[r.index(7)];
  for (std::size_t k : counts) CHECK(double(k) == Approx(10000).margin(400));
}

TEST_CASE("support: analytic samples lie on their surfaces with exact outward normals", "[support]") {
  check_shape(Plane_patch(Point_3(0.1, 0.2, 0.3), Vector_3(1, 1, 0), Vector_3(-1, 1, 0), 0.7, 0.4), {}, "plane");
  const Sphere sphere(Point_3(1, -2, 0.5), 0.8);
  check_shape(
      sphere, [&](const Point_3& p) { return sphere.signed_distance(p) > 0; }, "sphere");
  const Cylinder tube(Point_3(0, 0, 0), Vector_3(1, 2, 3), 0.3, 1.2, false);
  check_shape(tube, {}, "open cylinder");
  const Cylinder can(Point_3(0.5, 0, 0), Vector_3(0, 1, 1), 0.4, 1.0, true);
  check_shape(
      can,
      [&](const Point_3& p) {
        const double t = (p - can.base) * can.axis;
        const Vector_3 radial = (p - can.base) - t * can.axis;
        return t < 0 || t > can.height || radial.squared_length() > can.radius * can.radius;
      },
      "capped cylinder");
  const Torus torus(Point_3(0, 0, 1), Vector_3(0, 1, 0), 1.0, 0.3);
  check_shape(
      torus,
      [&](const Point_3& p) {
        const Vector_3 d = p - torus.center;
        const double h = d * torus.axis;
        const double rho = std::sqrt(std::max(0.0, d.squared_length() - h * h));
        return (rho - 1.0) * (rho - 1.0) + h * h > 0.09;
      },
      "torus");
  const Parallel_sheets sheets(Plane_patch::with_normal(Point_3(0, 0, 0), Vector_3(0, 0, 1), 0.5), 0.02);
  check_shape(
      sheets, [&](const Point_3& p) { return std::abs(sheets.mid.signed_plane_distance(p)) > 0.01; }, "sheets");
  const Box plate = thin_plate(Point_3(0, 0, 0), 1.0, 0.6, 0.03);
  check_shape(
      plate,
      [&](const Point_3& p) { return std::abs(p.x()) > 0.5 || std::abs(p.y()) > 0.3 || std::abs(p.z()) > 0.015; },
      "thin plate");

  SECTION("area-uniform sampling") {
    // Sphere: the cap z > c + r/2 covers a quarter of the area.
    const Point_with_normal_vector s = sample_shape(sphere, 40000, 21);
    CHECK(fraction_where(s, [&](const Point_with_normal& p) { return p.first.z() > sphere.center.z() + 0.4; }) ==
          Approx(0.25).margin(0.01));
    // Torus: the outer half (cos theta > 0) has area (pi R + 2 r) / (2 pi R).
    const Point_with_normal_vector t = sample_shape(torus, 40000, 22);
    CHECK(fraction_where(t, [&](const Point_with_normal& p) {
            const Vector_3 d = p.first - torus.center;
            const Vector_3 radial = d - (d * torus.axis) * torus.axis;
            return p.second * radial > 0;
          }) == Approx((pi * 1.0 + 0.6) / (2 * pi)).margin(0.01));
    // Capped cylinder: caps get 2 pi r^2 / area.
    const Point_with_normal_vector c = sample_shape(can, 40000, 23);
    CHECK(fraction_where(c, [&](const Point_with_normal& p) { return std::abs(p.second * can.axis) > 0.5; }) ==
          Approx(2 * can.cap_area() / can.area()).margin(0.01));
    // Thin plate: the rim holds its area share; parallel sheets split half and half.
    const Point_with_normal_vector b = sample_shape(plate, 40000, 24);
    CHECK(fraction_where(b, [](const Point_with_normal& p) { return std::abs(p.second.z()) < 0.5; }) ==
          Approx(2 * 0.03 * 1.6 / plate.area()).margin(0.005));
    const Point_with_normal_vector sh = sample_shape(sheets, 10001, 25);
    CHECK(fraction_where(sh, [](const Point_with_normal& p) { return p.second.z() > 0; }) == Approx(0.5).margin(1e-4));
    // The sheets' normals point away from each other: +z above the mid plane, -z below.
    CHECK(fraction_where(sh, [](const Point_with_normal& p) { return p.second.z() * p.first.z() > 0; }) == 1.0);
  }
}

TEST_CASE("support: noise, normal perturbation and outlier helpers", "[support]") {
  const Sphere sphere(Point_3(0, 0, 0), 1.0);
  const Point_with_normal_vector clean = sample_shape(sphere, 20000, 31);

  SECTION("Gaussian noise has the requested sigma, absolute and relative") {
    Point_with_normal_vector a = clean;
    add_gaussian_noise(a, 0.01, 5);
    double s2 = 0;
    for (const auto& p : a) s2 += sphere.signed_distance(p.first) * sphere.signed_distance(p.first);
    CHECK(std::sqrt(s2 / double(a.size())) == Approx(0.01).epsilon(0.03));
    Point_with_normal_vector b = clean;
    const double sigma = add_gaussian_noise_relative(b, 0.005, 5);
    CHECK(sigma == Approx(0.005 * cloud_diagonal(clean)));
    Point_with_normal_vector c = clean;
    add_gaussian_noise(c, sigma, 5);
    CHECK(b == c);  // same seed, same sigma: identical
    Point_with_normal_vector d = clean;
    add_gaussian_noise(d, sigma, 6);
    CHECK(!(d == c));
    CHECK(b[0].second == clean[0].second);  // normals untouched
  }

  SECTION("normal noise and flips") {
    Point_with_normal_vector a = clean;
    add_normal_noise(a, 3.0, 7);
    double mean = 0;
    for (std::size_t i = 0; i < a.size(); ++i) mean += deg(std::acos(std::min(1.0, a[i].second * clean[i].second)));
    mean /= double(a.size());
    CHECK(mean == Approx(3.0 * std::sqrt(pi / 2)).epsilon(0.05));  // Rayleigh mean
    Point_with_normal_vector f = clean;
    const std::vector<std::size_t> flipped = flip_normals(f, 0.1, 8);
    CHECK(double(flipped.size()) / double(f.size()) == Approx(0.1).margin(0.01));
    for (std::size_t i : flipped) CHECK(f[i].second == -clean[i].second);
  }

  SECTION("uniform and clustered outliers are appended, far from the cloud") {
    Point_with_normal_vector a = clean;
    const std::size_t first = add_uniform_outliers(a, 500, 9);
    REQUIRE(first == clean.size());
    REQUIRE(a.size() == clean.size() + 500);
    const std::size_t second = add_clustered_outliers(a, 4, 30, 10);
    REQUIRE(second == clean.size() + 500);
    REQUIRE(a.size() == clean.size() + 620);
    const double diag = cloud_diagonal(clean);
    // Uniform outliers fill the clean cloud's enlarged bbox; the clusters use the bbox of the cloud
    // they were added to (with the uniform outliers), enlarged, plus their radius.
    Point_with_normal_vector with_uniform(a.begin(), a.begin() + std::ptrdiff_t(second));
    const CGAL::Bbox_3 big_u = detail::enlarged(cloud_bbox(clean), 0.1);
    const CGAL::Bbox_3 big_c = detail::enlarged(cloud_bbox(with_uniform), 0.1 + 0.01);
    double min_d = 1e300;
    std::size_t outside_box = 0;
    const detail::Point_grid grid(points_of(clean), 0.02 * diag);
    std::size_t near = 0;
    for (std::size_t i = first; i < a.size(); ++i) {
      near += grid.any_within(a[i].first, 0.02 * diag) ? 1 : 0;
      min_d = std::min(min_d, sphere.distance(a[i].first));
      const Point_3& p = a[i].first;
      const CGAL::Bbox_3& big = i < second ? big_u : big_c;
      outside_box += (p.x() < big.xmin() || p.x() > big.xmax() || p.y() < big.ymin() || p.y() > big.ymax() ||
                      p.z() < big.zmin() || p.z() > big.zmax());
    }
    CHECK(near == 0);
    CHECK(min_d > 0.015 * diag);
    CHECK(outside_box == 0);
    // Clusters: 4 groups of 30 points within 2 * radius of their mean.
    for (std::size_t c = 0; c < 4; ++c) {
      double x = 0, y = 0, z = 0;
      for (std::size_t k = 0; k < 30; ++k) {
        const Point_3& p = a[second + 30 * c + k].first;
        x += p.x(), y += p.y(), z += p.z();
      }
      const Point_3 m(x / 30, y / 30, z / 30);
      for (std::size_t k = 0; k < 30; ++k)
        CHECK(std::sqrt(CGAL::squared_distance(m, a[second + 30 * c + k].first)) <= 0.02 * diag);
    }
    Point_with_normal_vector b = clean;
    add_uniform_outliers(b, 500, 9);
    add_clustered_outliers(b, 4, 30, 10);
    CHECK(a == b);
  }
}

TEST_CASE("support: mesh builders are closed, outward and close to their analytic shapes", "[support]") {
  const Surface_mesh sphere = make_sphere_mesh(Point_3(0, 0, 0), 1.0, 3);
  const Surface_mesh box = make_box_mesh();
  const Surface_mesh torus = make_torus_mesh(Point_3(0, 0, 0), 1.0, 0.35);
  for (const Surface_mesh* m : {&sphere, &box, &torus}) {
    CHECK(CGAL::is_closed(*m));
    CHECK(CGAL::Polygon_mesh_processing::is_outward_oriented(*m));
  }
  CHECK(sphere.number_of_faces() == 1280);
  CHECK(mesh_area(sphere) == Approx(4 * pi).epsilon(0.01));
  CHECK(mesh_area(box) == Approx(6.0));
  CHECK(mesh_area(torus) == Approx(4 * pi * pi * 0.35).epsilon(0.01));
  const Point_with_normal_vector s = sample_mesh(sphere, 5000, 3);
  const auto ne = analytic_max_normal_error(Sphere(), s);
  CHECK(ne.second);       // face normals outward
  CHECK(ne.first < 8.0);  // faceting of a 1280-face icosphere
}

TEST_CASE("support: a perfect dense sampling of a mesh scores perfectly", "[support]") {
  const Surface_mesh mesh = make_sphere_mesh(Point_3(0, 0, 0), 1.0, 3);
  const Mesh_reference ref(mesh);
  const std::size_t n = 40000;
  const Point_with_normal_vector s = sample_mesh(mesh, n, 41);
  const Cloud_report r = evaluate(s, ref);
  INFO(print(r));
  CHECK(r.n_points == n);
  CHECK(r.diagonal == Approx(bbox_diagonal(ref)));
  CHECK(r.accuracy.max < 1e-9);
  CHECK(r.completeness.n_samples == 10 * n);
  CHECK(r.completeness.at_one_percent > 0.999);
  // Random sampling leaves a sample uncovered at radius tau with probability exp(-n pi tau^2 / A).
  const double tau = 0.005 * r.diagonal;
  CHECK(r.completeness.at_half_percent ==
        Approx(1.0 - std::exp(-double(n) * pi * tau * tau / ref.area())).margin(0.005));
  CHECK(r.has_normals);
  CHECK(r.normals.mean_unoriented_degrees < 1e-4);
  CHECK(r.normals.mean_oriented_degrees < 1e-4);
  CHECK(r.normals.orientation_consistency == 1.0);
  CHECK(r.outlier_fraction == 0.0);
  // Nearest-neighbour distances of a planar Poisson process: CV = sqrt(4/pi - 1) = 0.523.
  CHECK(r.uniformity.cv == Approx(std::sqrt(4 / pi - 1)).margin(0.02));
  CHECK(r.uniformity.mean_spacing == Approx(0.5 * std::sqrt(ref.area() / double(n))).epsilon(0.03));
}

TEST_CASE("support: an analytic reference gives the same answers as the mesh", "[support]") {
  const Sphere sphere;
  const std::size_t n = 40000;
  const Point_with_normal_vector a = sample_shape(sphere, n, 42);
  const Cloud_report ra = evaluate(a, sphere);
  INFO(print(ra));
  const double tau = 0.005 * ra.diagonal;
  CHECK(ra.diagonal == Approx(2 * std::sqrt(3.0)));
  CHECK(ra.accuracy.max < 1e-12);
  CHECK(ra.completeness.at_one_percent > 0.999);
  CHECK(ra.completeness.at_half_percent ==
        Approx(1.0 - std::exp(-double(n) * pi * tau * tau / sphere.area())).margin(0.005));
  CHECK(ra.normals.orientation_consistency == 1.0);
  CHECK(ra.uniformity.cv == Approx(std::sqrt(4 / pi - 1)).margin(0.02));
  // A sparse cloud makes both thresholds discriminative. On the unit sphere the set of points
  // within chord distance tau of a point has area exactly pi tau^2.
  const std::size_t m = 3000;
  const Completeness c = completeness(points_of(sample_shape(sphere, m, 43)), sphere, 200000);
  for (double t : {0.005, 0.01}) {
    const double r = t * ra.diagonal;
    const double expected = 1.0 - std::exp(-double(m) * pi * r * r / sphere.area());
    CHECK((t == 0.005 ? c.at_half_percent : c.at_one_percent) == Approx(expected).margin(0.01));
  }
  CHECK(c.n_samples == 200000);
}

TEST_CASE("support: a regular grid is perfectly uniform", "[support]") {
  std::vector<Point_3> g;
  for (int i = 0; i < 100; ++i)
    for (int j = 0; j < 100; ++j) g.emplace_back(0.01 * i, 0.01 * j, 0.0);
  const Uniformity u = uniformity(g);
  CHECK(u.cv < 1e-9);
  CHECK(u.min_over_mean == Approx(1.0));
  CHECK(u.mean_spacing == Approx(0.01));
  g.push_back(g.front());  // a duplicate
  CHECK(uniformity(g).min_over_mean == 0.0);
  // A clustered cloud is far from uniform.
  std::vector<Point_3> c = g;
  for (int i = 0; i < 2000; ++i) c.emplace_back(0.5 + 1e-4 * (i % 40), 0.5 + 1e-4 * (i / 40), 0.001);
  CHECK(uniformity(c).cv > 0.4);  // two spacings: 10001 at 0.01 and 2000 at 1e-4 give cv 0.44
}

TEST_CASE("support: completeness drops by the area of a hole", "[support]") {
  const Surface_mesh mesh = make_sphere_mesh(Point_3(0, 0, 0), 1.0, 4);
  const Mesh_reference ref(mesh);
  Point_with_normal_vector s = sample_mesh(mesh, 30000, 51);
  const double full = completeness(points_of(s), ref).at_one_percent;
  // Remove the cap z > 0.6: a fifth of the sphere's area (cap area = 2 pi r h).
  s.erase(std::remove_if(s.begin(), s.end(), [](const Point_with_normal& p) { return p.first.z() > 0.6; }), s.end());
  const std::vector<Point_3> holed = points_of(s);
  const Completeness c = completeness(holed, ref);
  const double loss = full - c.at_one_percent;
  // Samples within tau of the rim stay covered: the loss falls short of 0.2 by about
  // perimeter * tau / area = 2 pi 0.8 tau / (4 pi) = 0.4 * 0.0346 = 1.4%.
  INFO("full " << full << " holed " << c.at_one_percent << " loss " << loss);
  CHECK(loss == Approx(0.2 - 0.4 * 0.01 * bbox_diagonal(ref)).margin(0.006));
  CHECK(c.at_half_percent < c.at_one_percent);
  // Recall inside and outside the hole.
  const double inside = completeness_in_region(
      holed, ref, [](const Point_3& p) { return p.z() > 0.65; }, 0.01, 50000);
  const double outside = completeness_in_region(
      holed, ref, [](const Point_3& p) { return p.z() < 0.55; }, 0.01, 50000);
  INFO("inside " << inside << " outside " << outside);
  CHECK(inside == 0.0);
  CHECK(outside > 0.999);
  CHECK(std::isnan(completeness_in_region(
      holed, ref, [](const Point_3& p) { return p.z() > 2; }, 0.01, 1000)));
  // Analytic reference: the same loss.
  const Sphere sphere;
  const double loss_a = completeness(points_of(sample_shape(sphere, 30000, 52)), sphere).at_one_percent -
                        completeness_at(holed, sphere, 0.01);
  CHECK(loss_a == Approx(loss).margin(0.006));
}

TEST_CASE("support: accuracy grows in proportion to the noise", "[support]") {
  const Surface_mesh mesh = make_sphere_mesh(Point_3(0, 0, 0), 1.0, 4);
  const Mesh_reference ref(mesh);
  const Point_with_normal_vector clean = sample_mesh(mesh, 20000, 61);
  const double diag = bbox_diagonal(ref);
  double prev = 0;
  for (double rel : {0.001, 0.002, 0.004}) {
    std::vector<Point_3> p = points_of(clean);
    add_gaussian_noise(p, rel * diag, 62);
    const Accuracy a = accuracy(p, ref);
    INFO("sigma " << rel << ": mean " << a.mean << " p95 " << a.p95 << " max " << a.max);
    // Distance to the surface = |normal component| of the noise: E|N(0, s)| = s sqrt(2/pi).
    CHECK(a.mean == Approx(rel * std::sqrt(2 / pi)).epsilon(0.04));
    CHECK(a.p95 == Approx(rel * 1.96).epsilon(0.05));
    CHECK(a.max < 5 * rel);
    CHECK(a.mean > 1.8 * prev);
    prev = a.mean;
  }
}

TEST_CASE("support: outlier fraction counts injected outliers, normal metrics see flips", "[support]") {
  const Surface_mesh mesh = make_sphere_mesh(Point_3(0, 0, 0), 1.0, 3);
  const Mesh_reference ref(mesh);
  Point_with_normal_vector s = sample_mesh(mesh, 20000, 71);
  std::vector<Point_3> p = points_of(s);
  CHECK(outlier_fraction(p, ref) == 0.0);
  add_uniform_outliers(p, 1000, 72);
  add_clustered_outliers(p, 5, 40, 73);
  CHECK(outlier_fraction(p, ref) == Approx(1200.0 / 21200.0).margin(1e-12));
  // Points just inside / outside the 1% band.
  const double diag = bbox_diagonal(ref);
  std::vector<Point_3> band = {Point_3(0, 0, 1 + 0.009 * diag), Point_3(0, 0, 1 + 0.011 * diag)};
  CHECK(outlier_fraction(band, ref) == 0.5);

  Point_with_normal_vector f = s;
  const std::vector<std::size_t> flipped = flip_normals(f, 0.1, 74);
  const auto pn = split(f);
  const Normal_error e = normal_error(pn.first, pn.second, ref);
  CHECK(e.n == f.size());
  CHECK(e.orientation_consistency == Approx(1.0 - double(flipped.size()) / double(f.size())).margin(1e-12));
  CHECK(e.mean_unoriented_degrees < 1e-4);
  CHECK(e.mean_oriented_degrees == Approx(180.0 * double(flipped.size()) / double(f.size())).margin(1e-3));
  Point_with_normal_vector g = s;
  add_normal_noise(g, 4.0, 75);
  const auto gn = split(g);
  const Normal_error eg = normal_error(gn.first, gn.second, ref);
  CHECK(eg.mean_unoriented_degrees == Approx(4.0 * std::sqrt(pi / 2)).epsilon(0.05));
  CHECK(eg.orientation_consistency == 1.0);
  // Normals of outliers are excluded from the report by default.
  Point_with_normal_vector h(s.begin(), s.begin() + 5000);
  add_uniform_outliers(h, 500, 76);
  Report_options few;
  few.completeness_samples = 20000;
  const Cloud_report rh = evaluate(h, ref, few);
  CHECK(rh.normals.n == 5000);
  CHECK(rh.normals.mean_unoriented_degrees < 1e-4);
  CHECK(rh.outlier_fraction == Approx(500.0 / 5500.0));
  few.normals_on_inliers_only = false;
  const Cloud_report rall = evaluate(h, ref, few);
  CHECK(rall.normals.n == 5500);
  CHECK(rall.normals.mean_unoriented_degrees > 2.0);
}

namespace {

/// Scan with the given number of Fibonacci viewpoints and otherwise default options.
Scan scan_views(const Surface_mesh& m, std::size_t views, std::size_t res = 96) {
  Scanner_options o;
  o.n_viewpoints = views;
  o.grid_resolution = res;
  return scan(m, o);
}

/// Number of noise-free inliers whose line of sight to their viewpoint is blocked (should be 0).
std::size_t occluded_hits(const Scan& s, const Mesh_reference& ref) {
  std::size_t blocked = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.is_outlier[i]) continue;
    const Point_3& eye = s.viewpoints[s.viewpoint[i]];
    const Point_3 q = eye + (1.0 - 1e-6) * (s.points[i] - eye);  // stop short of the hit itself
    blocked += ref.tree().do_intersect(Kernel::Segment_3(eye, q)) ? 1 : 0;
  }
  return blocked;
}

}  // namespace

TEST_CASE("support: the scanner is deterministic and thread-independent", "[support]") {
  const Surface_mesh mesh = make_torus_mesh();
  Scanner_options o;
  o.n_viewpoints = 4;
  o.grid_resolution = 80;
  o.jitter = true;
  o.depth_noise = 0.002;
  o.outlier_fraction = 0.02;
  o.n_clusters = 3;
  o.seed = 5;
  const Scan a = scan(mesh, o), b = scan(mesh, o);
  REQUIRE(a.size() > 1000);
  CHECK(a.points == b.points);
  CHECK(a.normals == b.normals);
  CHECK(a.is_outlier == b.is_outlier);
  CHECK(a.viewpoint == b.viewpoint);
#ifdef CGAL_LINKED_WITH_TBB
  Scan c;
  tbb::task_arena one(1);
  one.execute([&] { c = scan(mesh, o); });
  CHECK(c.points == a.points);
  CHECK(c.viewpoint == a.viewpoint);
#endif
  o.seed = 6;
  const Scan d = scan(mesh, o);
  CHECK(!(d.points == a.points));
  // Bookkeeping.
  CHECK(a.n_rays == a.n_missed + a.n_grazing + a.n_inliers);
  CHECK(a.n_rays <= 4 * 80 * 80);
  std::size_t outliers = 0;
  for (bool x : a.is_outlier) outliers += x;
  CHECK(outliers == std::size_t(std::llround(0.02 * double(a.n_inliers))) + 3 * o.cluster_size);
  for (std::size_t i = 0; i < a.size(); ++i) {
    REQUIRE(a.viewpoint[i] < a.viewpoints.size());
    REQUIRE(a.is_outlier[i] == (i >= a.n_inliers));
  }
}

TEST_CASE("support: scanner keeps first hits only, leaving occlusion holes", "[support]") {
  const Surface_mesh torus = make_torus_mesh();
  const Mesh_reference ref(torus);
  double prev = 0;
  std::string log;
  for (std::size_t views : {1, 3, 6, 12}) {
    const Scan s = scan_views(torus, views);
    CHECK(occluded_hits(s, ref) == 0);
    const double c = completeness_at(s.points, ref, 0.005, 100000);
    log += std::to_string(views) + " views: " + std::to_string(s.size()) + " pts, completeness " + std::to_string(c) +
           "; ";
    if (prev < 0.98)
      CHECK(c > prev + 0.02);  // more views fill the occlusion holes...
    else
      CHECK(c >= prev - 0.002);  // ...until the surface is covered
    prev = c;
    if (views == 1) CHECK(c < 0.5);  // one view sees less than the front half
  }
  INFO(log);
  CHECK(prev > 0.98);
  WARN("torus " << log);
}

TEST_CASE("support: scanner occlusion: a box hides the part of another box behind it", "[support]") {
  const Surface_mesh far_box = make_box_mesh(Point_3(1.0, -0.5, -0.5), Point_3(1.2, 0.5, 0.5));
  Surface_mesh two = make_box_mesh(Point_3(-0.25, -0.25, -0.25), Point_3(0.25, 0.25, 0.25));
  two.join(far_box);
  Scanner_options o;
  o.viewpoints = {Point_3(-4, 0, 0)};
  o.grid_resolution = 200;
  // Points of the far box's front face x = 1 in the shadow of the near box (whose silhouette from
  // the viewpoint is its front face x = -0.25) and elsewhere.
  auto count = [](const Scan& s) {
    std::size_t shadowed = 0, seen = 0;
    for (const Point_3& p : s.points) {
      if (std::abs(p.x() - 1.0) > 1e-9) continue;
      ++seen;
      const double k = 3.75 / 5.0;  // the ray from (-4,0,0) to p crosses x = -0.25 at k * (y, z)
      if (std::abs(p.y() * k) < 0.25 && std::abs(p.z() * k) < 0.25) ++shadowed;
    }
    return std::make_pair(shadowed, seen);
  };
  const Scan s = scan(two, o);
  const auto with = count(s);
  const auto without = count(scan(far_box, o));
  INFO("far face: " << with.second << " points, " << with.first << " in the shadow; alone: " << without.second
                    << " points, " << without.first << " in that region");
  CHECK(with.second > 100);
  CHECK(with.first == 0);
  CHECK(without.first > 100);  // the region is scanned when nothing is in front
  CHECK(occluded_hits(s, Mesh_reference(two)) == 0);
}

TEST_CASE("support: scanner drops grazing hits and adds depth noise within bounds", "[support]") {
  const Surface_mesh mesh = make_sphere_mesh(Point_3(0, 0, 0), 1.0, 4);
  const Mesh_reference ref(mesh);
  std::size_t prev_grazing = 0;
  for (double limit : {85.0, 80.0, 60.0}) {
    Scanner_options o;
    o.n_viewpoints = 1;
    o.grid_resolution = 128;
    o.max_incidence_degrees = limit;
    const Scan s = scan(mesh, o);
    double worst = 0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      const Vector_3 ray = detail::normalized(s.points[i] - s.viewpoints[s.viewpoint[i]]);
      worst = std::max(worst, deg(std::acos(std::min(1.0, std::abs(ray * s.normals[i])))));
      REQUIRE(ray * s.normals[i] < 0);  // front-facing: outward normals face the scanner
    }
    INFO("limit " << limit << ": kept " << s.n_inliers << " grazing " << s.n_grazing << " worst " << worst);
    CHECK(worst <= limit + 1e-9);
    CHECK(worst > limit - 3.0);  // the limit, not something stricter, is applied
    CHECK(s.n_grazing > prev_grazing);
    prev_grazing = s.n_grazing;
  }

  Scanner_options o;
  o.n_viewpoints = 6;
  o.grid_resolution = 100;
  o.depth_noise = 0.002;
  o.outlier_fraction = 0.01;
  o.n_clusters = 2;
  o.cluster_size = 40;
  const Scan s = scan(mesh, o);
  const double sigma = 0.002 * s.diagonal;
  std::vector<double> d;
  double sum = 0, worst = 0;
  std::size_t beyond4 = 0, n_out = 0;
  double closest_outlier = 1e300;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double di = ref.distance(s.points[i]);
    if (s.is_outlier[i]) {
      ++n_out;
      closest_outlier = std::min(closest_outlier, di);
      continue;
    }
    sum += di;
    worst = std::max(worst, di);
    beyond4 += di > 4 * sigma ? 1 : 0;
  }
  const double mean = sum / double(s.n_inliers);
  INFO("mean " << mean / sigma << " sigma, max " << worst / sigma << " sigma, beyond 4 sigma " << beyond4);
  // Noise along the ray: distance = |noise| cos(incidence) <= |noise|, E|noise| = 0.80 sigma.
  CHECK(mean < 0.8 * sigma);
  CHECK(mean > 0.4 * sigma);
  CHECK(double(beyond4) / double(s.n_inliers) < 1e-3);
  CHECK(worst < 5.5 * sigma);
  CHECK(closest_outlier >= 0.02 * s.diagonal);
  CHECK(n_out == std::size_t(std::llround(0.01 * double(s.n_inliers))) + 80);
  CHECK(outlier_fraction(s.points, ref) == Approx(double(n_out) / double(s.size())).margin(1e-12));
  const Cloud_report r = evaluate(s.points, s.normals, ref);
  INFO(print(r));
  CHECK(r.normals.orientation_consistency == 1.0);
  CHECK(r.normals.mean_unoriented_degrees < 1.0);
  CHECK(r.completeness.at_one_percent > 0.97);
}

TEST_CASE("support: scanning CGAL's cow (development data)", "[support]") {
  const std::optional<Surface_mesh> cow = load_development_mesh("cow");
  if (!cow) {
    FAIL("cow.off not found under ICON_DATA_DIR"
         << " (CGAL's data set: libcgal-demo, installed by scripts/install-dependencies.sh)");
    return;
  }
  CHECK(CGAL::Polygon_mesh_processing::is_outward_oriented(*cow));
  CHECK(!load_development_mesh("no_such_mesh_here"));
  const Mesh_reference ref(*cow);
  std::string log;
  double prev = 0;
  for (std::size_t views : {1, 3, 6, 12}) {
    const Scan s = scan_views(*cow, views, 128);
    const double c = completeness_at(s.points, ref, 0.01, 200000);
    log += std::to_string(views) + " views: " + std::to_string(s.size()) + " pts, completeness " + std::to_string(c) +
           "; ";
    CHECK(c > prev);
    prev = c;
  }
  WARN("cow " << log);
  CHECK(prev > 0.9);

  Scanner_options o;
  o.n_viewpoints = 6;
  o.grid_resolution = 210;
  o.depth_noise = 0.001;
  const auto t0 = std::chrono::steady_clock::now();
  const Scan s = scan(*cow, o);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Cloud_report r = evaluate(s.points, s.normals, ref);
  WARN("cow 6 views: " << s.size() << " points in " << seconds << " s; " << print(r));
  CHECK(s.size() > 40000);
  CHECK(seconds < 5.0);
  CHECK(r.accuracy.mean < 0.001);
  CHECK(r.outlier_fraction < 0.001);
  CHECK(r.normals.orientation_consistency > 0.99);
}

}  // namespace test_support_cpp
