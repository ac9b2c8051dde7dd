// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Test-only fixtures of the shape-modelling tests: a sampled cylinder and strip with regions
// along their length, an independent rotation (quaternion form, not Rodrigues' matrix), and the
// five kinds of range the operators must accept, built from one vector of points with normals.
#ifndef ICON_TEST_SUPPORT_DEFORMATION_FIXTURES_H
#define ICON_TEST_SUPPORT_DEFORMATION_FIXTURES_H

#include "support/shapes.h"

#include <Iterative_consolidation/Deformation.h>

#include <CGAL/Point_set_3.h>
#include <CGAL/property_map.h>

#include <boost/property_map/property_map.hpp>

#include <cmath>
#include <cstring>
#include <tuple>
#include <vector>

namespace ICon_test {

/// Cylinder of radius 0.5 along z from z = 0 to z = `height`, `n` points, uniform by area;
/// S = {z < s_end}, H = {z > h_start}, D between.
struct Region_cloud {
  Point_with_normal_vector pwn;
  std::vector<ICon::Deformation_role> roles;
};

inline std::vector<ICon::Deformation_role> roles_by_z(const Point_with_normal_vector& pwn, double s_end,
                                                      double h_start) {
  std::vector<ICon::Deformation_role> r(pwn.size());
  for (std::size_t i = 0; i < pwn.size(); ++i) {
    const double z = pwn[i].first.z();
    r[i] = z < s_end ? ICon::Deformation_role::STATIC_REGION
                     : (z > h_start ? ICon::Deformation_role::HANDLE_REGION : ICon::Deformation_role::DEFORM_REGION);
  }
  return r;
}

inline Region_cloud cylinder_cloud(std::size_t n, double height = 3.0, double s_end = 1.0, double h_start = 2.0,
                                   std::uint64_t seed = 7) {
  Cylinder cyl(Point_3(0, 0, 0), Vector_3(0, 0, 1), 0.5, height, false);
  Region_cloud c;
  c.pwn = sample_shape(cyl, n, seed);
  c.roles = roles_by_z(c.pwn, s_end, h_start);
  return c;
}

/// Rotation of `v` by `angle` about the unit axis `a`, by the quaternion formula
/// v' = v + 2 w (u x v) + 2 u x (u x v), q = (w, u) = (cos(angle/2), sin(angle/2) a).
inline Vector_3 quaternion_rotate(const Vector_3& a, double angle, const Vector_3& v) {
  const double w = std::cos(0.5 * angle);
  const Vector_3 u = std::sin(0.5 * angle) * a;
  const Vector_3 uv = CGAL::cross_product(u, v);
  return v + 2.0 * w * uv + 2.0 * CGAL::cross_product(u, uv);
}

/// The deformed position of p by (v, c, a, alpha) at scale b = beta(t), independently computed.
inline Point_3 expected_position(const ICon::Deformation& d, double b, const Point_3& p) {
  const Vector_3 v(d.translation[0], d.translation[1], d.translation[2]);
  const Point_3 c(d.axis_point[0], d.axis_point[1], d.axis_point[2]);
  Vector_3 a(d.axis_direction[0], d.axis_direction[1], d.axis_direction[2]);
  if (d.angle == 0.0) return p + b * v;
  a = a / std::sqrt(a.squared_length());
  return c + quaternion_rotate(a, d.angle * b, p - c) + b * v;
}

/// A uniformly sampled strip in the plane z = 0: a jittered grid of spacing `h` (jitter 0.1 h,
/// seeded) over [0, nx h) x [0, ny h), normals +z. S = {x < s_end}, H = {x > h_start}.
inline Region_cloud strip_cloud(std::size_t nx, std::size_t ny, double h, double s_end, double h_start,
                                std::uint64_t seed = 3) {
  Random rng(seed);
  Region_cloud c;
  for (std::size_t j = 0; j < ny; ++j)
    for (std::size_t i = 0; i < nx; ++i)
      c.pwn.emplace_back(
          Point_3((double(i) + 0.5 + rng.uniform(-0.1, 0.1)) * h, (double(j) + 0.5 + rng.uniform(-0.1, 0.1)) * h, 0.0),
          Vector_3(0, 0, 1));
  c.roles.resize(c.pwn.size());
  for (std::size_t i = 0; i < c.pwn.size(); ++i) {
    const double x = c.pwn[i].first.x();
    c.roles[i] = x < s_end
                     ? ICon::Deformation_role::STATIC_REGION
                     : (x > h_start ? ICon::Deformation_role::HANDLE_REGION : ICon::Deformation_role::DEFORM_REGION);
  }
  return c;
}

/// An evenly sampled open cylinder (radius r, axis z, from z = 0 to `length`): a grid of about
/// `spacing` in (arc length, z), each point jittered by 0.15 spacing (seeded), radial normals.
inline Point_with_normal_vector jittered_cylinder(double r, double length, double spacing, std::uint64_t seed = 5) {
  Random rng(seed);
  const std::size_t nu = std::size_t(std::ceil(2 * pi * r / spacing)), nz = std::size_t(std::ceil(length / spacing));
  const double du = 2 * pi / double(nu), dz = length / double(nz);
  Point_with_normal_vector out;
  for (std::size_t k = 0; k < nz; ++k)
    for (std::size_t i = 0; i < nu; ++i) {
      const double phi = (double(i) + 0.5 * double(k % 2) + rng.uniform(-0.15, 0.15)) * du;
      const double z = (double(k) + 0.5 + rng.uniform(-0.15, 0.15)) * dz;
      out.emplace_back(Point_3(r * std::cos(phi), r * std::sin(phi), z), Vector_3(std::cos(phi), std::sin(phi), 0));
    }
  return out;
}

/// An evenly sampled square bar (side `side`, axis z, from z = 0 to `length`, open ends): the four
/// faces sampled on a grid of about `spacing`, jittered by 0.15 spacing, face normals.
inline Point_with_normal_vector jittered_bar(double side, double length, double spacing, std::uint64_t seed = 6) {
  Random rng(seed);
  const std::size_t nu = std::size_t(std::ceil(side / spacing)), nz = std::size_t(std::ceil(length / spacing));
  const double du = side / double(nu), dz = length / double(nz), h = 0.5 * side;
  Point_with_normal_vector out;
  for (int face = 0; face < 4; ++face)
    for (std::size_t k = 0; k < nz; ++k)
      for (std::size_t i = 0; i < nu; ++i) {
        const double u = -h + (double(i) + 0.5 + rng.uniform(-0.15, 0.15)) * du;
        const double z = (double(k) + 0.5 + rng.uniform(-0.15, 0.15)) * dz;
        switch (face) {
          case 0:
            out.emplace_back(Point_3(h, u, z), Vector_3(1, 0, 0));
            break;
          case 1:
            out.emplace_back(Point_3(-u, h, z), Vector_3(0, 1, 0));
            break;
          case 2:
            out.emplace_back(Point_3(-h, -u, z), Vector_3(-1, 0, 0));
            break;
          default:
            out.emplace_back(Point_3(u, -h, z), Vector_3(0, -1, 0));
            break;
        }
      }
  return out;
}

// ---- the five range types
struct User_point {
  double xyz[3];
  double nxyz[3];
  int tag;
};
struct User_point_map {
  using key_type = User_point;
  using value_type = Point_3;
  using reference = Point_3;
  using category = boost::read_write_property_map_tag;
  friend Point_3 get(const User_point_map&, const User_point& p) { return Point_3(p.xyz[0], p.xyz[1], p.xyz[2]); }
  friend void put(const User_point_map&, User_point& p, const Point_3& q) {
    p.xyz[0] = q.x();
    p.xyz[1] = q.y();
    p.xyz[2] = q.z();
  }
};
struct User_normal_map {
  using key_type = User_point;
  using value_type = Vector_3;
  using reference = Vector_3;
  using category = boost::read_write_property_map_tag;
  friend Vector_3 get(const User_normal_map&, const User_point& p) { return Vector_3(p.nxyz[0], p.nxyz[1], p.nxyz[2]); }
  friend void put(const User_normal_map&, User_point& p, const Vector_3& n) {
    p.nxyz[0] = n.x();
    p.nxyz[1] = n.y();
    p.nxyz[2] = n.z();
  }
};
using Tuple_pwn = std::tuple<Point_3, Vector_3, int>;
using Point_set = CGAL::Point_set_3<Point_3, Vector_3>;

inline std::vector<Point_3> points_only(const Point_with_normal_vector& pwn) {
  std::vector<Point_3> p;
  for (const auto& x : pwn) p.push_back(x.first);
  return p;
}
inline std::vector<Tuple_pwn> as_tuples(const Point_with_normal_vector& pwn) {
  std::vector<Tuple_pwn> t;
  for (const auto& x : pwn) t.emplace_back(x.first, x.second, 1);
  return t;
}
inline std::vector<User_point> as_user_points(const Point_with_normal_vector& pwn) {
  std::vector<User_point> u;
  for (const auto& x : pwn)
    u.push_back(User_point{{x.first.x(), x.first.y(), x.first.z()}, {x.second.x(), x.second.y(), x.second.z()}, 0});
  return u;
}
inline Point_set as_point_set(const Point_with_normal_vector& pwn, bool with_normals) {
  Point_set ps(with_normals);
  for (const auto& x : pwn) {
    auto it = ps.insert(x.first);
    if (with_normals) ps.normal(*it) = x.second;
  }
  return ps;
}

/// Bitwise equality of doubles (NaN equals the same NaN).
inline bool same_bits(double a, double b) {
  return std::memcmp(&a, &b, sizeof(double)) == 0;
}
inline bool same_bits(const Point_3& a, const Point_3& b) {
  return same_bits(a.x(), b.x()) && same_bits(a.y(), b.y()) && same_bits(a.z(), b.z());
}
inline bool same_bits(const Vector_3& a, const Vector_3& b) {
  return same_bits(a.x(), b.x()) && same_bits(a.y(), b.y()) && same_bits(a.z(), b.z());
}

}  // namespace ICon_test

#endif  // ICON_TEST_SUPPORT_DEFORMATION_FIXTURES_H
