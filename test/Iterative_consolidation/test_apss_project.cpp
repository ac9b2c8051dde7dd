// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Tests of the APSS fit (ICon::fit_algebraic_sphere, ICon::Algebraic_sphere, internal/apss_engine.h)
// and of ICon::apss_project (issue 10): exactness on analytic spheres and planes (also at +1e6),
// the explicit 4n x 5 weighted least-squares system of Eqs. 3.5-3.8 (errata E3, E4) as an oracle of
// the closed form, degenerate fits, projection of noisy spheres and tori, order independence,
// determinism, scale/offset invariance, bad input, cancel, every range type.
#include <Iterative_consolidation/apss_project.h>
#include <Iterative_consolidation/fit_algebraic_sphere.h>

#include <support/shapes.h>
#include "test_helpers.h"

#include <CGAL/Point_set_3.h>
#include <CGAL/property_map.h>

#include <Eigen/Dense>
#include <boost/property_map/function_property_map.hpp>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>
#include <limits>
#include <numeric>
#include <tuple>
#include <vector>

// Its own namespace: test files are compiled together (unity build, see CMakeLists.txt).
namespace test_apss_project_cpp {

namespace {

using namespace ICon_test;
using ICon::internal::Vec3;
using ICon_test::detail::any_orthogonal;
using ICon_test::detail::normalized;

Vec3 vec(const Point_3& p) {
  return Vec3(p.x(), p.y(), p.z());
}
Vec3 vec(const Vector_3& v) {
  return Vec3(v.x(), v.y(), v.z());
}

bool finite_fit(const ICon::internal::Sphere_fit& f) {
  return std::isfinite(f.uc) && f.ul.allFinite() && std::isfinite(f.uq) && f.basis.allFinite();
}

/// n points on the cap of `sphere` within angle `half_angle` of the direction `d`, exact normals
/// (outward, or inward when `inward`).
Point_with_normal_vector sphere_cap(const Sphere& sphere, const Vector_3& d, double half_angle, std::size_t n,
                                    std::uint64_t seed, bool inward = false) {
  Random rng(seed);
  Point_with_normal_vector out;
  const double cmin = std::cos(half_angle);
  while (out.size() < n) {
    const Vector_3 u = rng.unit_vector();
    if (u * d < cmin) continue;
    out.emplace_back(sphere.center + sphere.radius * u, inward ? -u : u);
  }
  return out;
}

double angle_degrees(const Vector_3& a, const Vector_3& b) {
  const double c = (a * b) / std::sqrt(a.squared_length() * b.squared_length());
  return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / pi;
}

}  // namespace

// ------------------------------------------------------------------------------------------------
// Fit

TEST_CASE("apss fit: exact on analytic spheres of several radii, outward and inward, at +1e6", "[apss]") {
  for (double R : {1e-3, 1.0, 250.0})
    for (double offset : {0.0, 1e6})
      for (bool inward : {false, true}) {
        const Sphere sphere(Point_3(offset + 0.1 * R, offset - 0.2 * R, offset + 0.3 * R), R);
        const Vector_3 d = normalized(Vector_3(1, 2, -0.5));
        const auto pts = sphere_cap(sphere, d, 0.4, 300, 7);
        auto oriented = pts;
        if (inward)
          for (auto& p : oriented) p.second = -p.second;
        const Point_3 q = sphere.center + 1.01 * R * d;  // just off the surface
        const auto fit = ICon::fit_algebraic_sphere(q, oriented, pwn_np().neighbor_radius(0.5 * R));
        INFO("R " << R << " offset " << offset << " inward " << inward);
        REQUIRE(fit.is_sphere());
        CHECK(fit.number_of_neighbors() > 50);
        // Rounding of coordinates of magnitude offset + R, relative to R.
        const double tol = 1e-12 + 64 * std::numeric_limits<double>::epsilon() * (offset + R) / R;
        CHECK(std::sqrt(CGAL::squared_distance(fit.center(), sphere.center)) / R < tol);
        CHECK(std::abs(fit.radius() - R) / R < tol);
        // Pratt-normalised distance of q: (|q - c|^2 - R^2) / (2R) = 0.01005 R outward, sign flips inward.
        const double s_expected = (inward ? -1.0 : 1.0) * ((1.01 * 1.01 - 1.0) * R * R) / (2.0 * R);
        CHECK(std::abs(fit.signed_distance(q) - s_expected) / R < tol);
        // Projection and normal exact.
        const Point_3 pq = fit.project(q);
        CHECK(std::abs(sphere.signed_distance(pq)) / R < tol);
        CHECK(angle_degrees(fit.normal(pq), inward ? -d : d) < 1e-6 + tol * 180.0 / pi);
        CHECK(finite_fit(fit.fit()));
      }
}

TEST_CASE("apss fit: planes give the plane limit without NaN, also at +1e6", "[apss]") {
  for (double offset : {0.0, 1e6}) {
    Random rng(3);
    Point_with_normal_vector pts;
    const Vector_3 n = normalized(Vector_3(0.2, -0.3, 1.0));
    const Vector_3 t1 = any_orthogonal(n), t2 = CGAL::cross_product(n, t1);
    const Point_3 o(offset, offset, offset);
    for (int i = 0; i < 200; ++i) pts.emplace_back(o + rng.uniform(-1, 1) * t1 + rng.uniform(-1, 1) * t2, n);
    const Point_3 q = o + 0.05 * n + 0.1 * t1;
    const auto fit = ICon::fit_algebraic_sphere(q, pts, pwn_np().neighbor_radius(0.8));
    INFO("offset " << offset);
    REQUIRE(fit.is_plane());
    CHECK(finite_fit(fit.fit()));
    CHECK(fit.radius() == 0.0);
    CHECK(fit.quadratic_coefficient() == 0.0);
    CHECK(std::abs(fit.signed_distance(q) - 0.05) < 1e-9);
    const Point_3 pq = fit.project(q);
    CHECK(std::abs((pq - o) * n) < 1e-9);
    CHECK(angle_degrees(fit.normal(pq), n) < 1e-6);
  }
}

TEST_CASE("apss fit: degenerate cases are flagged and never NaN", "[apss]") {
  const Vector_3 z(0, 0, 1);
  // Two points: undefined.
  Point_with_normal_vector two = {{Point_3(0, 0, 0), z}, {Point_3(0.1, 0, 0), z}};
  auto f = ICon::fit_algebraic_sphere(Point_3(0, 0, 0.1), two, pwn_np().neighbor_radius(1.0));
  CHECK(f.status() == ICon::Algebraic_sphere_status::UNDEFINED);
  CHECK(finite_fit(f.fit()));
  CHECK(f.project(Point_3(1, 2, 3)) == Point_3(1, 2, 3));
  CHECK(f.normal(Point_3(1, 2, 3)) == Vector_3(0, 0, 0));
  // Points out of reach: undefined.
  Point_with_normal_vector far = {{Point_3(5, 0, 0), z}, {Point_3(5, 1, 0), z}, {Point_3(5, 0, 1), z}};
  f = ICon::fit_algebraic_sphere(Point_3(0, 0, 0), far, pwn_np().neighbor_radius(1.0));
  CHECK(!f.is_defined());
  // Coincident points: the fallback plane of the mean normal.
  Point_with_normal_vector same(5, Point_with_normal(Point_3(1, 1, 1), normalized(Vector_3(1, 1, 0))));
  f = ICon::fit_algebraic_sphere(Point_3(1, 1, 1.2), same, pwn_np().neighbor_radius(1.0));
  CHECK(f.is_plane());
  CHECK(finite_fit(f.fit()));
  CHECK(angle_degrees(f.normal(Point_3(1, 1, 1)), Vector_3(1, 1, 0)) < 1e-9);
  // Coincident points with cancelling normals: undefined.
  Point_with_normal_vector cancel = {
      {Point_3(0, 0, 0), z}, {Point_3(0, 0, 0), -z}, {Point_3(0, 0, 0), z}, {Point_3(0, 0, 0), -z}};
  f = ICon::fit_algebraic_sphere(Point_3(0, 0, 0), cancel, pwn_np().neighbor_radius(1.0));
  CHECK(!f.is_defined());
  CHECK(finite_fit(f.fit()));
  // Random normals (an inconsistent neighbourhood, possibly an imaginary sphere): defined or not,
  // always finite.
  Random rng(11);
  for (int trial = 0; trial < 200; ++trial) {
    Point_with_normal_vector pts;
    for (int i = 0; i < 6; ++i) pts.emplace_back(rng.in_ball(Point_3(0, 0, 0), 0.5), rng.unit_vector());
    f = ICon::fit_algebraic_sphere(Point_3(0, 0, 0), pts, pwn_np().neighbor_radius(1.0));
    CHECK(finite_fit(f.fit()));
    const Point_3 p = f.project(Point_3(0.1, 0.2, 0.3));
    CHECK((std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z())));
  }
}

namespace {

/// The explicit weighted least-squares system of Eqs. 3.5-3.8 (errata E3, E4): per point one row
/// [1, x^T, x^T x] with right-hand side 0 and weight w, three rows [0, e_k^T, 2 e_k^T x] with
/// right-hand side e_k^T n and weight beta w, beta = beta_over_h2 * h^2; x relative to q (the
/// problem is translation-covariant); solved with Eigen's column-pivoting QR of W^1/2 D, then
/// Pratt-normalised. Returns (u_c, u_l, u_q) relative to q.
Eigen::Matrix<double, 5, 1> explicit_fit(const Point_with_normal_vector& pts, const Point_3& q, double h,
                                         double beta_over_h2) {
  std::vector<std::size_t> used;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (CGAL::squared_distance(pts[i].first, q) < h * h) used.push_back(i);
  const std::size_t n = used.size();
  const double beta = beta_over_h2 * h * h;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(4 * n, 5);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(4 * n);
  for (std::size_t r = 0; r < n; ++r) {
    const auto& p = pts[used[r]];
    const Vec3 x = vec(p.first) - vec(q);
    const Vec3 nn = vec(p.second).normalized();
    const double w = std::pow(1.0 - x.squaredNorm() / (h * h), 4);
    const double sw = std::sqrt(w), sbw = std::sqrt(beta * w);
    A.row(4 * r) << sw, sw * x.x(), sw * x.y(), sw * x.z(), sw * x.squaredNorm();
    for (int k = 0; k < 3; ++k) {
      A(4 * r + 1 + k, 1 + k) = sbw;
      A(4 * r + 1 + k, 4) = sbw * 2.0 * x[k];
      b(4 * r + 1 + k) = sbw * nn[k];
    }
  }
  const Eigen::Matrix<double, 5, 1> u = A.colPivHouseholderQr().solve(b);
  const double pratt = std::sqrt(Vec3(u(1), u(2), u(3)).squaredNorm() - 4.0 * u(0) * u(4));
  return u / pratt;
}

}  // namespace

TEST_CASE("apss fit: the closed form agrees with the explicit 4n x 5 system of Eqs. 3.5-3.8", "[apss]") {
  // Random oriented patches: points near a random sphere or saddle-like quadric, normals from the
  // true surface plus 10 degrees of noise, a query near the patch.
  Random rng(2026);
  double worst_1e6 = 0.0, worst_1e10 = 0.0;
  for (int trial = 0; trial < 40; ++trial) {
    const double R = std::exp(rng.uniform(std::log(0.3), std::log(30.0)));
    const Sphere sphere(Point_3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)), R);
    const Vector_3 d = rng.unit_vector();
    auto pts = sphere_cap(sphere, d, std::min(0.5, 0.4 / R), 80, 100 + trial, trial % 2 == 1);
    add_normal_noise(pts, 10.0, 200 + trial);
    for (auto& p : pts)  // position noise 1% of the patch size
      p.first = p.first + 0.004 * rng.unit_vector();
    const double h = 0.5;
    const Point_3 q = sphere.center + R * d + 0.05 * rng.unit_vector();
    const auto fit = ICon::fit_algebraic_sphere(q, pts, pwn_np().neighbor_radius(h));
    REQUIRE(fit.is_defined());
    Eigen::Matrix<double, 5, 1> closed;
    closed << fit.constant_coefficient(), fit.linear_coefficient().x(), fit.linear_coefficient().y(),
        fit.linear_coefficient().z(), fit.quadratic_coefficient();
    // Dimensionless difference: u_c / h, u_l, u_q h.
    auto diff = [&](const Eigen::Matrix<double, 5, 1>& u) {
      Eigen::Matrix<double, 5, 1> e = u - closed;
      e(0) /= h;
      e(4) *= h;
      return e.cwiseAbs().maxCoeff();
    };
    worst_1e6 = std::max(worst_1e6, diff(explicit_fit(pts, q, h, 1e6)));  // the thesis' beta = 1e6 h^2
    worst_1e10 = std::max(worst_1e10, diff(explicit_fit(pts, q, h, 1e10)));
  }
  std::cout << "[apss] closed form vs explicit system: max dimensionless coefficient difference " << worst_1e6
            << " (beta = 1e6 h^2), " << worst_1e10 << " (beta = 1e10 h^2)\n";
  CHECK(worst_1e6 < 1e-4);   // the beta = 1e6 h^2 system is O(1/beta) from the limit
  CHECK(worst_1e10 < 1e-7);  // and converges to the closed form as beta grows
  CHECK(worst_1e10 < worst_1e6 / 100.0);
}

namespace {

/// The closed form's coefficients (u_c, u_l, u_q) relative to the basis, dimensionless
/// (u_c / h, u_l, u_q h), in the explicit_fit() layout.
template <class Fit>
Eigen::Matrix<double, 5, 1> dimensionless(const Fit& fit, double h) {
  Eigen::Matrix<double, 5, 1> u;
  u << fit.constant_coefficient() / h, fit.linear_coefficient().x(), fit.linear_coefficient().y(),
      fit.linear_coefficient().z(), fit.quadratic_coefficient() * h;
  return u;
}

Eigen::Matrix<double, 5, 1> dimensionless(Eigen::Matrix<double, 5, 1> u, double h) {
  u(0) /= h;
  u(4) *= h;
  return u;
}

/// The samples of `all` within `radius` of `c`, moved to `scale * p + offset`.
Point_with_normal_vector patch_of(const Point_with_normal_vector& all, const Point_3& c, double radius, double scale,
                                  const Vector_3& offset) {
  Point_with_normal_vector out;
  for (const auto& p : all)
    if (CGAL::squared_distance(p.first, c) < radius * radius)
      out.emplace_back(CGAL::ORIGIN + scale * (p.first - CGAL::ORIGIN) + offset, p.second);
  return out;
}

}  // namespace

TEST_CASE("apss fit: general inputs against the explicit system: many points, noise, tori, planes, offsets, scales",
          "[apss]") {
  // Patches of analytic shapes (a sphere, an inward sphere, a torus, a plane) cut by a ball of
  // 1.25 h around a surface point (so points beyond h are given and must get weight 0), with or
  // without noise (positions 2% of h along random directions, normals 5 degrees, lengths scaled by
  // random factors in [0.01, 100]), few (about 15) or many (about 3000) points, at scale 1 and 1000
  // and offsets 0 and 1e6; query 0.1 h off the patch's centre. Oracle: the explicit 4n x 5 system at
  // beta = 1e10 h^2, solved by Eigen's QR. Also: the number of points of positive weight, and the
  // dimensionless coefficients do not depend on the scale and offset.
  const double h = 0.3;
  struct Shape_case {
    const char* name;
    Point_with_normal_vector samples_many, samples_few;
    Point_3 centre;
    bool inward;
  };
  std::vector<Shape_case> shapes;
  {
    const Sphere sphere(Point_3(0, 0, 0), 0.7);
    const Torus torus(Point_3(0, 0, 0), Vector_3(0, 0, 1), 1.0, 0.35);
    const Plane_patch plane = Plane_patch::with_normal(Point_3(0, 0, 0), Vector_3(0.3, -0.2, 1.0), 1.0);
    shapes.push_back({"sphere", sample_shape(sphere, 60000, 1), sample_shape(sphere, 300, 2),
                      sphere.closest(Point_3(0.2, 0.5, 0.4)).point, false});
    shapes.push_back({"inward sphere", sample_shape(sphere, 60000, 3), sample_shape(sphere, 300, 4),
                      sphere.closest(Point_3(-0.3, 0.1, -0.5)).point, true});
    // Torus, at a saddle (inner equator) point: no sphere fits exactly.
    shapes.push_back(
        {"torus", sample_shape(torus, 260000, 5), sample_shape(torus, 1300, 6), Point_3(0.65, 0, 0), false});
    shapes.push_back(
        {"plane", sample_shape(plane, 150000, 7), sample_shape(plane, 750, 8), Point_3(0.1, 0.2, -0.02), false});
  }
  double worst = 0.0, worst_transform = 0.0;
  std::size_t cases = 0;
  for (auto& sc : shapes) {
    if (sc.inward)
      for (auto* v : {&sc.samples_many, &sc.samples_few})
        for (auto& p : *v) p.second = -p.second;
    for (bool many : {false, true})
      for (bool noisy : {false, true}) {
        Eigen::Matrix<double, 5, 1> reference_u = Eigen::Matrix<double, 5, 1>::Zero();
        for (double scale : {1.0, 1000.0})
          for (double offset : {0.0, 1e6}) {
            const Vector_3 off(offset, -offset, 0.5 * offset);
            auto pts = patch_of(many ? sc.samples_many : sc.samples_few, sc.centre, 1.25 * h, scale, off);
            if (noisy) {
              Random rng(77);
              for (auto& p : pts) p.first = p.first + (0.02 * h * scale) * rng.unit_vector();
              add_normal_noise(pts, 5.0, 78);
              for (auto& p : pts) p.second = std::exp(rng.uniform(std::log(0.01), std::log(100.0))) * p.second;
            }
            const Point_3 q = CGAL::ORIGIN + scale * (sc.centre - CGAL::ORIGIN) + off +
                              (0.1 * h * scale) * normalized(Vector_3(1, 2, 3));
            const double hs = h * scale;
            INFO(sc.name << (many ? " many" : " few") << (noisy ? " noisy" : " clean") << " scale " << scale
                         << " offset " << offset << " n " << pts.size());
            const auto fit = ICon::fit_algebraic_sphere(q, pts, pwn_np().neighbor_radius(hs));
            REQUIRE(fit.is_defined());
            CHECK(finite_fit(fit.fit()));
            std::size_t inside = 0;
            for (const auto& p : pts) inside += CGAL::squared_distance(p.first, q) < hs * hs;
            CHECK(fit.number_of_neighbors() == inside);
            CHECK(inside < pts.size());  // points beyond h were given
            CHECK(inside >= (many ? 1500u : 8u));
            const auto u = dimensionless(fit, hs);
            const double e = (dimensionless(explicit_fit(pts, q, hs, 1e10), hs) - u).cwiseAbs().maxCoeff();
            CHECK(e < 1e-7);
            worst = std::max(worst, e);
            if (scale == 1.0 && offset == 0.0)
              reference_u = u;
            else
              worst_transform = std::max(worst_transform, (u - reference_u).cwiseAbs().maxCoeff());
            ++cases;
          }
      }
  }
  std::cout << "[apss] fit on " << cases
            << " general patches: max dimensionless difference to the explicit system (beta = 1e10 h^2) " << worst
            << ", max change under x1000 and +1e6 " << worst_transform << "\n";
  CHECK(worst_transform < 1e-8);
}

TEST_CASE("apss fit: weights, duplicates, far points, the default support and small or degenerate sets", "[apss]") {
  const Sphere sphere(Point_3(0.2, -0.1, 0.3), 0.8);
  const Vector_3 d = normalized(Vector_3(1, -1, 2));
  auto pts = sphere_cap(sphere, d, 0.35, 200, 31);
  add_normal_noise(pts, 3.0, 32);
  const Point_3 q = sphere.center + 0.8 * d + 0.02 * normalized(Vector_3(0, 1, 1));
  const double h = 0.25;
  const auto base = ICon::fit_algebraic_sphere(q, pts, pwn_np().neighbor_radius(h));
  REQUIRE(base.is_sphere());
  const auto base_u = dimensionless(base, h);
  auto diff = [&](const auto& fit) { return (dimensionless(fit, h) - base_u).cwiseAbs().maxCoeff(); };
  // The closed form is homogeneous in the weights: every point three times gives the same sphere.
  Point_with_normal_vector tripled;
  for (const auto& p : pts)
    for (int k = 0; k < 3; ++k) tripled.push_back(p);
  const auto f3 = ICon::fit_algebraic_sphere(q, tripled, pwn_np().neighbor_radius(h));
  CHECK(f3.number_of_neighbors() == 3 * base.number_of_neighbors());
  CHECK(diff(f3) < 1e-12);
  // Points at h or beyond (with wild normals) change nothing: weight 0.
  auto with_far = pts;
  Random rng(33);
  for (int i = 0; i < 50; ++i) {
    const Vector_3 u = rng.unit_vector();
    with_far.emplace_back(q + (h * (1.0 + rng.uniform()) + 1e-9) * u, rng.unit_vector());
  }
  const auto ff = ICon::fit_algebraic_sphere(q, with_far, pwn_np().neighbor_radius(h));
  CHECK(ff.number_of_neighbors() == base.number_of_neighbors());
  CHECK(diff(ff) < 1e-12);
  // The weights are phi(r / h) = (1 - r^2/h^2)^4 (Eq. 3.9): the explicit system with those weights
  // agrees.
  CHECK((dimensionless(explicit_fit(pts, q, h, 1e10), h) - base_u).cwiseAbs().maxCoeff() < 1e-7);
  // The default support is twice the largest distance from the query to a point: the same fit as
  // that neighbor_radius given explicitly, with every point taking part.
  double dmax = 0.0;
  for (const auto& p : pts) dmax = std::max(dmax, std::sqrt(CGAL::squared_distance(p.first, q)));
  const auto fd = ICon::fit_algebraic_sphere(q, pts, pwn_np());
  const auto fe = ICon::fit_algebraic_sphere(q, pts, pwn_np().neighbor_radius(2.0 * dmax));
  CHECK(fd.number_of_neighbors() == pts.size());
  CHECK((dimensionless(fd, 2.0 * dmax) - dimensionless(fe, 2.0 * dmax)).cwiseAbs().maxCoeff() < 1e-12);
  CHECK((dimensionless(explicit_fit(pts, q, 2.0 * dmax, 1e10), 2.0 * dmax) - dimensionless(fd, 2.0 * dmax))
            .cwiseAbs()
            .maxCoeff() < 1e-7);
  // Exactly 3 points (the minimum) with consistent normals: defined, and the oracle agrees.
  const Point_with_normal_vector three(pts.begin(), pts.begin() + 3);
  const auto f_three = ICon::fit_algebraic_sphere(q, three, pwn_np().neighbor_radius(1.0));
  REQUIRE(f_three.is_defined());
  CHECK((dimensionless(explicit_fit(three, q, 1.0, 1e10), 1.0) - dimensionless(f_three, 1.0)).cwiseAbs().maxCoeff() <
        1e-7);
  // A planar ring with the sphere's normals (a coplanar, degenerate-looking set): the sphere itself.
  const Sphere unit(Point_3(1e6, 1e6, 1e6), 0.5);
  Point_with_normal_vector ring;
  for (int i = 0; i < 24; ++i) {
    const double a = 2.0 * pi * i / 24.0, z = 0.3;
    const Vector_3 u(std::sqrt(1 - z * z) * std::cos(a), std::sqrt(1 - z * z) * std::sin(a), z);
    ring.emplace_back(unit.center + 0.5 * u, u);
  }
  const auto fr = ICon::fit_algebraic_sphere(unit.center + Vector_3(0, 0, 0.5), ring, pwn_np().neighbor_radius(1.0));
  REQUIRE(fr.is_sphere());
  CHECK(std::sqrt(CGAL::squared_distance(fr.center(), unit.center)) < 1e-9);
  CHECK(std::abs(fr.radius() - 0.5) < 1e-9);
  // Collinear points with one normal (perpendicular to the line): the plane containing the line.
  Point_with_normal_vector line;
  const Vector_3 nz = normalized(Vector_3(0, 1, 1));
  for (int i = 0; i < 7; ++i) line.emplace_back(Point_3(0.1 * i, 0.5, -0.5), nz);
  const auto fl = ICon::fit_algebraic_sphere(Point_3(0.3, 0.5, -0.4), line, pwn_np().neighbor_radius(2.0));
  REQUIRE(fl.is_plane());
  CHECK(finite_fit(fl.fit()));
  CHECK(angle_degrees(fl.normal(Point_3(0.3, 0.5, -0.5)), nz) < 1e-9);
  CHECK(std::abs(fl.signed_distance(Point_3(0.3, 0.5, -0.4)) - 0.1 * (nz * Vector_3(0, 0, 1))) < 1e-12);
  // Every point at the query and no neighbor_radius: the support cannot be derived.
  const Point_with_normal_vector at_q(4, Point_with_normal(q, d));
  CHECK_THROWS_WITH(ICon::fit_algebraic_sphere(q, at_q, pwn_np()), Catch::Contains("cannot derive neighbor_radius"));
  // Empty range, NaN query, zero normal, non-positive support.
  const Point_with_normal_vector none;
  CHECK_THROWS_AS(ICon::fit_algebraic_sphere(q, none, pwn_np().neighbor_radius(h)), ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::fit_algebraic_sphere(Point_3(std::nan(""), 0, 0), pts, pwn_np().neighbor_radius(h)),
                  ICon::Invalid_input);
  auto zero = pts;
  zero[3].second = Vector_3(0, 0, 0);
  CHECK_THROWS_AS(ICon::fit_algebraic_sphere(q, zero, pwn_np().neighbor_radius(h)), ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::fit_algebraic_sphere(q, pts, pwn_np().neighbor_radius(0.0)), ICon::Invalid_input);
  CHECK_THROWS_AS(ICon::fit_algebraic_sphere(q, pts, pwn_np().neighbor_radius(-h)), ICon::Invalid_input);
}

TEST_CASE("apss fit: every range type gives the pairs' fit", "[apss]") {
  const Sphere sphere(Point_3(0, 0, 0), 1.0);
  auto pts = sphere_cap(sphere, Vector_3(0, 0, 1), 0.4, 150, 41);
  add_normal_noise(pts, 4.0, 42);
  const Point_3 q(0.05, -0.02, 1.03);
  const double h = 0.3;
  const auto expected = dimensionless(ICon::fit_algebraic_sphere(q, pts, pwn_np().neighbor_radius(h)), h);
  // A const range.
  const Point_with_normal_vector& cpts = pts;
  CHECK(dimensionless(ICon::fit_algebraic_sphere(q, cpts, pwn_np().neighbor_radius(h)), h) == expected);
  // Tuples.
  using T = std::tuple<Point_3, Vector_3, int>;
  std::vector<T> tuples;
  for (const auto& p : pts) tuples.emplace_back(p.first, p.second, 0);
  const auto ft = ICon::fit_algebraic_sphere(q, tuples,
                                             ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, T>())
                                                 .normal_map(CGAL::Nth_of_tuple_property_map<1, T>())
                                                 .neighbor_radius(h));
  CHECK(dimensionless(ft, h) == expected);
  // Point_set_3 with normals; without normals it throws.
  CGAL::Point_set_3<Point_3, Vector_3> ps, bare;
  ps.add_normal_map();
  for (const auto& p : pts) {
    ps.insert(p.first, p.second);
    bare.insert(p.first);
  }
  CHECK(dimensionless(ICon::fit_algebraic_sphere(q, ps, ICon::parameters::neighbor_radius(h)), h) == expected);
  CHECK_THROWS_AS(ICon::fit_algebraic_sphere(q, bare, ICon::parameters::neighbor_radius(h)), ICon::Invalid_input);
  CHECK(!bare.has_normal_map());
  // A user struct read through function property maps (points in an array, normals as floats:
  // compared with pairs holding the same float-rounded normals).
  struct Sample {
    double xyz[3];
    float n[3];
  };
  std::vector<Sample> user;
  Point_with_normal_vector rounded;
  for (const auto& p : pts) {
    Sample s{{p.first.x(), p.first.y(), p.first.z()}, {float(p.second.x()), float(p.second.y()), float(p.second.z())}};
    user.push_back(s);
    rounded.emplace_back(p.first, Vector_3(s.n[0], s.n[1], s.n[2]));
  }
  const auto pm = boost::make_function_property_map<Sample, Point_3>(
      [](const Sample& s) { return Point_3(s.xyz[0], s.xyz[1], s.xyz[2]); });
  const auto nm = boost::make_function_property_map<Sample, Vector_3>(
      [](const Sample& s) { return Vector_3(s.n[0], s.n[1], s.n[2]); });
  const auto fu =
      ICon::fit_algebraic_sphere(q, user, ICon::parameters::point_map(pm).normal_map(nm).neighbor_radius(h));
  CHECK(dimensionless(fu, h) == dimensionless(ICon::fit_algebraic_sphere(q, rounded, pwn_np().neighbor_radius(h)), h));
}

// ------------------------------------------------------------------------------------------------
// Projection

namespace {

struct Projection_figures {
  double before = 0.0, after = 0.0, normal_before = 0.0, normal_mean = 0.0, normal_p95 = 0.0, unchanged = 0.0;
};

template <class Shape>
Projection_figures project_noisy(const Shape& shape, std::size_t n, double noise, double normal_noise_deg,
                                 std::uint64_t seed) {
  auto pts = sample_shape(shape, n, seed);
  Random rng(seed + 1);
  for (auto& p : pts) p.first = p.first + rng.normal(0.0, noise) * p.second;  // normal displacement: the error measured
  add_normal_noise(pts, normal_noise_deg, seed + 2);
  Projection_figures f;
  for (const auto& p : pts) {
    f.before += shape.distance(p.first);
    f.normal_before += angle_degrees(p.second, shape.normal(p.first));
  }
  f.before /= double(n);
  f.normal_before /= double(n);
  const std::size_t undefined = ICon::apss_project(pts, pwn_np());
  f.unchanged = double(undefined);
  std::vector<double> angles;
  for (const auto& p : pts) {
    f.after += shape.distance(p.first);
    angles.push_back(angle_degrees(p.second, shape.normal(p.first)));
  }
  f.after /= double(n);
  f.normal_mean = std::accumulate(angles.begin(), angles.end(), 0.0) / double(n);
  std::sort(angles.begin(), angles.end());
  f.normal_p95 = angles[std::size_t(0.95 * double(n))];
  return f;
}

}  // namespace

TEST_CASE("apss_project: noisy sphere and torus end closer to the true surface, normals accurate", "[apss]") {
  const auto s = project_noisy(Sphere(Point_3(0, 0, 0), 1.0), 20000, 0.005, 5.0, 1);
  const auto t = project_noisy(Torus(Point_3(0, 0, 0), Vector_3(0, 0, 1), 1.0, 0.35), 20000, 0.005, 5.0, 2);
  std::cout << "[apss] sphere: mean distance " << s.before << " -> " << s.after << " (x" << s.before / s.after
            << "), normal error mean " << s.normal_before << " -> " << s.normal_mean << " deg, p95 " << s.normal_p95
            << " deg\n";
  std::cout << "[apss] torus: mean distance " << t.before << " -> " << t.after << " (x" << t.before / t.after
            << "), normal error mean " << t.normal_before << " -> " << t.normal_mean << " deg, p95 " << t.normal_p95
            << " deg\n";
  CHECK(s.unchanged == 0.0);
  CHECK(t.unchanged == 0.0);
  CHECK(s.after < s.before / 3.0);
  CHECK(t.after < t.before / 3.0);
  // Input normals: 5 degrees of noise per tangent axis (mean error 6.3 degrees).
  CHECK(s.normal_mean < 2.5);
  CHECK(s.normal_p95 < 5.0);
  CHECK(t.normal_mean < 2.5);
  CHECK(t.normal_p95 < 5.0);
}

TEST_CASE("apss_project: queries off a clean sphere land on it, order of the points is irrelevant", "[apss]") {
  const Sphere sphere(Point_3(0.3, -0.2, 0.1), 1.0);
  auto pts = sample_shape(sphere, 5000, 4);
  std::vector<Point_3> queries;
  Random rng(5);
  for (int i = 0; i < 2000; ++i) {
    const Vector_3 u = rng.unit_vector();
    queries.push_back(sphere.center + (1.0 + rng.uniform(-0.03, 0.03)) * u);
  }
  std::vector<Point_with_normal> out;
  ICon::apss_project(pts, queries, std::back_inserter(out), pwn_np());
  REQUIRE(out.size() == queries.size());
  double worst = 0.0, worst_normal = 0.0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    worst = std::max(worst, sphere.distance(out[i].first));
    worst_normal = std::max(worst_normal, angle_degrees(out[i].second, sphere.normal(out[i].first)));
  }
  std::cout << "[apss] queries off a clean sphere (5000 samples): max distance after projection " << worst
            << ", max normal error " << worst_normal << " deg\n";
  CHECK(worst < 1e-3);
  CHECK(worst_normal < 0.5);

  // Reverse the surface points: same bits.
  auto reversed = pts;
  std::reverse(reversed.begin(), reversed.end());
  std::vector<Point_with_normal> out2;
  const auto& const_reversed = reversed;  // read-only functions take const ranges too
  ICon::apss_project(const_reversed, queries, std::back_inserter(out2), pwn_np());
  CHECK(same_bits(out, out2));

  // The same with a second sphere 300 radii away: the surface's grid is then hashed (its cells
  // are numbered in the order of their first point, not by position), a path of its own.
  {
    auto two = pts;
    for (const auto& p : pts) two.emplace_back(p.first + Vector_3(300.0, 0.0, 0.0), p.second);
    auto two_reversed = two;
    std::reverse(two_reversed.begin(), two_reversed.end());
    std::vector<Point_with_normal> o1, o2;
    ICon::apss_project(two, queries, std::back_inserter(o1), pwn_np());
    ICon::apss_project(two_reversed, queries, std::back_inserter(o2), pwn_np());
    CHECK(same_bits(o1, o2));
    REQUIRE(o1.size() == out.size());
    double apart = 0.0;  // the far sphere is outside every query's support (h from all spacings)
    for (std::size_t i = 0; i < out.size(); ++i)
      apart = std::max(apart, std::sqrt(CGAL::squared_distance(o1[i].first, out[i].first)));
    CHECK(apart < 1e-9);
  }

  // In place: permuting the input permutes the output, bit for bit.
  auto a = pts;
  add_gaussian_noise(a, 0.01, 9);
  std::vector<std::size_t> perm(a.size());
  std::iota(perm.begin(), perm.end(), std::size_t(0));
  Random prng(12);
  for (std::size_t i = perm.size(); i > 1; --i) std::swap(perm[i - 1], perm[prng.index(i)]);
  std::vector<Point_with_normal> b(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) b[i] = a[perm[i]];
  ICon::apss_project(a, pwn_np());
  ICon::apss_project(b, pwn_np());
  bool same = true;
  for (std::size_t i = 0; i < a.size(); ++i) same = same && b[i] == a[perm[i]];
  CHECK(same);
}

TEST_CASE("apss_project: deterministic across tags, scale and offset invariant", "[apss]") {
  auto pts = sample_shape(Torus(Point_3(0, 0, 0), Vector_3(0, 1, 1), 1.0, 0.3), 8000, 6);
  add_gaussian_noise(pts, 0.01, 7);
  auto seq = pts, par = pts;
  ICon::apss_project<CGAL::Sequential_tag>(seq, pwn_np());
  ICon::apss_project<CGAL::Parallel_tag>(par, pwn_np());
  CHECK(same_bits(seq, par));

  const double scale = 1000.0;
  const Vector_3 offset(1e6, -2e6, 3e6);
  auto moved = pts;
  for (auto& p : moved) p.first = Point_3(p.first.x() * scale, p.first.y() * scale, p.first.z() * scale) + offset;
  ICon::apss_project(moved, pwn_np());
  double worst = 0.0, worst_n = 0.0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Point_3 back((moved[i].first.x() - offset.x()) / scale, (moved[i].first.y() - offset.y()) / scale,
                       (moved[i].first.z() - offset.z()) / scale);
    worst = std::max(worst, std::sqrt(CGAL::squared_distance(back, seq[i].first)));
    worst_n = std::max(worst_n, std::sqrt((moved[i].second - seq[i].second).squared_length()));
  }
  std::cout << "[apss] x1000 and +1e6: max position difference " << worst << " (units of the unscaled torus), "
            << "normal difference " << worst_n << "\n";
  CHECK(worst < 1e-8);
  CHECK(worst_n < 1e-6);
}

TEST_CASE("apss_project: bad input throws before anything is modified", "[apss]") {
  auto pts = sample_shape(Sphere(Point_3(0, 0, 0), 1.0), 500, 8);
  const auto original = pts;
  auto expect_throw = [&](auto&& f, const char* what) {
    INFO(what);
    CHECK_THROWS_AS(f(), ICon::Invalid_input);
    CHECK(same_bits(pts, original));
  };
  expect_throw([&] { ICon::apss_project(pts, pwn_np().neighbor_radius(0.0)); }, "h = 0");
  expect_throw([&] { ICon::apss_project(pts, pwn_np().neighbor_radius(-1.0)); }, "h < 0");
  expect_throw([&] { ICon::apss_project(pts, pwn_np().neighbor_radius(std::nan(""))); }, "h NaN");
  expect_throw([&] { ICon::apss_project(pts, pwn_np().number_of_iterations(0)); }, "0 steps");
  expect_throw([&] { ICon::apss_project(pts, pwn_np().number_of_iterations(-1)); }, "-1 steps");
  expect_throw([&] { ICon::apss_project(pts, pwn_np().projection_tolerance(-1e-3)); }, "negative tolerance");
  {
    auto two = Point_with_normal_vector(pts.begin(), pts.begin() + 2);
    CHECK_THROWS_AS(ICon::apss_project(two, pwn_np()), ICon::Invalid_input);
  }
  auto zero = pts;
  zero[17].second = Vector_3(0, 0, 0);
  const auto zero_copy = zero;
  CHECK_THROWS_WITH(ICon::apss_project(zero, pwn_np()), Catch::Contains("normal 17 is zero"));
  CHECK(same_bits(zero, zero_copy));
  auto nan = pts;
  nan[3].second = Vector_3(std::nan(""), 0, 0);
  CHECK_THROWS_AS(ICon::apss_project(nan, pwn_np()), ICon::Invalid_input);
  std::vector<Point_3> q = {Point_3(std::nan(""), 0, 0)};
  std::vector<Point_with_normal> out;
  CHECK_THROWS_AS(ICon::apss_project(pts, q, std::back_inserter(out), pwn_np()), ICon::Invalid_input);
  CHECK(out.empty());
  // Point_set_3 without normals: a clear Invalid_input.
  CGAL::Point_set_3<Point_3, Vector_3> ps;
  for (const auto& p : pts) ps.insert(p.first);
  CHECK_THROWS_WITH(ICon::apss_project(ps), Catch::Contains("no normal map"));
  // Cancel: nothing changes.
  auto c = pts;
  add_gaussian_noise(c, 0.01, 3);
  const auto c0 = c;
  CHECK_THROWS_AS(
      ICon::apss_project(c, pwn_np().callback(std::function<bool(double)>([](double f) { return f < 0.5; }))),
      ICon::Operation_cancelled);
  CHECK(same_bits(c, c0));
  std::vector<Point_with_normal> none;
  const std::vector<Point_3> one_query = {Point_3(0, 0, 1)};
  CHECK_THROWS_AS(ICon::apss_project(c, one_query, std::back_inserter(none),
                                     pwn_np().callback(std::function<bool(double)>([](double) { return false; }))),
                  ICon::Operation_cancelled);
  CHECK(none.empty());
}

namespace {
struct User_point {
  float xyz[3];
  double n[3];
  int tag;
};
struct User_point_map {
  using key_type = User_point;
  using value_type = Point_3;
  using reference = Point_3;
  using category = boost::read_write_property_map_tag;
  friend Point_3 get(const User_point_map&, const User_point& p) { return Point_3(p.xyz[0], p.xyz[1], p.xyz[2]); }
  friend void put(const User_point_map&, User_point& p, const Point_3& q) {
    p.xyz[0] = float(q.x());
    p.xyz[1] = float(q.y());
    p.xyz[2] = float(q.z());
  }
};
struct User_normal_map {
  using key_type = User_point;
  using value_type = Vector_3;
  using reference = Vector_3;
  using category = boost::read_write_property_map_tag;
  friend Vector_3 get(const User_normal_map&, const User_point& p) { return Vector_3(p.n[0], p.n[1], p.n[2]); }
  friend void put(const User_normal_map&, User_point& p, const Vector_3& v) {
    p.n[0] = v.x();
    p.n[1] = v.y();
    p.n[2] = v.z();
  }
};
}  // namespace

TEST_CASE("apss_project: every range type gives the pairs' result", "[apss]") {
  auto pts = sample_shape(Sphere(Point_3(0, 0, 0), 1.0), 3000, 10);
  add_gaussian_noise(pts, 0.01, 11);
  auto expected = pts;
  ICon::apss_project(expected, pwn_np());

  // Tuples.
  using T = std::tuple<Point_3, Vector_3, int>;
  std::vector<T> tup;
  for (const auto& p : pts) tup.emplace_back(p.first, p.second, 1);
  ICon::apss_project(tup, ICon::parameters::point_map(CGAL::Nth_of_tuple_property_map<0, T>())
                              .normal_map(CGAL::Nth_of_tuple_property_map<1, T>()));
  bool same = true;
  for (std::size_t i = 0; i < pts.size(); ++i)
    same = same && std::get<0>(tup[i]) == expected[i].first && std::get<1>(tup[i]) == expected[i].second;
  CHECK(same);

  // Point_set_3 with normals.
  CGAL::Point_set_3<Point_3, Vector_3> ps;
  ps.add_normal_map();
  for (const auto& p : pts) ps.insert(p.first, p.second);
  ICon::apss_project(ps);
  same = true;
  std::size_t i = 0;
  for (auto it = ps.begin(); it != ps.end(); ++it, ++i)
    same = same && ps.point(*it) == expected[i].first && ps.normal(*it) == expected[i].second;
  CHECK(same);

  // A vector of Point_3 with normals from a function property map (the sphere's radial direction).
  std::vector<Point_3> plain;
  for (const auto& p : pts) plain.push_back(p.first);
  auto radial = boost::make_function_property_map<Point_3, Vector_3>(
      [](const Point_3& p) { return normalized(p - CGAL::ORIGIN); });
  std::vector<Point_with_normal> from_plain;
  ICon::apss_project(plain, plain, std::back_inserter(from_plain), ICon::parameters::normal_map(radial));
  Point_with_normal_vector radial_pairs;
  for (const auto& p : plain) radial_pairs.emplace_back(p, get(radial, p));
  ICon::apss_project(radial_pairs, pwn_np());
  CHECK(same_bits(from_plain, radial_pairs));

  // A user struct with float coordinates: same as the pairs made of the same floats.
  std::vector<User_point> user;
  Point_with_normal_vector as_float;
  for (const auto& p : pts) {
    User_point u{
        {float(p.first.x()), float(p.first.y()), float(p.first.z())}, {p.second.x(), p.second.y(), p.second.z()}, 0};
    user.push_back(u);
    as_float.emplace_back(Point_3(u.xyz[0], u.xyz[1], u.xyz[2]), p.second);
  }
  ICon::apss_project(user, ICon::parameters::point_map(User_point_map()).normal_map(User_normal_map()));
  ICon::apss_project(as_float, pwn_np());
  same = true;
  for (std::size_t k = 0; k < user.size(); ++k)
    same = same && user[k].xyz[0] == float(as_float[k].first.x()) && user[k].n[2] == as_float[k].second.z();
  CHECK(same);
}

TEST_CASE("apss_project: the documented defaults are the code's", "[apss]") {
  auto pts = sample_shape(Torus(Point_3(0, 0, 0), Vector_3(0, 0, 1), 1.0, 0.3), 3000, 21);
  add_gaussian_noise(pts, 0.01, 22);
  auto a = pts, b = pts;
  ICon::apss_project(a, pwn_np());
  ICon::apss_project(b, pwn_np().number_of_iterations(16).projection_tolerance(1e-3));
  CHECK(same_bits(a, b));
  // Default h = 2 L_avg (20 nearest points): the same bits as giving it.
  ICon::internal::Vec3_array local;
  for (const auto& p : pts) local.emplace_back(p.first.x(), p.first.y(), p.first.z());
  const auto frame = ICon::internal::make_local_frame(local);
  ICon::internal::to_local(frame, local);
  const double h = 2.0 * ICon::internal::order_independent_mean_knn_spacing<CGAL::Sequential_tag>(local, 20);
  auto c = pts;
  ICon::apss_project(c, pwn_np().neighbor_radius(h));
  CHECK(same_bits(a, c));
}

}  // namespace test_apss_project_cpp
