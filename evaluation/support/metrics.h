// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Test-only quality metrics of a point cloud against a reference surface (ALGORITHMS.md section 10):
// accuracy (point-to-surface distance), completeness (recall of a dense uniform sampling of the
// surface, i.e. holes filled), uniformity (nearest-neighbour spacing), normal angle error and
// orientation consistency, outlier fraction. Every length is normalised by the reference's bbox
// diagonal (never by the cloud's: outliers must not rescale the measure).
//
// The reference is either a Mesh_reference (ground-truth triangle mesh, AABB tree) or any analytic
// shape of shapes.h: both provide closest(), sample(), bbox() (see shapes.h for the concept).
// Per-point work runs in parallel with TBB when available, writing per-index results only, so the
// numbers do not depend on the number of threads.
#ifndef ICON_TEST_SUPPORT_METRICS_H
#define ICON_TEST_SUPPORT_METRICS_H

#include "support/scanner.h"
#include "support/shapes.h"

#include <CGAL/Orthogonal_k_neighbor_search.h>
#include <CGAL/Search_traits_3.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

namespace ICon_test {

namespace detail {

/// Calls f(i) for i in [0, n), in parallel when TBB is linked. f must only write slot i.
template <class F>
void parallel_indices(std::size_t n, const F& f) {
#ifdef CGAL_LINKED_WITH_TBB
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 512), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) f(i);
  });
#else
  for (std::size_t i = 0; i < n; ++i) f(i);
#endif
}

inline double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / double(v.size());
}

/// Lower nearest-rank quantile: the element of rank floor(q * (n - 1)) (0 for an empty vector).
inline double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const std::size_t k = std::size_t(std::floor(q * double(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
  return v[k];
}

}  // namespace detail

// ---------------------------------------------------------------------------------------------
// Ground-truth mesh reference.

/// A triangle mesh as a reference surface: exact closest point (AABB tree) with the normal of the
/// face containing it, and area-uniform sampling. Holds its own copy of the mesh; not copyable.
class Mesh_reference {
 public:
  /// \param mesh a triangle mesh; its face normals (outward if closed and outward oriented) are the
  /// true normals.
  explicit Mesh_reference(const Surface_mesh& mesh)
      : mesh_(mesh), tree_(faces(mesh_).first, faces(mesh_).second, mesh_), sampler_(mesh_) {
    normals_.resize(mesh_.num_faces());
    for (Face_index f : mesh_.faces())
      normals_[std::size_t(f)] = CGAL::Polygon_mesh_processing::compute_face_normal(f, mesh_);
    area_ = mesh_area(mesh_);
    bbox_ = CGAL::Polygon_mesh_processing::bbox(mesh_);
    tree_.build();  // both lazily built structures now, before any parallel query
    tree_.accelerate_distance_queries();
    if (!mesh_.is_empty()) (void)tree_.closest_point(mesh_.point(*mesh_.vertices().begin()));
  }
  Mesh_reference(const Mesh_reference&) = delete;
  Mesh_reference& operator=(const Mesh_reference&) = delete;

  Closest closest(const Point_3& p) const {
    const auto pp = tree_.closest_point_and_primitive(p);
    return {pp.first, normals_[std::size_t(pp.second)]};
  }
  double distance(const Point_3& p) const { return std::sqrt(tree_.squared_distance(p)); }
  Vector_3 normal(const Point_3& p) const { return closest(p).normal; }
  Point_with_normal_vector sample(std::size_t n, Random& rng) const { return sampler_.sample(n, rng); }
  double area() const { return area_; }
  CGAL::Bbox_3 bbox() const { return bbox_; }
  const Surface_mesh& mesh() const { return mesh_; }
  const Mesh_aabb_tree& tree() const { return tree_; }

 private:
  Surface_mesh mesh_;
  Mesh_aabb_tree tree_;
  Mesh_sampler sampler_;
  std::vector<Vector_3> normals_;
  double area_ = 0;
  CGAL::Bbox_3 bbox_;
};

// ---------------------------------------------------------------------------------------------
// Individual metrics.

/// Distances of the points to the reference surface (absolute, not normalised).
template <class Reference>
std::vector<double> distances_to(const Reference& ref, const std::vector<Point_3>& points) {
  std::vector<double> d(points.size());
  detail::parallel_indices(points.size(), [&](std::size_t i) { d[i] = ref.distance(points[i]); });
  return d;
}

/// Point-to-surface distances normalised by the reference's bbox diagonal.
struct Accuracy {
  double mean = 0;  ///< mean distance / diag
  double p95 = 0;   ///< 95th percentile (lower nearest rank) / diag
  double max = 0;   ///< max / diag (the one-sided Hausdorff distance)
};

/// Accuracy of `points` against `ref` over every point (outliers included). Empty cloud: zeros.
template <class Reference>
Accuracy accuracy(const std::vector<Point_3>& points, const Reference& ref) {
  const double diag = bbox_diagonal(ref);
  std::vector<double> d = distances_to(ref, points);
  for (double& x : d) x /= diag;
  Accuracy a;
  a.mean = detail::mean_of(d);
  a.p95 = detail::quantile(d, 0.95);
  a.max = d.empty() ? 0.0 : *std::max_element(d.begin(), d.end());
  return a;
}

/// Completeness at the two standard thresholds.
struct Completeness {
  double at_half_percent = 0;  ///< fraction of surface samples within 0.5% of diag of some point
  double at_one_percent = 0;   ///< same within 1% of diag
  std::size_t n_samples = 0;   ///< surface samples used
};

/// Default number of surface samples for completeness: 10x the cloud, at least 20000.
inline std::size_t default_completeness_samples(std::size_t cloud_size) {
  return std::max<std::size_t>(20000, 10 * cloud_size);
}

/// For each of `samples`, the distance to the nearest cloud point if it is within `radius`, else
/// +infinity.
inline std::vector<double> nearest_within(const std::vector<Point_3>& cloud, const std::vector<Point_3>& samples,
                                          double radius) {
  std::vector<double> d(samples.size(), std::numeric_limits<double>::infinity());
  if (cloud.empty() || radius <= 0) return d;
  const detail::Point_grid grid(cloud, radius);
  detail::parallel_indices(samples.size(), [&](std::size_t i) {
    const double d2 = grid.nearest_within(samples[i], radius);
    if (d2 >= 0) d[i] = std::sqrt(d2);
  });
  return d;
}

namespace detail {
template <class Reference>
std::vector<Point_3> surface_samples(const Reference& ref, std::size_t n, std::uint64_t seed) {
  Random rng(seed);
  const Point_with_normal_vector s = ref.sample(n, rng);
  std::vector<Point_3> p;
  p.reserve(s.size());
  for (const auto& x : s) p.push_back(x.first);
  return p;
}
}  // namespace detail

/// Fraction of `n_samples` area-uniform samples of `ref` (seeded) lying within
/// tau_fraction * diag of some point of the cloud. n_samples = 0: default_completeness_samples().
template <class Reference>
double completeness_at(const std::vector<Point_3>& points, const Reference& ref, double tau_fraction,
                       std::size_t n_samples = 0, std::uint64_t seed = 7) {
  if (n_samples == 0) n_samples = default_completeness_samples(points.size());
  const std::vector<Point_3> s = detail::surface_samples(ref, n_samples, seed);
  const std::vector<double> d = nearest_within(points, s, tau_fraction * bbox_diagonal(ref));
  std::size_t covered = 0;
  for (double x : d) covered += std::isfinite(x) ? 1 : 0;
  return s.empty() ? 0.0 : double(covered) / double(s.size());
}

/// Completeness at 0.5% and 1% of the diagonal, from one set of samples (see completeness_at).
template <class Reference>
Completeness completeness(const std::vector<Point_3>& points, const Reference& ref, std::size_t n_samples = 0,
                          std::uint64_t seed = 7) {
  if (n_samples == 0) n_samples = default_completeness_samples(points.size());
  const double diag = bbox_diagonal(ref);
  const std::vector<Point_3> s = detail::surface_samples(ref, n_samples, seed);
  const std::vector<double> d = nearest_within(points, s, 0.01 * diag);
  Completeness c;
  c.n_samples = s.size();
  std::size_t half = 0, one = 0;
  for (double x : d) {
    half += x <= 0.005 * diag ? 1 : 0;
    one += std::isfinite(x) ? 1 : 0;
  }
  if (!s.empty()) {
    c.at_half_percent = double(half) / double(s.size());
    c.at_one_percent = double(one) / double(s.size());
  }
  return c;
}

/// Completeness restricted to the surface samples satisfying `in_region(const Point_3&)` (e.g. the
/// samples inside a known hole: measures hole filling). NaN if no sample falls in the region.
template <class Reference, class Region>
double completeness_in_region(const std::vector<Point_3>& points, const Reference& ref, const Region& in_region,
                              double tau_fraction = 0.01, std::size_t n_samples = 0, std::uint64_t seed = 7) {
  if (n_samples == 0) n_samples = default_completeness_samples(points.size());
  std::vector<Point_3> s = detail::surface_samples(ref, n_samples, seed);
  s.erase(std::remove_if(s.begin(), s.end(), [&](const Point_3& p) { return !in_region(p); }), s.end());
  if (s.empty()) return std::numeric_limits<double>::quiet_NaN();
  const std::vector<double> d = nearest_within(points, s, tau_fraction * bbox_diagonal(ref));
  std::size_t covered = 0;
  for (double x : d) covered += std::isfinite(x) ? 1 : 0;
  return double(covered) / double(s.size());
}

/// Nearest-neighbour spacing statistics (no reference needed).
struct Uniformity {
  double cv = 0;             ///< std / mean of the nearest-neighbour distances (population std)
  double min_over_mean = 0;  ///< min / mean (Poisson-disk quality; 0 with duplicates)
  double mean_spacing = 0;   ///< mean nearest-neighbour distance (absolute)
};

/// Nearest-neighbour distance of every point to the others (kd-tree; duplicates give 0).
inline std::vector<double> nearest_neighbour_distances(const std::vector<Point_3>& points) {
  using Traits = CGAL::Search_traits_3<Kernel>;
  using Search = CGAL::Orthogonal_k_neighbor_search<Traits>;
  using Tree = Search::Tree;
  std::vector<double> d(points.size(), 0.0);
  if (points.size() < 2) return d;
  Tree tree(points.begin(), points.end());
  tree.build();
  detail::parallel_indices(points.size(), [&](std::size_t i) {
    Search search(tree, points[i], 2);
    double best = std::numeric_limits<double>::infinity(), second = best;
    for (const auto& nb : search) {  // the two nearest: the point itself and its neighbour
      if (nb.second < best) {
        second = best;
        best = nb.second;
      } else if (nb.second < second) {
        second = nb.second;
      }
    }
    d[i] = std::sqrt(second);
  });
  return d;
}

/// Uniformity of a cloud (fewer than 2 points: zeros).
inline Uniformity uniformity(const std::vector<Point_3>& points) {
  Uniformity u;
  const std::vector<double> d = nearest_neighbour_distances(points);
  if (points.size() < 2) return u;
  const double m = detail::mean_of(d);
  double var = 0;
  for (double x : d) var += (x - m) * (x - m);
  var /= double(d.size());
  u.mean_spacing = m;
  if (m > 0) {
    u.cv = std::sqrt(var) / m;
    u.min_over_mean = *std::min_element(d.begin(), d.end()) / m;
  }
  return u;
}

/// Normal errors against the true normal at the closest surface point.
struct Normal_error {
  double mean_unoriented_degrees = 0;  ///< mean acos(|n . n_gt|)
  double p95_unoriented_degrees = 0;   ///< its 95th percentile
  double mean_oriented_degrees = 0;    ///< mean acos(n . n_gt)
  double orientation_consistency = 0;  ///< fraction with n . n_gt > 0
  std::size_t n = 0;                   ///< points measured
};

/// Normal error of (points[i], normals[i]) against `ref`, over the points within
/// max_distance_fraction * diag of the surface (default: all points). Normals are normalised; a zero
/// normal counts as 90 degrees (both measures) and as inconsistent.
template <class Reference>
Normal_error normal_error(const std::vector<Point_3>& points, const std::vector<Vector_3>& normals,
                          const Reference& ref,
                          double max_distance_fraction = std::numeric_limits<double>::infinity()) {
  CGAL_precondition(points.size() == normals.size());
  const double max_d = max_distance_fraction * bbox_diagonal(ref);
  std::vector<double> unoriented(points.size(), -1), oriented(points.size(), -1);
  detail::parallel_indices(points.size(), [&](std::size_t i) {
    const Closest c = ref.closest(points[i]);
    if (!(std::sqrt(CGAL::squared_distance(points[i], c.point)) <= max_d)) return;  // not measured (slot stays -1)
    const double l = detail::norm(normals[i]);
    const double dot = l > 0 ? detail::clamp((normals[i] * c.normal) / l, -1.0, 1.0) : 0.0;
    unoriented[i] = std::acos(std::abs(dot)) * 180.0 / pi;
    oriented[i] = l > 0 ? std::acos(dot) * 180.0 / pi : 90.0;
  });
  Normal_error e;
  std::vector<double> u;
  double so = 0;
  std::size_t consistent = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (unoriented[i] < 0) continue;
    u.push_back(unoriented[i]);
    so += oriented[i];
    consistent += oriented[i] < 90.0 ? 1 : 0;
  }
  e.n = u.size();
  if (e.n > 0) {
    e.mean_unoriented_degrees = detail::mean_of(u);
    e.p95_unoriented_degrees = detail::quantile(u, 0.95);
    e.mean_oriented_degrees = so / double(e.n);
    e.orientation_consistency = double(consistent) / double(e.n);
  }
  return e;
}

/// Fraction of points farther than tau_fraction * diag (default 1%) from the surface (0 if empty).
template <class Reference>
double outlier_fraction(const std::vector<Point_3>& points, const Reference& ref, double tau_fraction = 0.01) {
  if (points.empty()) return 0.0;
  const double tau = tau_fraction * bbox_diagonal(ref);
  const std::vector<double> d = distances_to(ref, points);
  std::size_t far = 0;
  for (double x : d) far += x > tau ? 1 : 0;
  return double(far) / double(points.size());
}

/// Recovered area (issue 12): of the `n_samples` area-uniform samples of `ref` (seeded) that no
/// point of `baseline` covers within tau_fraction * diag (the area the baseline, e.g. the raw scan,
/// misses), the fraction that some point of `points` covers. `missed` (optional) receives the
/// baseline's missed fraction. 0 if the baseline misses nothing.
template <class Reference>
double recovered_fraction(const std::vector<Point_3>& baseline, const std::vector<Point_3>& points,
                          const Reference& ref, double tau_fraction = 0.01, std::size_t n_samples = 200000,
                          std::uint64_t seed = 7, double* missed = nullptr) {
  const std::vector<Point_3> s = detail::surface_samples(ref, n_samples, seed);
  const double tau = tau_fraction * bbox_diagonal(ref);
  const std::vector<double> b = nearest_within(baseline, s, tau);
  std::vector<Point_3> holes;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (!std::isfinite(b[i])) holes.push_back(s[i]);
  if (missed) *missed = s.empty() ? 0.0 : double(holes.size()) / double(s.size());
  if (holes.empty()) return 0.0;
  const std::vector<double> d = nearest_within(points, holes, tau);
  std::size_t covered = 0;
  for (double x : d) covered += std::isfinite(x) ? 1 : 0;
  return double(covered) / double(holes.size());
}

// ---------------------------------------------------------------------------------------------
// The report.

/// Options of evaluate().
struct Report_options {
  std::size_t completeness_samples = 0;  ///< 0: default_completeness_samples(cloud size)
  std::uint64_t seed = 7;                ///< seed of the surface sampling
  double outlier_tau = 0.01;             ///< outlier threshold, fraction of diag
  /// Measure normals only on points within outlier_tau of the surface (outliers' normals mean
  /// nothing); false: on every point.
  bool normals_on_inliers_only = true;
};

/// Every metric of one cloud against one reference.
struct Cloud_report {
  std::size_t n_points = 0;
  double diagonal = 0;  ///< reference bbox diagonal, the unit of every relative length
  Accuracy accuracy;
  Completeness completeness;
  Uniformity uniformity;
  bool has_normals = false;
  Normal_error normals;  ///< zeros unless has_normals
  double outlier_fraction = 0;
};

/// Computes the report; `normals` may be empty (no normal metrics) or parallel to `points`.
template <class Reference>
Cloud_report evaluate(const std::vector<Point_3>& points, const std::vector<Vector_3>& normals, const Reference& ref,
                      const Report_options& options = Report_options()) {
  Cloud_report r;
  r.n_points = points.size();
  r.diagonal = bbox_diagonal(ref);
  r.accuracy = accuracy(points, ref);
  r.completeness = completeness(points, ref, options.completeness_samples, options.seed);
  r.uniformity = uniformity(points);
  r.outlier_fraction = outlier_fraction(points, ref, options.outlier_tau);
  r.has_normals = !normals.empty() && normals.size() == points.size();
  if (r.has_normals)
    r.normals =
        normal_error(points, normals, ref,
                     options.normals_on_inliers_only ? options.outlier_tau : std::numeric_limits<double>::infinity());
  return r;
}

/// Splits a Point_with_normal cloud into points and normals.
inline std::pair<std::vector<Point_3>, std::vector<Vector_3>> split(const Point_with_normal_vector& pwn) {
  std::pair<std::vector<Point_3>, std::vector<Vector_3>> out;
  out.first.reserve(pwn.size());
  out.second.reserve(pwn.size());
  for (const auto& p : pwn) {
    out.first.push_back(p.first);
    out.second.push_back(p.second);
  }
  return out;
}

/// evaluate() on a Point_with_normal cloud (normals always measured).
template <class Reference>
Cloud_report evaluate(const Point_with_normal_vector& pwn, const Reference& ref,
                      const Report_options& options = Report_options()) {
  const auto pn = split(pwn);
  return evaluate(pn.first, pn.second, ref, options);
}

/// One-line human-readable report for INFO()/WARN(); relative lengths in % of the diagonal.
inline std::string print(const Cloud_report& r) {
  char buf[512];
  int n = std::snprintf(buf, sizeof buf,
                        "n=%zu | accuracy mean=%.4f%% p95=%.4f%% max=%.4f%% | completeness 0.5%%=%.4f "
                        "1%%=%.4f | uniformity cv=%.3f min/mean=%.3f | outliers=%.4f",
                        r.n_points, 100 * r.accuracy.mean, 100 * r.accuracy.p95, 100 * r.accuracy.max,
                        r.completeness.at_half_percent, r.completeness.at_one_percent, r.uniformity.cv,
                        r.uniformity.min_over_mean, r.outlier_fraction);
  std::string s(buf, std::size_t(std::max(0, std::min(n, int(sizeof buf) - 1))));
  if (r.has_normals) {
    n = std::snprintf(buf, sizeof buf, " | normals unoriented=%.3fdeg (p95 %.3f) oriented=%.3fdeg consistent=%.4f",
                      r.normals.mean_unoriented_degrees, r.normals.p95_unoriented_degrees,
                      r.normals.mean_oriented_degrees, r.normals.orientation_consistency);
    s.append(buf, std::size_t(std::max(0, std::min(n, int(sizeof buf) - 1))));
  }
  return s;
}

}  // namespace ICon_test

#endif  // ICON_TEST_SUPPORT_METRICS_H
