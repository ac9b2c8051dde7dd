// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Test-only analytic shapes: seeded uniform-area samplers with exact outward normals, exact
// closest-point / distance / true-normal oracles (so tests can measure errors without a mesh), and
// helpers that corrupt a cloud (Gaussian noise, normal noise, flips, uniform and clustered outliers).
//
// Random numbers: std::mt19937_64 is specified bit-exactly by the standard, but the std::
// distributions are not; Random below derives its doubles from the 53 high bits and its normals
// from Box-Muller so a seed gives the same cloud with every standard library.
//
// Every shape models the "reference surface" concept used by metrics.h:
//   Closest       closest(const Point_3&) const;   // closest surface point and true normal there
//   double        distance(const Point_3&) const;
//   Vector_3      normal(const Point_3&) const;     // true unit normal at the closest point
//   Point_with_normal_vector sample(std::size_t n, Random&) const;  // uniform by area
//   double        area() const;
//   CGAL::Bbox_3  bbox() const;
#ifndef ICON_TEST_SUPPORT_SHAPES_H
#define ICON_TEST_SUPPORT_SHAPES_H

#include <CGAL/Bbox_3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <random>
#include <stdexcept>
#include <unordered_map>
#include <utility>
#include <vector>

namespace ICon_test {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using FT = Kernel::FT;
using Point_3 = Kernel::Point_3;
using Vector_3 = Kernel::Vector_3;
using Point_with_normal = std::pair<Point_3, Vector_3>;
using Point_with_normal_vector = std::vector<Point_with_normal>;

constexpr double pi = 3.14159265358979323846;

/// Closest point on a reference surface and the true unit normal there.
struct Closest {
  Point_3 point;
  Vector_3 normal;
};

// ---------------------------------------------------------------------------------------------
// Random numbers, identical across standard libraries.

/// Seeded generator: std::mt19937_64 (bit-exact by the standard) plus our own distributions.
class Random {
 public:
  /// \param seed any 64-bit value; equal seeds give equal sequences everywhere.
  explicit Random(std::uint64_t seed = 1) : engine_(seed) {}

  std::uint64_t next() { return engine_(); }

  /// Uniform double in [0, 1) from the 53 high bits of one draw.
  double uniform() { return double(engine_() >> 11) * (1.0 / 9007199254740992.0); }

  /// Uniform double in [a, b).
  double uniform(double a, double b) { return a + (b - a) * uniform(); }

  /// Uniform index in [0, n); n > 0. (Multiply-shift; the bias is < n / 2^53, irrelevant here.)
  std::size_t index(std::size_t n) {
    std::size_t i = std::size_t(uniform() * double(n));
    return i < n ? i : n - 1;
  }

  /// Standard normal N(0, 1) by Box-Muller; the second variate of each pair is cached.
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - uniform();  // (0, 1]: log is finite
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * pi * u2);
    has_spare_ = true;
    return r * std::cos(2.0 * pi * u2);
  }

  /// N(mean, sigma).
  double normal(double mean, double sigma) { return mean + sigma * normal(); }

  /// Uniform random unit vector (normalised Gaussian triple).
  Vector_3 unit_vector() {
    for (;;) {
      const double x = normal(), y = normal(), z = normal();
      const double l = std::sqrt(x * x + y * y + z * z);
      if (l > 1e-12) return Vector_3(x / l, y / l, z / l);
    }
  }

  /// Uniform point in the ball of radius r around c (rejection in the cube).
  Point_3 in_ball(const Point_3& c, double r) {
    for (;;) {
      const double x = uniform(-1, 1), y = uniform(-1, 1), z = uniform(-1, 1);
      if (x * x + y * y + z * z <= 1.0) return Point_3(c.x() + r * x, c.y() + r * y, c.z() + r * z);
    }
  }

 private:
  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// ---------------------------------------------------------------------------------------------
// Small vector helpers.

namespace detail {

inline double norm(const Vector_3& v) {
  return std::sqrt(v.squared_length());
}

inline Vector_3 normalized(const Vector_3& v) {
  const double l = norm(v);
  return l > 0 ? v / l : Vector_3(0, 0, 0);
}

/// Some unit vector orthogonal to the unit vector n.
inline Vector_3 any_orthogonal(const Vector_3& n) {
  const Vector_3 a = std::abs(n.x()) < 0.9 ? Vector_3(1, 0, 0) : Vector_3(0, 1, 0);
  return normalized(CGAL::cross_product(n, a));
}

inline double clamp(double x, double lo, double hi) {
  return x < lo ? lo : (x > hi ? hi : x);
}

inline const Point_3& point_of(const Point_3& p) {
  return p;
}
inline const Point_3& point_of(const Point_with_normal& p) {
  return p.first;
}
inline Point_3& point_of(Point_3& p) {
  return p;
}
inline Point_3& point_of(Point_with_normal& p) {
  return p.first;
}

inline CGAL::Bbox_3 bbox_of(const Point_3& p) {
  return p.bbox();
}

/// Bounding box of a disk (centre c, unit normal a, radius r).
inline CGAL::Bbox_3 disk_bbox(const Point_3& c, const Vector_3& a, double r) {
  const double ex = r * std::sqrt(std::max(0.0, 1.0 - a.x() * a.x()));
  const double ey = r * std::sqrt(std::max(0.0, 1.0 - a.y() * a.y()));
  const double ez = r * std::sqrt(std::max(0.0, 1.0 - a.z() * a.z()));
  return CGAL::Bbox_3(c.x() - ex, c.y() - ey, c.z() - ez, c.x() + ex, c.y() + ey, c.z() + ez);
}

inline double diagonal(const CGAL::Bbox_3& b) {
  const double dx = b.xmax() - b.xmin(), dy = b.ymax() - b.ymin(), dz = b.zmax() - b.zmin();
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

/// Hash grid over a point set for fixed-radius "is any point within r" queries (r <= cell size).
/// Hashing (not a dense array) keeps far outliers from blowing up memory.
class Point_grid {
 public:
  /// \param points the indexed points (copied: the grid never refers to the caller's vector)
  /// \param cell cell edge length, > 0; queries must use radius <= cell
  Point_grid(const std::vector<Point_3>& points, double cell) : points_(points), cell_(cell) {
    cells_.reserve(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) cells_[key(cell_of(points[i]))].push_back(i);
  }

  /// True if some indexed point lies within distance r (<= cell) of q.
  bool any_within(const Point_3& q, double r) const { return nearest_within(q, r) >= 0; }

  /// Squared distance to the nearest indexed point if it is within r (<= cell), else -1.
  double nearest_within(const Point_3& q, double r) const {
    const std::array<long long, 3> c = cell_of(q);
    const double r2 = r * r;
    double best = -1;
    for (long long dx = -1; dx <= 1; ++dx)
      for (long long dy = -1; dy <= 1; ++dy)
        for (long long dz = -1; dz <= 1; ++dz) {
          auto it = cells_.find(key({c[0] + dx, c[1] + dy, c[2] + dz}));
          if (it == cells_.end()) continue;
          for (std::size_t i : it->second) {
            const double d2 = CGAL::squared_distance(q, points_[i]);
            if (d2 <= r2 && (best < 0 || d2 < best)) best = d2;
          }
        }
    return best;
  }

 private:
  std::array<long long, 3> cell_of(const Point_3& p) const {
    return {(long long)std::floor(p.x() / cell_), (long long)std::floor(p.y() / cell_),
            (long long)std::floor(p.z() / cell_)};
  }
  static std::uint64_t key(const std::array<long long, 3>& c) {
    // 21 bits per axis is plenty for test clouds (2M cells per axis).
    const std::uint64_t m = (1ull << 21) - 1;
    return (std::uint64_t(c[0]) & m) | ((std::uint64_t(c[1]) & m) << 21) | ((std::uint64_t(c[2]) & m) << 42);
  }

  std::vector<Point_3> points_;  // a copy: a grid built on a temporary stays valid
  double cell_;
  std::unordered_map<std::uint64_t, std::vector<std::size_t>> cells_;
};

}  // namespace detail

// ---------------------------------------------------------------------------------------------
// Shapes.

/// Rectangle centred at `center`, spanned by the orthonormal axes e1, e2 with half extents
/// (half_u, half_v); normal e1 x e2. An open surface: distance is to the rectangle itself.
struct Plane_patch {
  Point_3 center = Point_3(0, 0, 0);
  Vector_3 e1 = Vector_3(1, 0, 0);
  Vector_3 e2 = Vector_3(0, 1, 0);
  double half_u = 0.5;
  double half_v = 0.5;

  Plane_patch() = default;
  /// Patch from explicit orthonormal axes (not checked; e1 and e2 are normalised).
  Plane_patch(const Point_3& c, const Vector_3& u, const Vector_3& v, double hu, double hv)
      : center(c), e1(detail::normalized(u)), e2(detail::normalized(v)), half_u(hu), half_v(hv) {}
  /// Square patch of side 2*half with the given normal (in-plane axes chosen arbitrarily).
  static Plane_patch with_normal(const Point_3& c, const Vector_3& n, double half) {
    const Vector_3 nn = detail::normalized(n);
    const Vector_3 u = detail::any_orthogonal(nn);
    return Plane_patch(c, u, CGAL::cross_product(nn, u), half, half);
  }

  Vector_3 unit_normal() const { return detail::normalized(CGAL::cross_product(e1, e2)); }
  double area() const { return 4.0 * half_u * half_v; }

  Closest closest(const Point_3& p) const {
    const Vector_3 d = p - center;
    const double s = detail::clamp(d * e1, -half_u, half_u);
    const double t = detail::clamp(d * e2, -half_v, half_v);
    return {center + s * e1 + t * e2, unit_normal()};
  }
  double distance(const Point_3& p) const { return std::sqrt(CGAL::squared_distance(p, closest(p).point)); }
  Vector_3 normal(const Point_3&) const { return unit_normal(); }
  /// Signed distance to the supporting plane (positive on the normal side).
  double signed_plane_distance(const Point_3& p) const { return (p - center) * unit_normal(); }

  Point_with_normal_vector sample(std::size_t n, Random& rng) const {
    Point_with_normal_vector out;
    out.reserve(n);
    const Vector_3 nn = unit_normal();
    for (std::size_t i = 0; i < n; ++i) {
      const double s = rng.uniform(-half_u, half_u), t = rng.uniform(-half_v, half_v);
      out.emplace_back(center + s * e1 + t * e2, nn);
    }
    return out;
  }

  CGAL::Bbox_3 bbox() const {
    CGAL::Bbox_3 b;
    for (int i = -1; i <= 1; i += 2)
      for (int j = -1; j <= 1; j += 2) b += (center + (i * half_u) * e1 + (j * half_v) * e2).bbox();
    return b;
  }
};

/// Sphere; outward normals.
struct Sphere {
  Point_3 center = Point_3(0, 0, 0);
  double radius = 1.0;

  Sphere() = default;
  Sphere(const Point_3& c, double r) : center(c), radius(r) {}

  double area() const { return 4.0 * pi * radius * radius; }
  Closest closest(const Point_3& p) const {
    Vector_3 d = detail::normalized(p - center);
    if (d == Vector_3(0, 0, 0)) d = Vector_3(0, 0, 1);  // the centre: every surface point is closest
    return {center + radius * d, d};
  }
  double distance(const Point_3& p) const { return std::abs(detail::norm(p - center) - radius); }
  Vector_3 normal(const Point_3& p) const { return closest(p).normal; }
  /// Signed distance, positive outside.
  double signed_distance(const Point_3& p) const { return detail::norm(p - center) - radius; }

  Point_with_normal_vector sample(std::size_t n, Random& rng) const {
    Point_with_normal_vector out;
    out.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      const Vector_3 d = rng.unit_vector();
      out.emplace_back(center + radius * d, d);
    }
    return out;
  }
  CGAL::Bbox_3 bbox() const {
    return CGAL::Bbox_3(center.x() - radius, center.y() - radius, center.z() - radius, center.x() + radius,
                        center.y() + radius, center.z() + radius);
  }
};

/// Circular cylinder from `base` along the unit `axis` over `height`, radius `radius`.
/// capped == false: open tube (lateral surface only, two boundary circles; normals radial).
/// capped == true: closed surface of the solid cylinder (lateral + two disks; outward normals,
/// -axis on the base disk, +axis on the top disk).
struct Cylinder {
  Point_3 base = Point_3(0, 0, -0.5);
  Vector_3 axis = Vector_3(0, 0, 1);
  double radius = 0.5;
  double height = 1.0;
  bool capped = false;

  Cylinder() = default;
  Cylinder(const Point_3& b, const Vector_3& a, double r, double h, bool caps)
      : base(b), axis(detail::normalized(a)), radius(r), height(h), capped(caps) {}

  double lateral_area() const { return 2.0 * pi * radius * height; }
  double cap_area() const { return pi * radius * radius; }
  double area() const { return lateral_area() + (capped ? 2.0 * cap_area() : 0.0); }

  Closest closest(const Point_3& p) const {
    const Vector_3 d = p - base;
    const double t = d * axis;
    const Vector_3 radial = d - t * axis;
    const double rho = detail::norm(radial);
    const Vector_3 u = rho > 0 ? radial / rho : detail::any_orthogonal(axis);
    const Closest lateral{base + detail::clamp(t, 0.0, height) * axis + radius * u, u};
    if (!capped) return lateral;
    double best = CGAL::squared_distance(p, lateral.point);
    Closest result = lateral;
    const double rc = std::min(rho, radius);
    for (int k = 0; k < 2; ++k) {
      const double tk = k == 0 ? 0.0 : height;
      const Closest cap{base + tk * axis + rc * u, k == 0 ? -axis : axis};
      const double d2 = CGAL::squared_distance(p, cap.point);
      if (d2 < best) {
        best = d2;
        result = cap;
      }
    }
    return result;
  }
  double distance(const Point_3& p) const { return std::sqrt(CGAL::squared_distance(p, closest(p).point)); }
  Vector_3 normal(const Point_3& p) const { return closest(p).normal; }

  Point_with_normal_vector sample(std::size_t n, Random& rng) const {
    Point_with_normal_vector out;
    out.reserve(n);
    const Vector_3 e1 = detail::any_orthogonal(axis), e2 = CGAL::cross_product(axis, e1);
    const double a = area(), lat = lateral_area() / a;
    for (std::size_t i = 0; i < n; ++i) {
      const double which = rng.uniform();
      const double phi = rng.uniform(0, 2 * pi);
      const Vector_3 u = std::cos(phi) * e1 + std::sin(phi) * e2;
      if (which < lat) {
        out.emplace_back(base + rng.uniform(0, height) * axis + radius * u, u);
      } else {
        const double r = radius * std::sqrt(rng.uniform());  // uniform on the disk
        const bool top = which >= lat + 0.5 * (1.0 - lat);
        out.emplace_back(base + (top ? height : 0.0) * axis + r * u, top ? axis : -axis);
      }
    }
    return out;
  }
  CGAL::Bbox_3 bbox() const {
    return detail::disk_bbox(base, axis, radius) + detail::disk_bbox(base + height * axis, axis, radius);
  }
};

/// Torus around `center` with unit `axis`, major radius R (centre to tube centre) and minor radius r
/// (tube), r < R; outward normals.
struct Torus {
  Point_3 center = Point_3(0, 0, 0);
  Vector_3 axis = Vector_3(0, 0, 1);
  double major_radius = 1.0;
  double minor_radius = 0.3;

  Torus() = default;
  Torus(const Point_3& c, const Vector_3& a, double R, double r)
      : center(c), axis(detail::normalized(a)), major_radius(R), minor_radius(r) {}

  double area() const { return 4.0 * pi * pi * major_radius * minor_radius; }

  Closest closest(const Point_3& p) const {
    const Vector_3 d = p - center;
    const Vector_3 in_plane = d - (d * axis) * axis;
    Vector_3 u = detail::normalized(in_plane);
    if (u == Vector_3(0, 0, 0))
      u = detail::any_orthogonal(axis);           // on the axis: every tube circle point is equidistant
    const Point_3 c = center + major_radius * u;  // closest point of the core circle
    Vector_3 n = detail::normalized(p - c);
    if (n == Vector_3(0, 0, 0)) n = u;
    return {c + minor_radius * n, n};
  }
  double distance(const Point_3& p) const { return std::sqrt(CGAL::squared_distance(p, closest(p).point)); }
  Vector_3 normal(const Point_3& p) const { return closest(p).normal; }

  Point_with_normal_vector sample(std::size_t n, Random& rng) const {
    Point_with_normal_vector out;
    out.reserve(n);
    const Vector_3 e1 = detail::any_orthogonal(axis), e2 = CGAL::cross_product(axis, e1);
    const double R = major_radius, r = minor_radius;
    while (out.size() < n) {
      const double phi = rng.uniform(0, 2 * pi), theta = rng.uniform(0, 2 * pi);
      // The area element is proportional to R + r cos(theta): rejection makes it uniform.
      if (rng.uniform() * (R + r) > R + r * std::cos(theta)) continue;
      const Vector_3 u = std::cos(phi) * e1 + std::sin(phi) * e2;
      const Vector_3 nn = std::cos(theta) * u + std::sin(theta) * axis;
      out.emplace_back(center + R * u + r * nn, nn);
    }
    return out;
  }
  CGAL::Bbox_3 bbox() const {
    const CGAL::Bbox_3 ring = detail::disk_bbox(center, axis, major_radius + minor_radius);
    const double r = minor_radius;
    const double ex = r * std::abs(axis.x()), ey = r * std::abs(axis.y()), ez = r * std::abs(axis.z());
    return CGAL::Bbox_3(ring.xmin() - ex, ring.ymin() - ey, ring.zmin() - ez, ring.xmax() + ex, ring.ymax() + ey,
                        ring.zmax() + ez);
  }
};

/// Two parallel rectangles a distance `gap` apart, centred on `mid` (the mid-plane patch), each with
/// the mid patch's extent; normals point away from each other (outward of the thin slab): the sheet
/// at +gap/2 along the mid patch's normal has that normal, the other its opposite. Open (no rim).
struct Parallel_sheets {
  Plane_patch mid;
  double gap = 0.05;

  Parallel_sheets() = default;
  Parallel_sheets(const Plane_patch& m, double g) : mid(m), gap(g) {}

  Plane_patch sheet(int k) const  // k = 0: +normal side, k = 1: -normal side (axes swapped to flip)
  {
    const Vector_3 n = mid.unit_normal();
    if (k == 0) return Plane_patch(mid.center + (0.5 * gap) * n, mid.e1, mid.e2, mid.half_u, mid.half_v);
    return Plane_patch(mid.center - (0.5 * gap) * n, mid.e2, mid.e1, mid.half_v, mid.half_u);
  }
  double area() const { return 2.0 * mid.area(); }
  Closest closest(const Point_3& p) const {
    const Closest a = sheet(0).closest(p), b = sheet(1).closest(p);
    return CGAL::squared_distance(p, a.point) <= CGAL::squared_distance(p, b.point) ? a : b;
  }
  double distance(const Point_3& p) const { return std::sqrt(CGAL::squared_distance(p, closest(p).point)); }
  Vector_3 normal(const Point_3& p) const { return closest(p).normal; }
  /// Half of the points on each sheet (n odd: the extra one on sheet 0), sheet 0 first.
  Point_with_normal_vector sample(std::size_t n, Random& rng) const {
    Point_with_normal_vector out = sheet(0).sample(n - n / 2, rng);
    const Point_with_normal_vector b = sheet(1).sample(n / 2, rng);
    out.insert(out.end(), b.begin(), b.end());
    return out;
  }
  CGAL::Bbox_3 bbox() const { return sheet(0).bbox() + sheet(1).bbox(); }
};

/// Closed axis-aligned box surface [lo, hi]; outward face normals. `thin_plate()` builds a plate.
struct Box {
  Point_3 lo = Point_3(-0.5, -0.5, -0.5);
  Point_3 hi = Point_3(0.5, 0.5, 0.5);

  Box() = default;
  Box(const Point_3& l, const Point_3& h) : lo(l), hi(h) {}

  double extent(int i) const { return hi[i] - lo[i]; }
  double face_area(int axis) const { return extent((axis + 1) % 3) * extent((axis + 2) % 3); }
  double area() const { return 2.0 * (face_area(0) + face_area(1) + face_area(2)); }

  /// Closest surface point; the normal is the normal of the face it lies on (at edges and corners
  /// the face whose plane is farthest from p among the violated ones, so it stays a face normal).
  Closest closest(const Point_3& p) const {
    std::array<double, 3> c{p.x(), p.y(), p.z()};
    int best_axis = -1, best_side = 0;
    double best_excess = 0;
    for (int i = 0; i < 3; ++i) {
      if (p[i] < lo[i] && lo[i] - p[i] > best_excess) {
        best_excess = lo[i] - p[i];
        best_axis = i;
        best_side = -1;
      }
      if (p[i] > hi[i] && p[i] - hi[i] > best_excess) {
        best_excess = p[i] - hi[i];
        best_axis = i;
        best_side = +1;
      }
      c[i] = detail::clamp(p[i], lo[i], hi[i]);
    }
    if (best_axis < 0) {  // inside or on the surface: project onto the nearest face
      double best = std::numeric_limits<double>::infinity();
      for (int i = 0; i < 3; ++i) {
        if (p[i] - lo[i] < best) {
          best = p[i] - lo[i];
          best_axis = i;
          best_side = -1;
        }
        if (hi[i] - p[i] < best) {
          best = hi[i] - p[i];
          best_axis = i;
          best_side = +1;
        }
      }
      c[best_axis] = best_side < 0 ? lo[best_axis] : hi[best_axis];
    }
    std::array<double, 3> n{0, 0, 0};
    n[best_axis] = best_side;
    return {Point_3(c[0], c[1], c[2]), Vector_3(n[0], n[1], n[2])};
  }
  double distance(const Point_3& p) const { return std::sqrt(CGAL::squared_distance(p, closest(p).point)); }
  Vector_3 normal(const Point_3& p) const { return closest(p).normal; }

  Point_with_normal_vector sample(std::size_t n, Random& rng) const {
    Point_with_normal_vector out;
    out.reserve(n);
    const double a = area();
    for (std::size_t k = 0; k < n; ++k) {
      double w = rng.uniform() * a;
      int face = 0;  // 0..5: axis = face / 2, side = face % 2 (0: lo, 1: hi)
      for (; face < 5; ++face) {
        if (w < face_area(face / 2)) break;
        w -= face_area(face / 2);
      }
      const int ax = face / 2;
      std::array<double, 3> c, nn{0, 0, 0};
      for (int i = 0; i < 3; ++i) c[i] = rng.uniform(lo[i], hi[i]);
      c[ax] = face % 2 ? hi[ax] : lo[ax];
      nn[ax] = face % 2 ? 1.0 : -1.0;
      out.emplace_back(Point_3(c[0], c[1], c[2]), Vector_3(nn[0], nn[1], nn[2]));
    }
    return out;
  }
  CGAL::Bbox_3 bbox() const { return CGAL::Bbox_3(lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z()); }
};

/// A thin closed plate: box of size (size_x, size_y, thickness) centred at c, thin along z.
inline Box thin_plate(const Point_3& c = Point_3(0, 0, 0), double size_x = 1.0, double size_y = 1.0,
                      double thickness = 0.02) {
  return Box(Point_3(c.x() - 0.5 * size_x, c.y() - 0.5 * size_y, c.z() - 0.5 * thickness),
             Point_3(c.x() + 0.5 * size_x, c.y() + 0.5 * size_y, c.z() + 0.5 * thickness));
}

// ---------------------------------------------------------------------------------------------
// Sampling front end and analytic error helpers.

/// n points uniform by area on `shape` with exact outward normals, from `seed`.
template <class Shape>
Point_with_normal_vector sample_shape(const Shape& shape, std::size_t n, std::uint64_t seed = 1) {
  Random rng(seed);
  return shape.sample(n, rng);
}

/// Bounding-box diagonal of any reference surface (shape or mesh reference).
template <class Shape>
double bbox_diagonal(const Shape& shape) {
  return detail::diagonal(shape.bbox());
}

/// Exact distances of the points to the shape.
template <class Shape, class Pt>
std::vector<double> analytic_distances(const Shape& shape, const std::vector<Pt>& points) {
  std::vector<double> d;
  d.reserve(points.size());
  for (const Pt& p : points) d.push_back(shape.distance(detail::point_of(p)));
  return d;
}

/// Largest unoriented normal angle error (degrees) against the shape's true normals, and whether
/// every normal is oriented like the truth (n . n_true > 0).
template <class Shape>
std::pair<double, bool> analytic_max_normal_error(const Shape& shape, const Point_with_normal_vector& pwn) {
  double worst = 0;
  bool oriented = true;
  for (const Point_with_normal& p : pwn) {
    const double c = detail::normalized(p.second) * shape.normal(p.first);
    worst = std::max(worst, std::acos(detail::clamp(std::abs(c), 0.0, 1.0)) * 180.0 / pi);
    oriented = oriented && c > 0;
  }
  return {worst, oriented};
}

// ---------------------------------------------------------------------------------------------
// Corruption helpers. Clouds are std::vector<Point_with_normal> or std::vector<Point_3>.

/// Bounding box of a cloud.
template <class Pt>
CGAL::Bbox_3 cloud_bbox(const std::vector<Pt>& points) {
  CGAL::Bbox_3 b;
  for (const Pt& p : points) b += detail::point_of(p).bbox();
  return b;
}

/// Bounding-box diagonal of a cloud (0 if empty).
template <class Pt>
double cloud_diagonal(const std::vector<Pt>& points) {
  return points.empty() ? 0.0 : detail::diagonal(cloud_bbox(points));
}

/// Adds isotropic Gaussian noise of standard deviation `sigma` (absolute, per coordinate) to every
/// position; normals are left exact.
template <class Pt>
void add_gaussian_noise(std::vector<Pt>& points, double sigma, std::uint64_t seed = 2) {
  Random rng(seed);
  for (Pt& p : points) {
    Point_3& q = detail::point_of(p);
    const double x = rng.normal(), y = rng.normal(), z = rng.normal();
    q = Point_3(q.x() + sigma * x, q.y() + sigma * y, q.z() + sigma * z);
  }
}

/// Same, with sigma = fraction * (bbox diagonal of the cloud before noise). Returns that sigma.
template <class Pt>
double add_gaussian_noise_relative(std::vector<Pt>& points, double fraction, std::uint64_t seed = 2) {
  const double sigma = fraction * cloud_diagonal(points);
  add_gaussian_noise(points, sigma, seed);
  return sigma;
}

/// Perturbs each normal by roughly `sigma_degrees` (Gaussian tangent offset, renormalised).
inline void add_normal_noise(Point_with_normal_vector& points, double sigma_degrees, std::uint64_t seed = 3) {
  Random rng(seed);
  const double s = sigma_degrees * pi / 180.0;
  for (Point_with_normal& p : points) {
    const Vector_3 n = detail::normalized(p.second);
    const Vector_3 t1 = detail::any_orthogonal(n), t2 = CGAL::cross_product(n, t1);
    const double a = rng.normal(0, s), b = rng.normal(0, s);
    p.second = detail::normalized(n + std::tan(a) * t1 + std::tan(b) * t2);
  }
}

/// Flips a random subset (each point with probability `fraction`) of the normals. Returns the
/// flipped indices, increasing.
inline std::vector<std::size_t> flip_normals(Point_with_normal_vector& points, double fraction,
                                             std::uint64_t seed = 4) {
  Random rng(seed);
  std::vector<std::size_t> flipped;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (rng.uniform() < fraction) {
      points[i].second = -points[i].second;
      flipped.push_back(i);
    }
  return flipped;
}

namespace detail {

inline Point_with_normal make_outlier(const Point_3& p, Random& rng, const Point_with_normal*) {
  return {p, rng.unit_vector()};
}
inline Point_3 make_outlier(const Point_3& p, Random&, const Point_3*) {
  return p;
}

/// Draws points with `draw()` until `count` of them lie at least `min_distance` from every point
/// of `reference` (0: no check) and returns them.
template <class Pt, class Draw>
std::vector<Point_3> draw_far_points(const std::vector<Pt>& reference, std::size_t count, double min_distance,
                                     Draw draw) {
  std::vector<Point_3> original;
  original.reserve(reference.size());
  for (const Pt& p : reference) original.push_back(point_of(p));
  const bool check = min_distance > 0 && !original.empty();
  const Point_grid grid(original, check ? min_distance : 1.0);
  const std::size_t max_attempts = 1000 * (count + 1);
  std::size_t attempts = 0;
  std::vector<Point_3> out;
  while (out.size() < count) {
    if (++attempts > max_attempts) throw std::runtime_error("ICon_test: cannot place outliers that far from the cloud");
    const Point_3 q = draw();
    if (check && grid.any_within(q, min_distance)) continue;
    out.push_back(q);
  }
  return out;
}

inline CGAL::Bbox_3 enlarged(const CGAL::Bbox_3& b, double enlarge) {
  const double m = enlarge * diagonal(b);
  return CGAL::Bbox_3(b.xmin() - m, b.ymin() - m, b.zmin() - m, b.xmax() + m, b.ymax() + m, b.zmax() + m);
}

}  // namespace detail

/// Appends `count` outliers uniform in the cloud's bbox enlarged by `enlarge` * diagonal on every
/// side, rejecting candidates closer than `min_distance_fraction` * diagonal to any point of the
/// input cloud (so that they really are outliers; 0 disables the check). Outliers get random unit
/// normals (Point_with_normal clouds). Bbox and diagonal are those of the cloud as passed.
/// Returns the index of the first outlier (= the old size): outliers are [ret, size()).
/// Throws std::runtime_error if the rejection cannot place them.
template <class Pt>
std::size_t add_uniform_outliers(std::vector<Pt>& points, std::size_t count, std::uint64_t seed = 5,
                                 double enlarge = 0.1, double min_distance_fraction = 0.02) {
  const std::size_t first = points.size();
  if (points.empty() || count == 0) return first;
  Random rng(seed);
  const CGAL::Bbox_3 b0 = cloud_bbox(points);
  const CGAL::Bbox_3 b = detail::enlarged(b0, enlarge);
  const std::vector<Point_3> far =
      detail::draw_far_points(points, count, min_distance_fraction * detail::diagonal(b0), [&] {
        const double x = rng.uniform(b.xmin(), b.xmax()), y = rng.uniform(b.ymin(), b.ymax());
        return Point_3(x, y, rng.uniform(b.zmin(), b.zmax()));
      });
  for (const Point_3& q : far) points.push_back(detail::make_outlier(q, rng, static_cast<const Pt*>(nullptr)));
  return first;
}

/// Appends `n_clusters` clusters of `per_cluster` outliers, each uniform in a ball of radius
/// `cluster_radius_fraction` * diagonal around a centre uniform in the enlarged bbox (see
/// add_uniform_outliers); centres are rejected unless the whole ball is at least
/// `min_distance_fraction` * diagonal from the input cloud. Bbox and diagonal are those of the
/// cloud as passed (including any outliers added before). Returns the index of the first outlier.
template <class Pt>
std::size_t add_clustered_outliers(std::vector<Pt>& points, std::size_t n_clusters, std::size_t per_cluster,
                                   std::uint64_t seed = 6, double cluster_radius_fraction = 0.01, double enlarge = 0.1,
                                   double min_distance_fraction = 0.02) {
  const std::size_t first = points.size();
  if (points.empty() || n_clusters == 0 || per_cluster == 0) return first;
  Random rng(seed);
  const CGAL::Bbox_3 b0 = cloud_bbox(points);
  const double diag = detail::diagonal(b0), radius = cluster_radius_fraction * diag;
  const CGAL::Bbox_3 b = detail::enlarged(b0, enlarge);
  const std::vector<Point_3> centres =
      detail::draw_far_points(points, n_clusters, min_distance_fraction * diag + radius, [&] {
        const double x = rng.uniform(b.xmin(), b.xmax()), y = rng.uniform(b.ymin(), b.ymax());
        return Point_3(x, y, rng.uniform(b.zmin(), b.zmax()));
      });
  for (const Point_3& c : centres)
    for (std::size_t k = 0; k < per_cluster; ++k)
      points.push_back(detail::make_outlier(rng.in_ball(c, radius), rng, static_cast<const Pt*>(nullptr)));
  return first;
}

}  // namespace ICon_test

#endif  // ICON_TEST_SUPPORT_SHAPES_H
