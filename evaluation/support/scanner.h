// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Test-only triangle-mesh utilities and a simulated range scanner.
//
// * Mesh builders (icosphere, box, torus, from a triangle soup), area-uniform mesh sampling, and
//   load_development_mesh() for CGAL's data set (ICON_DATA_DIR, optional at run time).
// * scan(): pinhole cameras on a sphere of viewpoints around the object cast a regular grid of rays
//   each; the first hit only is kept (occlusion leaves holes), grazing hits are dropped, depth noise
//   is added along the ray, then uniform and clustered outliers. Rays are cast in parallel (TBB when
//   CGAL_LINKED_WITH_TBB), but every random number is drawn sequentially in ray order afterwards, so
//   a seed gives the same scan whatever the number of threads.
#ifndef ICON_TEST_SUPPORT_SCANNER_H
#define ICON_TEST_SUPPORT_SCANNER_H

#include "support/shapes.h"

#include <CGAL/AABB_face_graph_triangle_primitive.h>
// CGAL 6.0 renamed AABB_traits to AABB_traits_3 (the old header is deprecated there).
#include <CGAL/version.h>
#if CGAL_VERSION_NR >= 1060000000
#include <CGAL/AABB_traits_3.h>
#else
#include <CGAL/AABB_traits.h>
#endif
#include <CGAL/AABB_tree.h>
#include <CGAL/Polygon_mesh_processing/bbox.h>
#include <CGAL/Polygon_mesh_processing/compute_normal.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/IO/polygon_mesh_io.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/triangulate_faces.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/helpers.h>

#ifdef CGAL_LINKED_WITH_TBB
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#endif

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <map>
#include <optional>
#include <variant>
#include <string>
#include <vector>

namespace ICon_test {

using Surface_mesh = CGAL::Surface_mesh<Point_3>;
using Face_index = Surface_mesh::Face_index;
using Mesh_primitive = CGAL::AABB_face_graph_triangle_primitive<Surface_mesh>;
#if CGAL_VERSION_NR >= 1060000000
using Mesh_aabb_traits = CGAL::AABB_traits_3<Kernel, Mesh_primitive>;
#else
using Mesh_aabb_traits = CGAL::AABB_traits<Kernel, Mesh_primitive>;
#endif
using Mesh_aabb_tree = CGAL::AABB_tree<Mesh_aabb_traits>;

// ---------------------------------------------------------------------------------------------
// Mesh builders.

/// Surface mesh from a triangle soup (triangles as vertex indices, counter-clockwise seen from the
/// outside for outward normals). Faces the halfedge structure rejects (non-manifold) are skipped.
inline Surface_mesh mesh_from_triangles(const std::vector<Point_3>& points,
                                        const std::vector<std::array<std::size_t, 3>>& triangles) {
  Surface_mesh m;
  std::vector<Surface_mesh::Vertex_index> v;
  v.reserve(points.size());
  for (const Point_3& p : points) v.push_back(m.add_vertex(p));
  for (const auto& t : triangles) m.add_face(v[t[0]], v[t[1]], v[t[2]]);
  return m;
}

/// Icosphere: a regular icosahedron subdivided `subdivisions` times (20 * 4^s faces; default 3 gives
/// 1280), vertices projected on the sphere. Closed, outward oriented.
inline Surface_mesh make_sphere_mesh(const Point_3& center = Point_3(0, 0, 0), double radius = 1.0,
                                     unsigned subdivisions = 3) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Vector_3> v = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                             {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  std::vector<std::array<std::size_t, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                               {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                               {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                               {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (Vector_3& x : v) x = detail::normalized(x);
  for (unsigned s = 0; s < subdivisions; ++s) {
    std::map<std::pair<std::size_t, std::size_t>, std::size_t> mid;
    auto midpoint = [&](std::size_t a, std::size_t b) {
      const auto key = std::make_pair(std::min(a, b), std::max(a, b));
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back(detail::normalized(v[a] + v[b]));
      mid.emplace(key, v.size() - 1);
      return v.size() - 1;
    };
    std::vector<std::array<std::size_t, 3>> g;
    g.reserve(4 * f.size());
    for (const auto& tri : f) {
      const std::size_t a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]), c = midpoint(tri[2], tri[0]);
      g.push_back({tri[0], a, c});
      g.push_back({tri[1], b, a});
      g.push_back({tri[2], c, b});
      g.push_back({a, b, c});
    }
    f.swap(g);
  }
  std::vector<Point_3> p;
  p.reserve(v.size());
  for (const Vector_3& x : v) p.push_back(center + radius * x);
  return mesh_from_triangles(p, f);
}

/// Closed axis-aligned box [lo, hi] as 12 triangles, outward oriented.
inline Surface_mesh make_box_mesh(const Point_3& lo = Point_3(-0.5, -0.5, -0.5),
                                  const Point_3& hi = Point_3(0.5, 0.5, 0.5)) {
  std::vector<Point_3> p;
  for (int i = 0; i < 8; ++i)  // bit 0: x, bit 1: y, bit 2: z
    p.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  const std::vector<std::array<std::size_t, 3>> f = {{0, 2, 3}, {0, 3, 1},   // z = lo
                                                     {4, 5, 7}, {4, 7, 6},   // z = hi
                                                     {0, 1, 5}, {0, 5, 4},   // y = lo
                                                     {2, 6, 7}, {2, 7, 3},   // y = hi
                                                     {0, 4, 6}, {0, 6, 2},   // x = lo
                                                     {1, 3, 7}, {1, 7, 5}};  // x = hi
  return mesh_from_triangles(p, f);
}

/// Torus around the z axis through `center`, major radius R, minor radius r, as a closed outward
/// oriented grid of n_major x n_minor quads split in two triangles each.
inline Surface_mesh make_torus_mesh(const Point_3& center = Point_3(0, 0, 0), double R = 1.0, double r = 0.35,
                                    std::size_t n_major = 96, std::size_t n_minor = 32) {
  std::vector<Point_3> p;
  for (std::size_t i = 0; i < n_major; ++i)
    for (std::size_t j = 0; j < n_minor; ++j) {
      const double phi = 2 * pi * double(i) / double(n_major), theta = 2 * pi * double(j) / double(n_minor);
      const double w = R + r * std::cos(theta);
      p.emplace_back(center.x() + w * std::cos(phi), center.y() + w * std::sin(phi), center.z() + r * std::sin(theta));
    }
  std::vector<std::array<std::size_t, 3>> f;
  auto id = [&](std::size_t i, std::size_t j) { return (i % n_major) * n_minor + (j % n_minor); };
  for (std::size_t i = 0; i < n_major; ++i)
    for (std::size_t j = 0; j < n_minor; ++j) {
      // d/dphi x d/dtheta points outward for this parametrisation.
      f.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      f.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return mesh_from_triangles(p, f);
}

/// Total area of a triangle mesh.
inline double mesh_area(const Surface_mesh& m) {
  double a = 0;
  for (Face_index f : m.faces()) a += CGAL::Polygon_mesh_processing::face_area(f, m);
  return a;
}

/// Bounding-box diagonal of a mesh.
inline double mesh_diagonal(const Surface_mesh& m) {
  return detail::diagonal(CGAL::Polygon_mesh_processing::bbox(m));
}

/// Area-uniform random sampler of a triangle mesh (keeps a reference: the mesh must outlive it).
class Mesh_sampler {
 public:
  explicit Mesh_sampler(const Surface_mesh& m) : mesh_(m) {
    double acc = 0;
    for (Face_index f : m.faces()) {
      acc += CGAL::Polygon_mesh_processing::face_area(f, m);
      faces_.push_back(f);
      cdf_.push_back(acc);
      normals_.push_back(CGAL::Polygon_mesh_processing::compute_face_normal(f, m));
    }
  }

  /// n points uniform by area, each with its face's unit normal and (optional) face.
  Point_with_normal_vector sample(std::size_t n, Random& rng, std::vector<Face_index>* faces = nullptr) const {
    Point_with_normal_vector out;
    out.reserve(n);
    if (faces) faces->clear();
    if (cdf_.empty() || cdf_.back() <= 0) return out;
    for (std::size_t k = 0; k < n; ++k) {
      const double w = rng.uniform() * cdf_.back();
      std::size_t i = std::size_t(std::upper_bound(cdf_.begin(), cdf_.end(), w) - cdf_.begin());
      if (i >= cdf_.size()) i = cdf_.size() - 1;
      const auto h = mesh_.halfedge(faces_[i]);
      const Point_3& a = mesh_.point(mesh_.source(h));
      const Point_3& b = mesh_.point(mesh_.target(h));
      const Point_3& c = mesh_.point(mesh_.target(mesh_.next(h)));
      const double s = std::sqrt(rng.uniform()), t = rng.uniform();  // uniform on the triangle
      out.emplace_back(a + s * (1 - t) * (b - a) + s * t * (c - a), normals_[i]);
      if (faces) faces->push_back(faces_[i]);
    }
    return out;
  }

 private:
  const Surface_mesh& mesh_;
  std::vector<Face_index> faces_;
  std::vector<double> cdf_;
  std::vector<Vector_3> normals_;
};

/// n points uniform by area on the mesh with their face normals, from `seed`.
inline Point_with_normal_vector sample_mesh(const Surface_mesh& m, std::size_t n, std::uint64_t seed = 1) {
  Random rng(seed);
  return Mesh_sampler(m).sample(n, rng);
}

/// Loads ICON_DATA_DIR "/meshes/<name>.off" (e.g. "cow", "bear", "elk", "fandisk"), triangulated,
/// and reoriented outward when closed. nullopt when ICON_DATA_DIR is not defined, the file is
/// missing or it cannot be read: callers then WARN and skip.
inline std::optional<Surface_mesh> load_development_mesh(const std::string& name) {
#ifdef ICON_DATA_DIR
  const std::string path = std::string(ICON_DATA_DIR) + "/meshes/" + name + ".off";
  if (!std::ifstream(path)) return std::nullopt;
  Surface_mesh m;
  if (!CGAL::IO::read_polygon_mesh(path, m) || m.is_empty()) return std::nullopt;
  if (!CGAL::is_triangle_mesh(m)) CGAL::Polygon_mesh_processing::triangulate_faces(m);
  if (CGAL::is_closed(m) && !CGAL::Polygon_mesh_processing::is_outward_oriented(m))
    CGAL::Polygon_mesh_processing::reverse_face_orientations(m);
  return m;
#else
  (void)name;
  return std::nullopt;
#endif
}

// ---------------------------------------------------------------------------------------------
// Simulated scanner.

/// Scanner parameters. Lengths relative to the mesh's bbox diagonal `diag`.
struct Scanner_options {
  /// Number of viewpoints, spread on a Fibonacci sphere around the bbox centre (used when
  /// `viewpoints` is empty); a single viewpoint lies on the +x side.
  std::size_t n_viewpoints = 6;
  /// Explicit viewpoints (world coordinates); when non-empty they replace the Fibonacci sphere.
  std::vector<Point_3> viewpoints;
  /// Distance of the Fibonacci viewpoints from the bbox centre, in diagonals (>= 0.5 keeps them
  /// outside the bounding sphere).
  double distance = 1.5;
  /// Each view casts a regular grid of rays (square cells in the image plane) over the projection
  /// of the mesh's bbox: grid_resolution rays along its longer side, so at most grid_resolution^2
  /// rays per view.
  std::size_t grid_resolution = 128;
  /// Jitter every ray uniformly inside its grid cell (false: exact regular grid).
  bool jitter = false;
  /// Hits whose angle between the reversed ray and the face normal exceeds this (degrees) are
  /// dropped, like a real scanner's grazing-angle dropout.
  double max_incidence_degrees = 80.0;
  /// Depth noise: Gaussian displacement along the ray, sigma = depth_noise * diag.
  double depth_noise = 0.0;
  /// Uniform outliers: round(outlier_fraction * number of inlier hits), uniform in the bbox enlarged
  /// by outlier_bbox_enlarge * diag on each side, at least outlier_min_distance * diag from the mesh.
  double outlier_fraction = 0.0;
  double outlier_bbox_enlarge = 0.1;
  double outlier_min_distance = 0.02;
  /// Clustered outliers: n_clusters balls of cluster_size points, radius cluster_radius * diag,
  /// centres uniform in the enlarged bbox, every ball point at least outlier_min_distance * diag
  /// from the mesh.
  std::size_t n_clusters = 0;
  std::size_t cluster_size = 50;
  double cluster_radius = 0.01;
  /// Seed of every random choice (jitter, noise, outliers).
  std::uint64_t seed = 1;
};

/// Result of scan(). Inliers first (in viewpoint, then grid order), then uniform outliers, then
/// clustered outliers.
struct Scan {
  std::vector<Point_3> points;
  /// Inliers: the unit normal of the face hit (outward for a closed outward-oriented mesh, even for
  /// the rare back-facing hit). Outliers: a random unit vector.
  std::vector<Vector_3> normals;
  std::vector<bool> is_outlier;
  /// Index into `viewpoints` of the view that produced the point (outliers: a random view).
  std::vector<std::size_t> viewpoint;
  /// Face hit (inliers) or a default-constructed (invalid) index (outliers).
  std::vector<Face_index> face;
  std::vector<Point_3> viewpoints;
  std::size_t n_rays = 0;     ///< rays cast
  std::size_t n_missed = 0;   ///< rays that hit nothing
  std::size_t n_grazing = 0;  ///< first hits dropped as grazing
  std::size_t n_inliers = 0;  ///< hits kept
  double diagonal = 0;        ///< mesh bbox diagonal used for the relative parameters

  std::size_t size() const { return points.size(); }
  Point_with_normal_vector points_with_normals() const {
    Point_with_normal_vector out;
    out.reserve(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) out.emplace_back(points[i], normals[i]);
    return out;
  }
  std::vector<Point_3> inlier_points() const {
    std::vector<Point_3> out;
    for (std::size_t i = 0; i < points.size(); ++i)
      if (!is_outlier[i]) out.push_back(points[i]);
    return out;
  }
};

/// Viewpoints on a Fibonacci sphere of radius `radius` around `center` (n >= 1).
inline std::vector<Point_3> fibonacci_viewpoints(const Point_3& center, double radius, std::size_t n) {
  std::vector<Point_3> v;
  const double golden = pi * (3.0 - std::sqrt(5.0));
  for (std::size_t k = 0; k < n; ++k) {
    const double z = 1.0 - 2.0 * (double(k) + 0.5) / double(n);
    const double rho = std::sqrt(std::max(0.0, 1.0 - z * z)), phi = golden * double(k);
    v.push_back(center + radius * Vector_3(rho * std::cos(phi), rho * std::sin(phi), z));
  }
  return v;
}

/// Scans `mesh` (a triangle mesh) with `options`; see Scanner_options for the defaults.
inline Scan scan(const Surface_mesh& mesh, const Scanner_options& options = Scanner_options()) {
  namespace PMP = CGAL::Polygon_mesh_processing;
  Scan out;
  const CGAL::Bbox_3 box = PMP::bbox(mesh);
  const double diag = detail::diagonal(box);
  out.diagonal = diag;
  const Point_3 centre((box.xmin() + box.xmax()) / 2, (box.ymin() + box.ymax()) / 2, (box.zmin() + box.zmax()) / 2);
  out.viewpoints = options.viewpoints.empty() ? fibonacci_viewpoints(centre, options.distance * diag,
                                                                     std::max<std::size_t>(1, options.n_viewpoints))
                                              : options.viewpoints;
  if (mesh.is_empty() || diag <= 0) return out;

  Mesh_aabb_tree tree(faces(mesh).first, faces(mesh).second, mesh);
  tree.build();  // explicit: the lazy build must not happen inside the parallel loop
  std::vector<Vector_3> face_normals(mesh.num_faces());  // indexed by Face_index (incl. removed)
  for (Face_index f : mesh.faces()) face_normals[std::size_t(f)] = PMP::compute_face_normal(f, mesh);

  Random rng(options.seed);
  const std::size_t res = std::max<std::size_t>(1, options.grid_resolution);
  const std::size_t n_views = out.viewpoints.size();
  const double cos_max = std::cos(options.max_incidence_degrees * pi / 180.0);

  // Ray directions first (jitter drawn sequentially), then the parallel cast. Each view's grid
  // covers the projection of the bbox on its image plane (tangent coordinates) with square cells,
  // `res` of them along the longer side.
  std::vector<Vector_3> dirs;
  std::vector<std::size_t> ray_view;
  for (std::size_t v = 0; v < n_views; ++v) {
    const Point_3& eye = out.viewpoints[v];
    const Vector_3 fwd = detail::normalized(centre - eye);
    const Vector_3 right = detail::any_orthogonal(fwd), up = CGAL::cross_product(fwd, right);
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    bool behind = false;
    for (int k = 0; k < 8; ++k) {
      const Point_3 c(k & 1 ? box.xmax() : box.xmin(), k & 2 ? box.ymax() : box.ymin(),
                      k & 4 ? box.zmax() : box.zmin());
      const Vector_3 d = c - eye;
      const double depth = d * fwd;
      if (depth <= 1e-9 * diag) {
        behind = true;
        break;
      }
      x0 = std::min(x0, d * right / depth), x1 = std::max(x1, d * right / depth);
      y0 = std::min(y0, d * up / depth), y1 = std::max(y1, d * up / depth);
    }
    if (behind)  // viewpoint inside or too close to the bbox: a 90 degree half-angle frustum
      x0 = y0 = -1, x1 = y1 = 1;
    const double cell = std::max(x1 - x0, y1 - y0) / double(res);
    const std::size_t nx = std::max<std::size_t>(1, std::size_t(std::ceil((x1 - x0) / cell - 1e-9)));
    const std::size_t ny = std::max<std::size_t>(1, std::size_t(std::ceil((y1 - y0) / cell - 1e-9)));
    for (std::size_t i = 0; i < nx; ++i)
      for (std::size_t j = 0; j < ny; ++j) {
        const double di = options.jitter ? rng.uniform() : 0.5, dj = options.jitter ? rng.uniform() : 0.5;
        const double x = x0 + (double(i) + di) * cell, y = y0 + (double(j) + dj) * cell;
        dirs.push_back(detail::normalized(fwd + x * right + y * up));
        ray_view.push_back(v);
      }
  }
  out.n_rays = dirs.size();

  enum : unsigned char { miss = 0, grazing = 1, hit = 2 };
  std::vector<unsigned char> status(out.n_rays, miss);
  std::vector<Point_3> hit_point(out.n_rays);
  std::vector<Face_index> hit_face(out.n_rays);
  auto cast = [&](std::size_t r) {
    const Point_3& eye = out.viewpoints[ray_view[r]];
    const auto result = tree.first_intersection(Kernel::Ray_3(eye, dirs[r]));
    if (!result) return;
      // boost::variant in CGAL 5.x, std::variant in CGAL 6.0.
#if CGAL_VERSION_NR >= 1060000000
    const Point_3* p = std::get_if<Point_3>(&result->first);
#else
    const Point_3* p = boost::get<Point_3>(&result->first);
#endif
    if (!p) {  // the ray lies in the triangle's plane: the most grazing hit of all
      status[r] = grazing;
      return;
    }
    const Vector_3& n = face_normals[std::size_t(result->second)];
    if (std::abs(dirs[r] * n) < cos_max) {
      status[r] = grazing;
      return;
    }
    status[r] = hit;
    hit_point[r] = *p;
    hit_face[r] = result->second;
  };
#ifdef CGAL_LINKED_WITH_TBB
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, out.n_rays, 256),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      for (std::size_t r = range.begin(); r != range.end(); ++r) cast(r);
                    });
#else
  for (std::size_t r = 0; r < out.n_rays; ++r) cast(r);
#endif

  const double sigma = options.depth_noise * diag;
  for (std::size_t r = 0; r < out.n_rays; ++r) {
    if (status[r] == miss) {
      ++out.n_missed;
      continue;
    }
    if (status[r] == grazing) {
      ++out.n_grazing;
      continue;
    }
    const Point_3 p = sigma > 0 ? hit_point[r] + rng.normal(0, sigma) * dirs[r] : hit_point[r];
    out.points.push_back(p);
    out.normals.push_back(face_normals[std::size_t(hit_face[r])]);
    out.is_outlier.push_back(false);
    out.viewpoint.push_back(ray_view[r]);
    out.face.push_back(hit_face[r]);
  }
  out.n_inliers = out.points.size();

  // Outliers, checked against the true surface.
  tree.accelerate_distance_queries();
  const double min_d = options.outlier_min_distance * diag;
  const CGAL::Bbox_3 big = detail::enlarged(box, options.outlier_bbox_enlarge);
  auto draw_far = [&](double margin) {
    for (std::size_t attempt = 0; attempt < 100000; ++attempt) {
      const double x = rng.uniform(big.xmin(), big.xmax()), y = rng.uniform(big.ymin(), big.ymax());
      const Point_3 q(x, y, rng.uniform(big.zmin(), big.zmax()));
      if (margin <= 0 || tree.squared_distance(q) >= margin * margin) return q;
    }
    throw std::runtime_error("ICon_test::scan: cannot place outliers that far from the mesh");
  };
  auto push_outlier = [&](const Point_3& q) {
    out.points.push_back(q);
    out.normals.push_back(rng.unit_vector());
    out.is_outlier.push_back(true);
    out.viewpoint.push_back(rng.index(n_views));
    out.face.push_back(Face_index());
  };
  const std::size_t n_uniform = std::size_t(std::llround(options.outlier_fraction * double(out.n_inliers)));
  for (std::size_t k = 0; k < n_uniform; ++k) push_outlier(draw_far(min_d));
  const double radius = options.cluster_radius * diag;
  for (std::size_t c = 0; c < options.n_clusters; ++c) {
    const Point_3 centre_c = draw_far(min_d + radius);
    for (std::size_t k = 0; k < options.cluster_size; ++k) push_outlier(rng.in_ball(centre_c, radius));
  }
  return out;
}

}  // namespace ICon_test

#endif  // ICON_TEST_SUPPORT_SCANNER_H
