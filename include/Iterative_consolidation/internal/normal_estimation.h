// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Internal normal-estimation engine on local arrays (ALGORITHMS.md section 2, thesis Appendix B and
// Algorithm 2). Nothing here validates: the public functions (estimate_pca_normals.h,
// estimate_orientation_aware_normals.h, orient_normals_from_reference.h) and the other operators
// (OAWLOP) validate their input first and call these engines on finite, local coordinates.
//
//  - pca_normals:                    unoriented PCA normal from the k nearest neighbours (+ the point)
//  - pca_normals_in_ball:            the same from a fixed-radius ball (CGAL's `neighbor_radius`)
//  - orientation_aware_pca_normals:  one OAPCA pass (Jacobi), neighbours with n.n_j < 0 left out
//  - orient_from_reference:          sign of particle normals from the reference (input) normals
//  - estimate_particle_normals:      Algorithm 2 in full (PCA, sign from the reference, one OAPCA pass)
//
// Every engine writes slot i from reads only, so the result is bit-identical for Sequential_tag,
// Parallel_tag and any thread count. Neighbour buffers are per block of points (never per query).
#ifndef ICON_INTERNAL_NORMAL_ESTIMATION_H
#define ICON_INTERNAL_NORMAL_ESTIMATION_H

#include <Iterative_consolidation/internal/kernels.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/spatial_order.h>
#include <Iterative_consolidation/internal/thread_buffers.h>
#include <Iterative_consolidation/internal/types.h>

#include <CGAL/tags.h>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

namespace ICon {
namespace internal {

/// Points per block of the parallel loops of this file (one neighbour buffer per block).
constexpr std::size_t normal_block_size = 512;

/// A neighbourhood is treated as collinear when lambda_mid <= collinear_eigen_ratio * lambda_max
/// (spread sqrt(lambda_mid / lambda_max) below 1e-6: the rounding level of a covariance normalised
/// to unit trace is about 1e-16, so anything below is a line up to rounding). Its normal is then the
/// deterministic perpendicular of the line direction (`perpendicular_of`).
constexpr double collinear_eigen_ratio = 1e-12;

/// When computeDirect's two smallest eigenvalues are closer than this (relative to the unit trace),
/// the closed-form eigenvector is ill-conditioned and the iterative solver is used instead.
constexpr double close_eigen_gap = 1e-6;

/// Algorithm 2 fallback (ALGORITHMS.md section 2.3 [R]): the weighted average reference normal
/// `a` is said to vanish for particle normal n when |n . a| <= vanishing_average_ratio * sum(w):
/// the neighbours' normals cancel to less than a quarter of what a consistent neighbourhood gives
/// (a particle between two sheets, or a PCA normal nearly perpendicular to the average). The sign
/// is then taken from the nearest reference normal.
constexpr double vanishing_average_ratio = 0.25;

/// Algorithm 2: the sign of a particle normal comes from its 18 nearest reference (input) points.
constexpr std::size_t reference_orientation_neighbors = 18;

/// Fallback normal of an all-coincident neighbourhood (no direction is defined).
inline Vec3 fallback_normal() {
  return Vec3(0.0, 0.0, 1.0);
}

/// A deterministic unit vector perpendicular to the unit vector u: u x e, with e the axis of
/// smallest |u| component (first such axis on ties).
inline Vec3 perpendicular_of(const Vec3& u) {
  const Vec3 a = u.cwiseAbs();
  int axis = 0;
  if (a[1] < a[axis]) axis = 1;
  if (a[2] < a[axis]) axis = 2;
  const Vec3 v = u.cross(Vec3::Unit(axis));
  const double len = v.norm();
  return len > 0.0 ? Vec3(v / len) : fallback_normal();
}

/// Deterministic sign of an unoriented normal: its largest-magnitude component (first on ties) is
/// made positive. Only a convention, so that results never depend on the eigensolver's whims.
inline Vec3 canonical_sign(const Vec3& n) {
  const Vec3 a = n.cwiseAbs();
  int axis = 0;
  if (a[1] > a[axis]) axis = 1;
  if (a[2] > a[axis]) axis = 2;
  return n[axis] < 0.0 ? Vec3(-n) : n;
}

/// Result of a plane fit: unit normal (smallest-eigenvalue eigenvector, sign canonical) and the
/// surface variation lambda_0 / (lambda_0 + lambda_1 + lambda_2) (0 = flat, 1/3 = isotropic).
struct Plane_normal {
  Vec3 normal;
  double surface_variation;
};

/// Normal of the least-squares plane of a covariance matrix `cov` (any scale; symmetric, PSD up to
/// rounding). Never NaN: all-zero covariance -> fallback_normal(); collinear -> perpendicular_of(line).
inline Plane_normal normal_of_covariance(const Eigen::Matrix3d& cov_in) {
  const double trace = cov_in.trace();
  if (!(trace > 0.0) || !std::isfinite(trace)) return {fallback_normal(), 0.0};
  const Eigen::Matrix3d cov = cov_in / trace;  // unit trace: thresholds below are relative
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(cov);
  Vec3 l = eig.eigenvalues();  // increasing
  Eigen::Matrix3d v = eig.eigenvectors();
  if (!(l[1] - l[0] > close_eigen_gap) || !v.allFinite()) {
    eig.compute(cov);
    l = eig.eigenvalues();
    v = eig.eigenvectors();
  }
  const double lmax = std::max(l[2], 0.0);
  if (!(lmax > 0.0)) return {fallback_normal(), 0.0};
  const double var = std::clamp(l[0], 0.0, 1.0);
  if (l[1] <= collinear_eigen_ratio * lmax) {
    Vec3 u = v.col(2);
    const double len = u.norm();
    return {len > 0.0 ? canonical_sign(perpendicular_of(u / len)) : fallback_normal(), var};
  }
  Vec3 n = v.col(0);
  const double len = n.norm();
  if (!(len > 0.0) || !n.allFinite()) return {fallback_normal(), var};
  return {canonical_sign(n / len), var};
}

/// PCA normal of a set of points given by indices (`index_of(j)` for j in [0, count)) into `points`,
/// with `include(j)` selecting the ones that enter the covariance. Mean and covariance in two passes,
/// relative to `origin`.
template <class IndexOf, class Include>
Plane_normal pca_plane(const Vec3_array& points, const Vec3& origin, std::size_t count, IndexOf&& index_of,
                       Include&& include, std::size_t* used = nullptr) {
  Vec3 mean = Vec3::Zero();
  std::size_t m = 0;
  for (std::size_t j = 0; j < count; ++j)
    if (include(j)) {
      mean += points[index_of(j)] - origin;
      ++m;
    }
  if (used) *used = m;
  if (m == 0) return {fallback_normal(), 0.0};
  mean /= double(m);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (std::size_t j = 0; j < count; ++j)
    if (include(j)) {
      const Vec3 d = (points[index_of(j)] - origin) - mean;
      cov.noalias() += d * d.transpose();
    }
  return normal_of_covariance(cov);
}

/// The kNN neighbourhoods of a pass over points that do not move before the next pass (Algorithm 2:
/// its OAPCA pass reuses the neighbourhoods of its PCA pass, one kNN query per particle saved).
/// Row i holds the `stride` nearest points of point i (itself included), sorted as Kd_tree::knn().
struct Neighbor_lists {
  std::size_t stride = 0;
  std::vector<Index> index;
  const Index* row(std::size_t i) const { return index.data() + i * stride; }
};

/// Calls `f(i, buf)` for each point i = order[j], j in [first, last), with `buf` holding the k + 1
/// nearest points of points[i] (itself included), sorted; one Knn_chain and buffer per block of the
/// parallel loop (the chain bounds each query by the previous one: exact, and faster in Z-order).
template <class ConcurrencyTag, class F>
void for_each_knn_in_range(const Vec3_array& points, const Kd_tree& tree, std::size_t k,
                           const std::vector<Index>& order, std::size_t first, std::size_t last, F&& f) {
  for_each_block<ConcurrencyTag>(last - first, normal_block_size, [&](std::size_t b, std::size_t e) {
    Knn_buffer buf;
    buf.reserve(k + 1);
    Knn_chain chain;
    for (std::size_t j = first + b; j < first + e; ++j) {
      const std::size_t i = order[j];
      chain.knn(tree, points[i], k + 1, buf);
      f(i, static_cast<const Knn_buffer&>(buf));
    }
  });
}

/// pca_normals() on the points order[first..last) only (order: e.g. spatial_order(points)).
/// `lists` (optional): receives the neighbourhoods used, for orientation_aware_pca_normals_on_lists()
/// (resized by the caller to stride min(k + 1, n) over all points).
template <class ConcurrencyTag>
void pca_normals_in_range(const Vec3_array& points, const Kd_tree& tree, std::size_t k, Vec3_array& normals,
                          const std::vector<Index>& order, std::size_t first, std::size_t last,
                          std::vector<double>* surface_variation = nullptr, Neighbor_lists* lists = nullptr) {
  for_each_knn_in_range<ConcurrencyTag>(points, tree, k, order, first, last, [&](std::size_t i, const Knn_buffer& buf) {
    const Plane_normal pn = pca_plane(
        points, points[i], buf.size(), [&](std::size_t q) { return buf[q].index; }, [](std::size_t) { return true; });
    normals[i] = pn.normal;
    if (surface_variation) (*surface_variation)[i] = pn.surface_variation;
    if (lists) {
      Index* row = lists->index.data() + i * lists->stride;
      for (std::size_t q = 0; q < lists->stride; ++q) row[q] = buf[q].index;
    }
  });
}

/// \brief Unoriented PCA normal of each `points[i]` (thesis Appendix B, CGAL's pca_estimate_normals).
///
/// The neighbourhood is the k nearest neighbours of points[i] in `tree` (built on `points`), the point
/// itself included: k+1 points in total, as CGAL. The normal is the eigenvector of the smallest
/// eigenvalue of their covariance. Sign: canonical_sign() (deterministic, not meaningful).
/// Degenerate neighbourhoods give a deterministic fallback (never NaN): all coincident ->
/// (0, 0, 1), collinear -> a fixed perpendicular of the line.
/// `surface_variation` (optional) receives lambda_0 / sum(lambda) per point.
/// `normals` is resized to points.size(). Deterministic for any thread count.
template <class ConcurrencyTag>
void pca_normals(const Vec3_array& points, const Kd_tree& tree, std::size_t k, Vec3_array& normals,
                 std::vector<double>* surface_variation = nullptr) {
  normals.resize(points.size());
  if (surface_variation) surface_variation->resize(points.size());
  const std::vector<Index> order = spatial_order<ConcurrencyTag>(points);
  pca_normals_in_range<ConcurrencyTag>(points, tree, k, normals, order, 0, points.size(), surface_variation);
}

/// Neighbourhood sizes that choose_normal_neighbors() tries, smallest first (factors of 1.5).
constexpr std::size_t adaptive_normal_neighbor_ladder[] = {18, 27, 40, 60, 90};
/// choose_normal_neighbors() stops at the first size whose median surface variation is at most this.
/// Simulated 4-view scans of CGAL meshes (normals.md, "Neighbourhood size"): the size of the least
/// mean PCA error had a median variation of 0.04-0.08; clean scans have 0.02-0.05 at k = 18.
constexpr double adaptive_normal_target_variation = 0.07;
/// choose_normal_neighbors() estimates the medians on at most about this many points.
constexpr std::size_t adaptive_normal_sample_size = 16384;

/// \brief The number of neighbours of a PCA normal estimation, adapted to the noise (ours).
///
/// When the depth noise is comparable to the spacing, k = 18 nearest points form a ball that the
/// noise fills: the PCA normal is 15-23 degrees off and the orientation fails (a 270k-point cow scan
/// with 0.25% noise: 58% outward). The surface variation lambda_0 / sum(lambda) of a neighbourhood
/// measures that (about s^2 / (s^2 + r^2 / 2) on a plane with noise s in a ball of radius r), so the
/// size returned is the first of adaptive_normal_neighbor_ladder whose median variation, over an
/// evenly spaced subset of the points in spatial order, is at most adaptive_normal_target_variation
/// (else the largest). One query of the largest size per sampled point; the covariances of all the
/// sizes are accumulated along its sorted neighbours. `medians` (optional) receives the median of
/// each size tried. Deterministic for any thread count; at most points.size() - 1.
template <class ConcurrencyTag>
std::size_t choose_normal_neighbors(const Vec3_array& points, const Kd_tree& tree,
                                    std::vector<double>* medians = nullptr) {
  constexpr std::size_t sizes = sizeof(adaptive_normal_neighbor_ladder) / sizeof(adaptive_normal_neighbor_ladder[0]);
  const std::size_t n = points.size();
  if (medians) medians->clear();
  if (n < 2) return 0;
  const std::vector<Index> order = spatial_order<ConcurrencyTag>(points);
  const std::size_t stride = std::max<std::size_t>(1, n / adaptive_normal_sample_size);
  const std::size_t samples = (n + stride - 1) / stride;
  const std::size_t query = std::min(adaptive_normal_neighbor_ladder[sizes - 1] + 1, n);
  std::vector<double> variation(samples * sizes, 0.0);
  for_each_block<ConcurrencyTag>(samples, normal_block_size, [&](std::size_t b, std::size_t e) {
    Knn_buffer buf;
    buf.reserve(query);
    Knn_chain chain;
    for (std::size_t j = b; j < e; ++j) {
      const Vec3& origin = points[order[j * stride]];
      chain.knn(tree, origin, query, buf);
      // Raw moments relative to the sampled point (a neighbourhood's own scale: no cancellation).
      Vec3 sum = Vec3::Zero();
      Eigen::Matrix3d sum2 = Eigen::Matrix3d::Zero();
      std::size_t r = 0;
      for (std::size_t q = 0; q < buf.size() && r < sizes; ++q) {
        const Vec3 d = points[buf[q].index] - origin;
        sum += d;
        sum2.noalias() += d * d.transpose();
        // Size k: the point and its k nearest others (k + 1 points, as pca_normals()).
        while (r < sizes && q == std::min(adaptive_normal_neighbor_ladder[r], query - 1)) {
          const double m = double(q + 1);
          const Vec3 mean = sum / m;
          variation[j * sizes + r] = normal_of_covariance(sum2 / m - mean * mean.transpose()).surface_variation;
          ++r;
        }
      }
    }
  });
  std::vector<double> v(samples);
  for (std::size_t r = 0; r < sizes; ++r) {
    for (std::size_t j = 0; j < samples; ++j) v[j] = variation[j * sizes + r];
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(samples / 2), v.end());
    if (medians) medians->push_back(v[samples / 2]);
    if (v[samples / 2] <= adaptive_normal_target_variation || r + 1 == sizes)
      return std::min(adaptive_normal_neighbor_ladder[r], n - 1);
  }
  return std::min(adaptive_normal_neighbor_ladder[sizes - 1], n - 1);
}

/// \brief PCA normals from a fixed-radius neighbourhood (CGAL's `neighbor_radius` mode).
///
/// Neighbourhood of points[i]: every point of `grid` (built on `points`) within `radius`, the point
/// itself included; when `k_cap > 0` only the k_cap+1 nearest of them (ties by index) are kept, as
/// CGAL caps the ball at k; when the ball holds fewer than 3 points, the 3 nearest points (from
/// `tree`) are used instead (CGAL's fallback for PCA). Same fallbacks and sign as pca_normals().
template <class ConcurrencyTag>
void pca_normals_in_ball(const Vec3_array& points, const Uniform_grid& grid, const Kd_tree& tree, double radius,
                         std::size_t k_cap, Vec3_array& normals) {
  constexpr std::size_t min_ball_points = 3;  // a plane needs 3 points (CGAL's PCA fallback)
  const std::size_t n = points.size();
  normals.resize(n);
  for_each_block<ConcurrencyTag>(n, normal_block_size, [&](std::size_t b, std::size_t e) {
    std::vector<Neighbor> ball;
    Knn_buffer buf;
    for (std::size_t i = b; i < e; ++i) {
      ball.clear();
      grid.for_each_in_ball(points[i], radius, [&](Index j, double d2) { ball.push_back(Neighbor{j, d2}); });
      if (k_cap > 0 && ball.size() > k_cap + 1) {
        std::nth_element(ball.begin(), ball.begin() + std::ptrdiff_t(k_cap), ball.end(), neighbor_less);
        ball.resize(k_cap + 1);
      }
      if (ball.size() < min_ball_points) {
        tree.knn(points[i], min_ball_points, buf);
        ball.assign(buf.begin(), buf.end());
      }
      // Fixed summation order (by (distance, index)) so that the grid's visiting order is irrelevant.
      std::sort(ball.begin(), ball.end(), neighbor_less);
      normals[i] = pca_plane(
                       points, points[i], ball.size(), [&](std::size_t j) { return ball[j].index; },
                       [](std::size_t) { return true; })
                       .normal;
    }
  });
}

/// OAPCA normal of point i from its neighbourhood (`count` points, `index_of(q)`, i among them):
/// see orientation_aware_pca_normals().
template <class IndexOf>
Vec3 orientation_aware_normal(const Vec3_array& points, const Vec3_array& old, std::size_t i, std::size_t count,
                              IndexOf&& index_of) {
  constexpr std::size_t min_plane_points = 3;
  const Vec3& ni = old[i];
  std::size_t used = 0;
  const Plane_normal pn = pca_plane(
      points, points[i], count, index_of,
      [&](std::size_t q) { return index_of(q) == i || ni.dot(old[index_of(q)]) >= 0.0; }, &used);
  if (used < min_plane_points) return ni;
  return ni.dot(pn.normal) < 0.0 ? Vec3(-pn.normal) : pn.normal;
}

/// The OAPCA pass on the points order[first..last) only: reads `old`, writes `normals` (may not alias).
template <class ConcurrencyTag>
void orientation_aware_pca_normals_in_range(const Vec3_array& points, const Kd_tree& tree, std::size_t k,
                                            const Vec3_array& old, Vec3_array& normals, const std::vector<Index>& order,
                                            std::size_t first, std::size_t last) {
  for_each_knn_in_range<ConcurrencyTag>(points, tree, k, order, first, last, [&](std::size_t i, const Knn_buffer& buf) {
    normals[i] = orientation_aware_normal(points, old, i, buf.size(), [&](std::size_t q) { return buf[q].index; });
  });
}

/// The OAPCA pass over all points on the neighbourhoods of a previous pass (`lists`, same points).
template <class ConcurrencyTag>
void orientation_aware_pca_normals_on_lists(const Vec3_array& points, const Neighbor_lists& lists,
                                            const Vec3_array& old, Vec3_array& normals,
                                            const std::vector<Index>& order) {
  for_each_index<ConcurrencyTag>(
      order.size(),
      [&](std::size_t j) {
        const std::size_t i = order[j];
        const Index* row = lists.row(i);
        normals[i] = orientation_aware_normal(points, old, i, lists.stride, [row](std::size_t q) { return row[q]; });
      },
      normal_block_size);
}

/// \brief One orientation-aware PCA pass (thesis Appendix B, ALGORITHMS.md section 2.2).
///
/// Jacobi: reads the normals given, writes the new ones. For each i, the k nearest neighbours of
/// points[i] (itself included, k+1 points) whose normal satisfies normals[i] . normals[j] >= 0 enter
/// the covariance; neighbours with normals[i] . normals[j] < 0 (the other side of a thin plate) are
/// left out. The eigenvector is re-signed to agree with the previous normals[i] (an eigenvector has
/// no sign). When fewer than 3 points remain, normals[i] is kept unchanged (no plane is defined).
/// Input normals need not be unit; output normals are unit (or the unchanged input).
template <class ConcurrencyTag>
void orientation_aware_pca_normals(const Vec3_array& points, const Kd_tree& tree, std::size_t k, Vec3_array& normals) {
  const Vec3_array old = normals;
  const std::vector<Index> order = spatial_order<ConcurrencyTag>(points);
  orientation_aware_pca_normals_in_range<ConcurrencyTag>(points, tree, k, old, normals, order, 0, points.size());
}

/// kNN cursor over a Kd_tree (Knn_chain bounds), the interface of Grid_knn_cursor.
class Kd_tree_cursor {
 public:
  explicit Kd_tree_cursor(const Kd_tree& tree) : tree_(&tree) {}
  void knn(const Vec3& q, std::size_t k, Knn_buffer& out) { chain_.knn(*tree_, q, k, out); }

 private:
  const Kd_tree* tree_;
  Knn_chain chain_;
};

/// A kNN cursor over a reference index: a Kd_tree, or the Uniform_grid of the reference points.
inline Kd_tree_cursor make_knn_cursor(const Kd_tree& tree) {
  return Kd_tree_cursor(tree);
}
inline Grid_knn_cursor make_knn_cursor(const Uniform_grid& grid) {
  return Grid_knn_cursor(grid);
}

/// orient_from_reference() visiting the particles in `order` (a permutation of their indices), the
/// k_ref nearest reference points found in `reference_index` (a Kd_tree or a Uniform_grid built on
/// the reference points: the same neighbours, the same result).
template <class ConcurrencyTag, class ReferenceIndex>
void orient_from_reference_in_order(const Vec3_array& particles, Vec3_array& particle_normals,
                                    const Vec3_array& reference_normals, const ReferenceIndex& reference_index,
                                    std::size_t k_ref, double h, const std::vector<Index>& order) {
  const std::size_t n = order.size();  // the particles order[0..): all of them, or those to redo
  for_each_block<ConcurrencyTag>(n, normal_block_size, [&](std::size_t b, std::size_t e) {
    Knn_buffer buf;
    buf.reserve(k_ref);
    auto cursor = make_knn_cursor(reference_index);
    for (std::size_t j = b; j < e; ++j) {
      const std::size_t i = order[j];
      cursor.knn(particles[i], k_ref, buf);
      if (buf.empty()) continue;
      Vec3& ni = particle_normals[i];
      Vec3 a = Vec3::Zero();
      double wsum = 0.0;
      for (const Neighbor& nb : buf) {
        const double w = theta_weight(nb.squared_distance, h);
        a += w * reference_normals[nb.index];
        wsum += w;
      }
      double s = ni.dot(a);
      if (!(std::abs(s) > vanishing_average_ratio * wsum * ni.norm())) s = ni.dot(reference_normals[buf[0].index]);
      if (s < 0.0) ni = -ni;
    }
  });
}

/// \brief Signs `particle_normals` from the reference normals (Algorithm 2, ALGORITHMS.md 2.3).
///
/// For particle i: a = sum_j w_j n_j over the k_ref nearest reference points (from
/// `reference_tree`, built on the reference points), w_j = theta_weight(r_j^2, h); particle_normals[i]
/// is negated when particle_normals[i] . a < 0. When the average vanishes,
/// |n_i . a| <= vanishing_average_ratio * sum w_j (opposite sheets cancel, or all weights underflow),
/// the sign of n_i . n_nearest is used instead (nearest reference point). A zero dot leaves the
/// normal as it is. Only signs change. Deterministic for any thread count.
template <class ConcurrencyTag>
void orient_from_reference(const Vec3_array& particles, Vec3_array& particle_normals,
                           const Vec3_array& reference_normals, const Kd_tree& reference_tree, std::size_t k_ref,
                           double h) {
  orient_from_reference_in_order<ConcurrencyTag>(particles, particle_normals, reference_normals, reference_tree, k_ref,
                                                 h, spatial_order<ConcurrencyTag>(particles));
}

/// What estimate_particle_normals() computed besides the normals, kept so that a later call after
/// only some particles moved redoes only the particles whose normals can change
/// (update_particle_normals()).
struct Particle_normal_state {
  Neighbor_lists lists;  ///< each particle's k + 1 nearest particles (itself included), nearest first
  Vec3_array oriented;   ///< the PCA normals signed from the reference: the OAPCA pass's input
};

/// \brief Algorithm 2 in full (ALGORITHMS.md section 2.3): PCA normals of the particles from their
/// k nearest particles (`particle_tree` built on `particles`), signs from the reference normals
/// (orient_from_reference with k_ref and h; `reference_index`: a Kd_tree or a Uniform_grid built on
/// the reference points, same result), then one OAPCA pass among the particles on the same
/// neighbourhoods (the particles have not moved). `particle_normals` is resized to particles.size().
/// `state` (optional) receives the neighbourhoods and the signed PCA normals.
template <class ConcurrencyTag, class ReferenceIndex>
void estimate_particle_normals(const Vec3_array& particles, const Kd_tree& particle_tree, std::size_t k,
                               const Vec3_array& reference_normals, const ReferenceIndex& reference_index,
                               std::size_t k_ref, double h, Vec3_array& particle_normals,
                               Particle_normal_state* state = nullptr) {
  // One spatial order and one set of neighbourhoods for the three passes (called every few OAWLOP
  // iterations).
  const std::size_t n = particles.size();
  const std::vector<Index> order = spatial_order<ConcurrencyTag>(particles);
  particle_normals.resize(n);
  Particle_normal_state local;
  Particle_normal_state& st = state ? *state : local;
  st.lists.stride = std::min(k + 1, n);
  st.lists.index.resize(n * st.lists.stride);
  pca_normals_in_range<ConcurrencyTag>(particles, particle_tree, k, particle_normals, order, 0, n, nullptr, &st.lists);
  orient_from_reference_in_order<ConcurrencyTag>(particles, particle_normals, reference_normals, reference_index, k_ref,
                                                 h, order);
  st.oriented = particle_normals;
  orientation_aware_pca_normals_on_lists<ConcurrencyTag>(particles, st.lists, st.oriented, particle_normals, order);
}

/// Relative margin of update_particle_normals()'s test that a particle's neighbourhood is
/// unchanged (rounding of the distances it compares; a larger margin only redoes more particles).
constexpr double particle_normal_update_margin = 1e-9;

/// \brief estimate_particle_normals() again after only the particles flagged in `moved` moved since
/// the estimate that filled `state` (and wrote `particle_normals`), with the same k, reference,
/// k_ref and h; `particle_tree` built on the current `particles`. The result is that of a full
/// estimate, bit for bit: a particle's normal depends on its own neighbourhood (its PCA and
/// sign) and on its neighbours' signed PCA normals (the OAPCA pass), so only the particles whose
/// neighbourhood may have changed (a moved particle is in it, or is now no farther than its
/// farthest member) have their PCA and sign redone, and only those or their neighbours their
/// OAPCA; every other value is the same function of the same unmoved points.
template <class ConcurrencyTag, class ReferenceIndex>
void update_particle_normals(const Vec3_array& particles, const Kd_tree& particle_tree,
                             const std::vector<std::uint8_t>& moved, std::size_t k, const Vec3_array& reference_normals,
                             const ReferenceIndex& reference_index, std::size_t k_ref, double h,
                             Particle_normal_state& state, Vec3_array& particle_normals) {
  const std::size_t n = particles.size();
  Vec3_array moved_points;
  for (std::size_t i = 0; i < n; ++i)
    if (moved[i]) moved_points.push_back(particles[i]);
  if (moved_points.empty()) return;
  const Kd_tree moved_tree(moved_points.data(), moved_points.size());
  const std::size_t stride = state.lists.stride;
  std::vector<std::uint8_t> redo(n, 0), redo_oapca(n, 0);
  {
    Per_thread<Knn_buffer> buffers;
    for_each_index<ConcurrencyTag>(n, [&](std::size_t i) {
      const Index* row = state.lists.row(i);
      bool changed = moved[i] != 0;
      for (std::size_t q = 0; q < stride && !changed; ++q) changed = moved[row[q]] != 0;
      if (!changed) {
        // Unmoved members: their distances are as before; a moved particle enters the list only
        // if it is now no farther than its last member.
        const double reach2 = (particles[row[stride - 1]] - particles[i]).squaredNorm();
        Knn_buffer& buf = buffers.local();
        moved_tree.knn(particles[i], 1, buf);
        changed = buf[0].squared_distance <= reach2 * (1.0 + particle_normal_update_margin);
      }
      redo[i] = changed ? 1 : 0;
    });
  }
  const std::vector<Index> order = spatial_order<ConcurrencyTag>(particles);
  std::vector<Index> redo_order;
  for (Index i : order)
    if (redo[i]) redo_order.push_back(i);
  pca_normals_in_range<ConcurrencyTag>(particles, particle_tree, k, state.oriented, redo_order, 0, redo_order.size(),
                                       nullptr, &state.lists);
  orient_from_reference_in_order<ConcurrencyTag>(particles, state.oriented, reference_normals, reference_index, k_ref,
                                                 h, redo_order);
  for_each_index<ConcurrencyTag>(n, [&](std::size_t i) {
    const Index* row = state.lists.row(i);
    bool changed = redo[i] != 0;
    for (std::size_t q = 0; q < stride && !changed; ++q) changed = redo[row[q]] != 0;
    redo_oapca[i] = changed ? 1 : 0;
  });
  redo_order.clear();
  for (Index i : order)
    if (redo_oapca[i]) redo_order.push_back(i);
  orientation_aware_pca_normals_on_lists<ConcurrencyTag>(particles, state.lists, state.oriented, particle_normals,
                                                         redo_order);
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_NORMAL_ESTIMATION_H
