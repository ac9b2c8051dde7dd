// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The WLOP / OAWLOP relaxation engine on local arrays (ALGORITHMS.md sections 1 and 2, decision 1).
// The public function ICon::wlop_simplify_and_regularize() and the iterative driver both
// call it: the driver keeps a Wlop_reference (the attracting set P, its grid and densities) and
// relaxes its alive particles with the static ones in every sum.
//
// Update of an alive particle x_i (Jacobi: every particle reads iteration k, writes k + 1), with
// R = `radius` (CGAL's `neighbor_radius`), h = 2 R the WLOP support, theta(r) = exp(-16 r^2 / h^2)
// = exp(-4 r^2 / R^2) (the same Gaussian as CGAL's for the same R):
//
//  Wlop_kernel::WLOP (corrected thesis Eq. 3.3, errata E1 and E2), sums over the ball of radius
//  wlop_support_cutoff * h = R (theta = e^-4 there; see the constant):
//    x_i <- sum_j p_j a_ij / sum_j a_ij + mu sum_{q != i} (x_i - x_q) b_iq / sum_q b_iq
//    a_ij = theta_OA(x_i, p_j) / (v_j r_ij),  b_iq = w_q theta(r_iq) / r_iq
//    (theta / r of the attraction is tabulated: Wlop_attraction_table)
//    v_j = 1 + sum_{l != j} theta(|p_j - p_l|)   (input density, once; option input_density)
//    w_q = 1 + sum_{q' != q} theta(|x_q - x_q'|) (particle density, every iteration, statics included)
//    theta_OA = theta if n_xi . n_pj > 0 else 0 (Eq. 3.4, orientation-aware mode only)
//    orientation-aware mode also restricts the repulsion of opposite-normal particles
//    (n_xi . n_xq <= 0) to the tangent plane of x_i (see the comment in wlop_relax)
//    r -> 0 guard: terms with r < wlop_coincident_ratio * h are skipped (coincident points: the
//    Weiszfeld step is singular there), and 1/r uses max(r, wlop_*_min_distance_ratio * h)
//    (ALGORITHMS.md 1.5-1.6). All relative to h: scale-invariant.
//
//  Wlop_kernel::CGAL_COMPATIBLE (CGAL 5.5.1, ALGORITHMS.md 1.4), sums over the ball of radius R:
//    exp(-4 d^2/R^2) attraction weight (no 1/r), optional 1/rho_j (input_density), theta/r^2
//    repulsion weighted by the self-inclusive sample density, CGAL's absolute epsilons (1e-10 on
//    squared distances, 1e-8 in rho_j, 1e-10 on weight sums) and its "fewer than 3 ball hits, no
//    repulsion" rule. Scale-dependent on purpose (that is CGAL's formula).
//
// Every stage runs through for_each_index<ConcurrencyTag> writing per-particle slots; nothing is
// reduced across particles, so the result is bit-identical for any tag and thread count.
//
// Evaluation of one sum: the ball is first gathered into a per-thread Ball_buffer (indices and
// squared distances, branch-free: most of the visited points are outside the ball), the Gaussian
// theta = exp(c r^2) is then evaluated over the whole buffer in one loop that GCC vectorises
// (fast_exp.h: within 1 ulp of std::exp, which no compiler vectorises without -ffast-math), and
// the weighted sums are accumulated last, in the buffer's order (the grid's, thread-independent).
#ifndef ICON_INTERNAL_WLOP_ENGINE_H
#define ICON_INTERNAL_WLOP_ENGINE_H

#include <Iterative_consolidation/Wlop_kernel.h>
#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/kernels.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/normal_estimation.h>
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/thread_buffers.h>
#include <Iterative_consolidation/internal/types.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <utility>
#include <vector>

namespace ICon {

namespace internal {

/// Terms closer than this fraction of h are treated as coincident and skipped (Wlop_kernel::WLOP).
constexpr double wlop_coincident_ratio = 1e-6;
/// r -> 0 guard of the L1 attraction weight theta / (v_j r): 1/r uses max(r, this * h), i.e. a
/// Huber-type weight, flat (mean-like) inside 0.2 h and L1 (Weiszfeld) beyond. Measured
/// (doc/Iterative_consolidation/wlop.md): with the lab code's 1e-3 clamp, particles that start on
/// input points stay stuck to single noisy points (mean distance to a noisy sphere 2x CGAL's);
/// 0.2 h gives 0.89x CGAL's distance and a lower CV; 0.3 h and more shrink curved surfaces.
constexpr double wlop_attraction_min_distance_ratio = 0.2;
/// r -> 0 guard of the repulsion weight w_q theta / r: 1/r uses max(r, this * h) (the lab code's
/// clamp, ALGORITHMS.md 1.5); a larger clamp weakens short-range repulsion and lets particles pair.
constexpr double wlop_repulsion_min_distance_ratio = 1e-3;
/// The WLOP sums run over the ball of radius wlop_support_cutoff * h = R (CGAL's ball), where
/// theta = e^-4 = 0.018; the tail beyond holds erfc(2) = 0.5% of the L1 weight mass of a uniform
/// surface sampling. Measured (doc/Iterative_consolidation/wlop.md) against 0.75 h (theta = e^-9)
/// and h: mean distance and CV within +-4% (either sign) on noisy sphere, torus and cow scan, thin
/// sheets identical, for 2.25x (4x) less work.
constexpr double wlop_support_cutoff = 0.5;
/// CGAL 5.5.1's absolute epsilons (CGAL_COMPATIBLE only; wlop_simplify_and_regularize_point_set.h).
constexpr double cgal_min_squared_distance = 1e-10;         // attraction and repulsion terms
constexpr double cgal_density_min_squared_distance = 1e-8;  // input density rho_j
constexpr double cgal_min_weight_sum = 1e-10;               // both sums
constexpr std::size_t cgal_min_repulsion_hits = 3;          // "fewer than 3 ball hits": no repulsion
/// The grid of the attracting set P has cells of the ball radius in y and z and a quarter of it in
/// x (Uniform_grid::build): the 9 rows of a ball query are clipped to the ball's chord in finer
/// steps, so fewer points outside the ball are tested. Measured on a 200k-point noisy sphere
/// (bench_wlop radius, 2 threads): relaxation 5% faster in CGAL_COMPATIBLE mode, 3% in OAWLOP,
/// than cubic cells (2: about half of that).
constexpr unsigned wlop_input_grid_x_subdivision = 4;
/// A relaxation has few alive particles when at most 1 / wlop_few_alive_divisor of its particles
/// are alive: then each iteration computes the particle densities w_q and the input densities v_j
/// only where the alive particles' sums read them (found by gathering their balls first) instead
/// of all of them, and the particle normals, after a first full estimate, only where they can
/// change (update_particle_normals()); the same values either way. At 1/8, with 5% of the points
/// as particles and 35 iterations, the extra gathers are at most 35 / 160 of the input's.
constexpr std::size_t wlop_few_alive_divisor = 8;
/// Default percentage of the points drawn as initial particles (CGAL's `select_percentage`).
constexpr double wlop_default_select_percentage = 5.0;
/// CGAL's default neighbor_radius: 8 times compute_average_spacing over 6 neighbours (ALGORITHMS.md 1.4).
constexpr double cgal_radius_over_spacing = 8.0;
constexpr std::size_t cgal_spacing_neighbors = 6;
/// Default number of WLOP iterations (CGAL's default; thesis E12).
constexpr unsigned wlop_default_iterations = 35;
/// Default repulsion weight mu (thesis, CGAL's hard-coded value).
constexpr double wlop_default_repulsion_weight = 0.45;
/// Default period (in iterations) of the particle normal re-estimation in orientation-aware mode,
/// chosen by measurement (doc/Iterative_consolidation/wlop.md): 10 gives the quality of periods 1
/// and 5 on every test shape (within 0.4%) with 4 Algorithm 2 passes per 35 iterations instead of 7.
constexpr unsigned wlop_default_normal_update_period = 10;
/// k of the particle PCA / OAPCA (ALGORITHMS.md 2.2: 16-20) and of the reference orientation
/// (Algorithm 2: 18 nearest input points).
constexpr std::size_t wlop_normal_neighbors = 20;
constexpr std::size_t wlop_reference_neighbors = reference_orientation_neighbors;

/// \brief The L1 attraction weight of Wlop_kernel::WLOP, tabulated in t = r^2 / R^2 in [0, 1]
/// (R = h / 2 = the ball radius of the sums):
///   g(t) = exp(-4 t) / max(sqrt(t), 2 * wlop_attraction_min_distance_ratio)
/// = R * theta(r) / max(r, wlop_attraction_min_distance_ratio * h). The common factor 1/R cancels in
/// the normalised sum. Linear interpolation on 12800 intervals, with the clamp's kink (t = 0.16) on
/// a node: relative error below 1e-7 (checked in test_wlop.cpp), 3-4x cheaper than exp + sqrt +
/// division. A pure function of t: scale-invariant and identical on every thread.
class Wlop_attraction_table {
 public:
  static constexpr std::size_t intervals = 12800;  // 0.16 * 12800 = 2048: the kink is a node
  Wlop_attraction_table() : values_(intervals + 2) {
    const double clamp = 2.0 * wlop_attraction_min_distance_ratio;  // sqrt(t) clamp, 0.4
    for (std::size_t i = 0; i < values_.size(); ++i) values_[i] = exact(double(i) / double(intervals), clamp);
  }
  static double exact(double t, double clamp = 2.0 * wlop_attraction_min_distance_ratio) {
    return std::exp(-4.0 * t) / std::max(std::sqrt(t), clamp);
  }
  /// g(t) for t in [0, 1] (the ball); t > 1 (rounding at the ball's boundary) reads g(1).
  double operator()(double t) const { return evaluate(values_.data(), t); }
  /// The node values (intervals + 2 of them), for hot loops that evaluate g without a reference.
  const double* data() const { return values_.data(); }
  /// Same as operator() on the raw node array of data().
  static double evaluate(const double* values, double t) {
    const double u = (t < 1.0 ? t : 1.0) * double(intervals);
    const std::size_t i = std::size_t(u);
    const double f = u - double(i);
    return values[i] + f * (values[i + 1] - values[i]);
  }
  static const Wlop_attraction_table& instance() {
    static const Wlop_attraction_table table;
    return table;
  }

 private:
  std::vector<double> values_;
};

/// Settings of one relaxation (the public function fills them from named parameters).
struct Wlop_settings {
  Wlop_kernel kernel = Wlop_kernel::WLOP;
  double radius = 0.0;                                      ///< R > 0; the WLOP support is h = 2R
  double repulsion_weight = wlop_default_repulsion_weight;  ///< mu in [0, 0.5)
  unsigned iterations = wlop_default_iterations;
  bool orientation_aware = false;                                     ///< Eq. 3.4 gate (needs reference normals)
  unsigned normal_update_period = wlop_default_normal_update_period;  ///< >= 1
  bool input_density = true;  ///< divide by v_j (wlop) / rho_j (CGAL_COMPATIBLE)
  std::size_t normal_neighbors = wlop_normal_neighbors;
  std::size_t reference_neighbors = wlop_reference_neighbors;
  /// Few alive particles (see wlop_few_alive_divisor): at most 1 / few_alive_divisor of them alive;
  /// 0: never (every density computed; the same result, for the tests).
  std::size_t few_alive_divisor = wlop_few_alive_divisor;

  /// h: the WLOP support (2R), or R for CGAL_COMPATIBLE.
  double support() const { return kernel == Wlop_kernel::WLOP ? 2.0 * radius : radius; }
  /// Radius of the ball every sum runs over: wlop_support_cutoff * h, or R for CGAL_COMPATIBLE.
  double ball_radius() const { return kernel == Wlop_kernel::WLOP ? wlop_support_cutoff * 2.0 * radius : radius; }
};

/// The per-thread gather buffers of a relaxation.
using Wlop_thread_buffers = Per_thread<Ball_buffer>;

/// The attracting set P of a relaxation: points (and normals) stored in grid cell order (so that
/// the ball sums read memory sequentially), its grid (also the kNN index of the particle normal
/// orientation: Grid_knn_cursor) and the inverse input densities. Build once, relax any number of
/// particle sets against it.
///
/// The densities are computed on demand (wlop_relax asks for those its alive particles read):
/// every point's density is the same function of P whenever it is computed, so a relaxation of a
/// few alive particles among static ones (the driver's later iterations: 27 of 9 799 on the 200k
/// bench scan) need not pay for all of them (benchmarks.md, session 22).
class Wlop_reference {
 public:
  /// Copies `points` (and `normals`, may be null) and prepares the sums of `s` (kernel, radius,
  /// input_density). `normals` are needed for the orientation-aware gate and for particle normals.
  template <typename ConcurrencyTag>
  void build(const Vec3_array& points, const Vec3_array* normals, const Wlop_settings& s) {
    kernel_ = s.kernel;
    radius_ = s.radius;
    support_ = s.support();
    ball_ = s.ball_radius();
    // Grid once on the caller's order, then permute into cell order and rebuild: the stable
    // counting sort then keeps that order, so grid index == array index.
    grid_.build(points.data(), points.size(), ball_, wlop_input_grid_x_subdivision);
    const auto& order = grid_.indices_in_cell_order();
    points_.resize(points.size());
    for (std::size_t k = 0; k < order.size(); ++k) points_[k] = points[order[k]];
    if (normals) {
      normals_.resize(points.size());
      for (std::size_t k = 0; k < order.size(); ++k) normals_[k] = (*normals)[order[k]];
    } else {
      normals_.clear();
    }
    grid_.build(points_.data(), points_.size(), ball_, wlop_input_grid_x_subdivision);

    inverse_density_.clear();
    density_ready_.clear();
    all_densities_ready_ = !s.input_density;
    if (!s.input_density) return;
    inverse_density_.assign(points_.size(), 1.0);
    density_ready_.assign(points_.size(), 0);
  }

  /// Computes the inverse densities of every point not computed yet.
  template <typename ConcurrencyTag>
  void compute_all_densities() {
    if (all_densities_ready_) return;
    Wlop_thread_buffers buffers;
    for_each_index<ConcurrencyTag>(points_.size(), [&](std::size_t j) {
      if (!density_ready_[j]) compute_density(Index(j), buffers.local());
    });
    all_densities_ready_ = true;
  }

  /// Computes the inverse densities of the points `which` (distinct indices) not computed yet.
  template <typename ConcurrencyTag>
  void compute_densities(const std::vector<Index>& which) {
    if (all_densities_ready_) return;
    Wlop_thread_buffers buffers;
    for_each_index<ConcurrencyTag>(which.size(), [&](std::size_t k) {
      if (!density_ready_[which[k]]) compute_density(which[k], buffers.local());
    });
  }

  /// Whether the inverse density of point j is computed (or not needed: no input_density).
  bool density_ready(Index j) const { return all_densities_ready_ || density_ready_[j] != 0; }

  const Vec3_array& points() const { return points_; }
  const Vec3_array& normals() const { return normals_; }
  bool has_normals() const { return !normals_.empty(); }
  const Uniform_grid& grid() const { return grid_; }
  /// Inverse densities (empty without input_density); only those computed are meaningful.
  const std::vector<double>& inverse_density() const { return inverse_density_; }
  Wlop_kernel kernel() const { return kernel_; }
  double radius() const { return radius_; }

 private:
  // v_j = 1 + sum_{l != j} theta(|p_j - p_l|) (WLOP) or CGAL's rho_j, over the ball of the sums.
  void compute_density(Index j, Ball_buffer& buf) {
    if (kernel_ == Wlop_kernel::CGAL_COMPATIBLE) {
      grid_.gather_in_ball(points_[j], radius_, Uniform_grid::no_index, cgal_density_min_squared_distance, buf);
      inverse_density_[j] = 1.0 / gaussian_weights(buf, theta_coefficient_of_radius(radius_), 1.0);
    } else {
      grid_.gather_in_ball(points_[j], ball_, j, 0.0, buf);
      inverse_density_[j] = 1.0 / gaussian_weights(buf, theta_coefficient(support_), 1.0);
    }
    density_ready_[j] = 1;
  }

  Wlop_kernel kernel_ = Wlop_kernel::WLOP;
  double radius_ = 0.0, support_ = 0.0, ball_ = 0.0;
  Vec3_array points_, normals_;
  Uniform_grid grid_;
  std::vector<double> inverse_density_;
  std::vector<std::uint8_t> density_ready_;  // per point (written by one task per point)
  bool all_densities_ready_ = true;
};

/// Normals of `particles` by Algorithm 2 (PCA among particles, sign from the reference normals,
/// one OAPCA pass), h = support. The 18 nearest reference points come from the reference grid
/// (the same neighbours as a kd-tree's; measured as fast, and no kd-tree over P to build: 27 ms and
/// 32 bytes per input point saved on the 200k benchmark).
/// With `state` and `moved` and a state filled by an earlier call on the same particles: only the
/// particles flagged in `moved` have moved since, and only the normals that can change are redone
/// (update_particle_normals(): the same result). With `state` only: a full estimate that fills it.
template <typename ConcurrencyTag>
void wlop_particle_normals(const Vec3_array& particles, Wlop_reference& ref, const Wlop_settings& s,
                           Kd_tree& particle_tree, Vec3_array& normals, Particle_normal_state* state = nullptr,
                           const std::vector<std::uint8_t>* moved = nullptr) {
  particle_tree.build<ConcurrencyTag>(particles.data(), particles.size());
  if (state && moved && !state->lists.index.empty())
    update_particle_normals<ConcurrencyTag>(particles, particle_tree, *moved, s.normal_neighbors, ref.normals(),
                                            ref.grid(), s.reference_neighbors, 2.0 * s.radius, *state, normals);
  else
    estimate_particle_normals<ConcurrencyTag>(particles, particle_tree, s.normal_neighbors, ref.normals(), ref.grid(),
                                              s.reference_neighbors, 2.0 * s.radius, normals, state);
}

static_assert(sizeof(Vec3) == 3 * sizeof(double), "the hot loops read Vec3 arrays as packed doubles");

/// Weighted sum of points and of weights, in scalars (kept in registers by the hot loops).
struct Accumulator {
  double x = 0.0, y = 0.0, z = 0.0, s = 0.0;
  void add(const double* p, double weight) {
    x += p[0] * weight;
    y += p[1] * weight;
    z += p[2] * weight;
    s += weight;
  }
};

/// \brief Relaxes `particles` against `ref` for `s.iterations` Jacobi iterations.
///
/// `is_static` (empty: all alive) flags particles that stay fixed but count in the repulsion sums
/// and in the densities w_q. `particle_normals`: in orientation-aware mode, the particles' current
/// normals (empty: estimated first by Algorithm 2); they are re-estimated every
/// `s.normal_update_period` iterations and once more at the end. Outside orientation-aware mode
/// they are only computed at the end, and only when `want_normals` (needs reference normals).
/// `progress` is reported after every iteration from the calling thread; a cancel returns false
/// and leaves `particles` and `particle_normals` unchanged. Returns true when done.
/// Preconditions (checked by the callers): s.radius > 0, mu in [0, 0.5), finite coordinates,
/// ref built with the same kernel and radius, reference normals present when orientation-aware.
template <typename ConcurrencyTag>
bool wlop_relax(Wlop_reference& ref, Vec3_array& particles, Vec3_array& particle_normals,
                const std::vector<std::uint8_t>& is_static, const Wlop_settings& s, bool want_normals,
                Progress& progress) {
  const std::size_t m = particles.size();
  const bool oa = s.orientation_aware && ref.has_normals();
  const bool cgal = s.kernel == Wlop_kernel::CGAL_COMPATIBLE;
  const double R = s.radius;
  const double h = s.support();
  const double ball = s.ball_radius();  // radius of every sum
  const double mu = s.repulsion_weight;
  const bool statics = !is_static.empty();

  const std::size_t alive_count =
      statics ? std::size_t(std::count(is_static.begin(), is_static.end(), std::uint8_t(0))) : m;
  // Few alive particles (wlop_few_alive_divisor): the input densities and the particle densities
  // are computed only where the alive particles' sums read them, found by the same gathers, and
  // the particle normals, after a first full estimate, only where they can change.
  const bool few_alive = s.few_alive_divisor > 0 && alive_count * s.few_alive_divisor <= m;

  Vec3_array cur = particles, next = particles;
  Vec3_array normals;
  Kd_tree particle_tree;
  Particle_normal_state normal_state;  // few alive: what the last estimate computed
  std::vector<std::uint8_t> alive_flags;
  if (few_alive)
    for (std::size_t i = 0; i < m; ++i) alive_flags.push_back(is_static[i] ? 0 : 1);
  auto estimate_normals = [&] {
    if (few_alive)
      wlop_particle_normals<ConcurrencyTag>(cur, ref, s, particle_tree, normals, &normal_state, &alive_flags);
    else
      wlop_particle_normals<ConcurrencyTag>(cur, ref, s, particle_tree, normals);
  };
  if (oa) {
    if (particle_normals.size() == m)
      normals = particle_normals;
    else
      estimate_normals();
  }

  // Alive particles, listed in particle-grid cell order each iteration (neighbouring queries touch
  // neighbouring memory); results go to per-particle slots, so the order never changes the bits.
  std::vector<Index> alive_order;
  alive_order.reserve(m);
  Uniform_grid particle_grid;
  std::vector<double> w(m, 1.0);
  Wlop_thread_buffers buffers;

  const Vec3_array& P = ref.points();
  const Vec3_array& PN = ref.normals();
  const std::vector<double>& inv_v = ref.inverse_density();
  const bool use_v = !inv_v.empty();
  const Uniform_grid& input_grid = ref.grid();
  if (use_v && !few_alive) ref.template compute_all_densities<ConcurrencyTag>();
  std::vector<std::atomic<std::uint8_t>> wanted(few_alive ? std::max(P.size(), m) : 0);
  for (auto& f : wanted) f.store(0, std::memory_order_relaxed);
  std::vector<Index> wanted_list;
  // The indices flagged in `wanted`, in increasing order, flags cleared.
  auto take_wanted = [&](std::size_t n) {
    wanted_list.clear();
    for (std::size_t j = 0; j < n; ++j)
      if (wanted[j].load(std::memory_order_relaxed)) {
        wanted_list.push_back(Index(j));
        wanted[j].store(0, std::memory_order_relaxed);
      }
  };

  const double c_theta = cgal ? theta_coefficient_of_radius(R) : theta_coefficient(h);  // theta = exp(c r^2)
  const double skip2 = cgal ? cgal_min_squared_distance : (wlop_coincident_ratio * h) * (wlop_coincident_ratio * h);
  const double* g_data = Wlop_attraction_table::instance().data();  // R theta / max(r, 0.2 h)
  const double* P_data = P.empty() ? nullptr : P[0].data();         // Vec3 arrays: 3 doubles each
  const double* PN_data = PN.empty() ? nullptr : PN[0].data();
  const double* inv_v_data = use_v ? inv_v.data() : nullptr;
  const double inv_R2 = 1.0 / (R * R);
  const double r_min_b = wlop_repulsion_min_distance_ratio * h;

  // The balls of the sums of an alive particle (the same calls wherever its terms are read).
  auto attraction_gather = [&](const Vec3& x, Ball_buffer& buf) {
    return input_grid.gather_in_ball(x, ball, Uniform_grid::no_index, skip2, buf);
  };
  auto repulsion_gather = [&](Index i, Ball_buffer& buf) {
    return particle_grid.gather_in_ball(cur[i], ball, cgal ? Uniform_grid::no_index : i, skip2, buf);
  };

  for (unsigned it = 0; it < s.iterations; ++it) {
    if (oa && it > 0 && it % s.normal_update_period == 0) estimate_normals();

    particle_grid.build(cur.data(), m, ball);
    alive_order.clear();
    for (Index i : particle_grid.indices_in_cell_order())
      if (!statics || !is_static[i]) alive_order.push_back(i);

    // Particle densities w_q (statics weigh on the alive ones).
    // CGAL: self included (d = 0 adds exp(0) = 1); WLOP: self excluded.
    auto particle_density = [&](std::size_t q) {
      Ball_buffer& buf = buffers.local();
      particle_grid.gather_in_ball(cur[q], ball, cgal ? Uniform_grid::no_index : Index(q), 0.0, buf);
      w[q] = gaussian_weights(buf, c_theta, 1.0);
    };
    if (few_alive) {
      // Only the w_q that the alive particles' repulsion sums read, and the input densities their
      // attraction sums read that are not computed yet.
      for_each_index<ConcurrencyTag>(alive_order.size(), [&](std::size_t k) {
        const Index i = alive_order[k];
        Ball_buffer& buf = buffers.local();
        repulsion_gather(i, buf);
        for (std::size_t e = 0; e < buf.size(); ++e) wanted[buf.indices()[e]].store(1, std::memory_order_relaxed);
      });
      take_wanted(m);
      for_each_index<ConcurrencyTag>(wanted_list.size(), [&](std::size_t k) { particle_density(wanted_list[k]); });
      if (use_v) {
        for_each_index<ConcurrencyTag>(alive_order.size(), [&](std::size_t k) {
          Ball_buffer& buf = buffers.local();
          attraction_gather(cur[alive_order[k]], buf);
          for (std::size_t e = 0; e < buf.size(); ++e) {
            const Index j = buf.indices()[e];
            if (!ref.density_ready(j)) wanted[j].store(1, std::memory_order_relaxed);
          }
        });
        take_wanted(P.size());
        ref.template compute_densities<ConcurrencyTag>(wanted_list);
      }
    } else {
      for_each_index<ConcurrencyTag>(m, particle_density);
    }

    if (cgal) {
      for_each_index<ConcurrencyTag>(
          alive_order.size(),
          [&](std::size_t k) {
            const Index i = alive_order[k];
            const Vec3 x = cur[i];
            // Attraction: Gaussian mean of the input points in the ball of radius R, terms closer
            // than CGAL's epsilon dropped (no hit left: weight_sum = 0, average = x). Scalar
            // accumulators keep the loop in registers.
            Ball_buffer& buf = buffers.local();
            attraction_gather(x, buf);
            gaussian_weights(buf, c_theta, 0.0);
            const Index* ids = buf.indices();
            const double* theta = buf.values();
            const std::size_t n = buf.size();
            Accumulator acc;
            if (use_v) {
              for (std::size_t e = 0; e < n; ++e)
                acc.add(P_data + 3 * std::size_t(ids[e]), theta[e] * inv_v_data[ids[e]]);
            } else {
              for (std::size_t e = 0; e < n; ++e) acc.add(P_data + 3 * std::size_t(ids[e]), theta[e]);
            }
            Vec3 average(acc.x, acc.y, acc.z);
            const double weight_sum = acc.s;
            if (weight_sum < cgal_min_weight_sum)
              average = x;
            else
              average = average / weight_sum;
            // Repulsion: theta / r^2 times the sample density, self among the ball hits.
            const std::size_t sample_hits = repulsion_gather(i, buf);
            gaussian_weights(buf, c_theta, 0.0);
            Vec3 repulsion = Vec3::Zero();
            double repulsion_sum = 0.0;
            for (std::size_t e = 0; e < buf.size(); ++e) {
              const Index q = buf.indices()[e];
              const double inv = 1.0 / std::sqrt(buf.squared_distances()[e]);
              const double weight = buf.values()[e] * (inv * inv) * w[q];
              repulsion_sum += weight;
              repulsion += (x - cur[q]) * weight;
            }
            if (sample_hits < cgal_min_repulsion_hits || repulsion_sum < cgal_min_weight_sum)
              repulsion.setZero();
            else
              repulsion = repulsion / repulsion_sum;
            next[i] = average + mu * repulsion;
          },
          64);
    } else {
      for_each_index<ConcurrencyTag>(
          alive_order.size(),
          [&](std::size_t k) {
            const Index i = alive_order[k];
            const Vec3 x = cur[i];
            // Attraction: L1 (Weiszfeld) step, theta_OA / (v_j r) (tabulated), sums of p_j - x
            // (translation-exact), coincident terms dropped by the gather. Scalar accumulators and
            // raw pointers keep the loop in registers.
            Ball_buffer& buf = buffers.local();
            attraction_gather(x, buf);
            const Index* ids = buf.indices();
            const double* d2s = buf.squared_distances();
            const std::size_t n = buf.size();
            Accumulator acc;
            const double qx = x.x(), qy = x.y(), qz = x.z();
            auto add = [&acc, qx, qy, qz](const double* p, double a) {
              acc.x += (p[0] - qx) * a;
              acc.y += (p[1] - qy) * a;
              acc.z += (p[2] - qz) * a;
              acc.s += a;
            };
            const double nx0 = oa ? normals[i].x() : 0.0, nx1 = oa ? normals[i].y() : 0.0,
                         nx2 = oa ? normals[i].z() : 0.0;
            for (std::size_t e = 0; e < n; ++e) {
              const std::size_t j = ids[e];
              if (oa) {
                const double* nj = PN_data + 3 * j;
                if (nx0 * nj[0] + nx1 * nj[1] + nx2 * nj[2] <= 0.0) continue;  // Eq. 3.4 gate
              }
              double a = Wlop_attraction_table::evaluate(g_data, d2s[e] * inv_R2);
              if (use_v) a *= inv_v_data[j];
              add(P_data + 3 * j, a);
            }
            const Vec3 attraction(acc.x, acc.y, acc.z);
            const double a_sum = acc.s;
            Vec3 target = x;
            if (a_sum > 0.0) target += attraction / a_sum;
            // Repulsion: w_q theta / r over the other particles (alive and static). Orientation-aware
            // mode: a particle of the opposite sheet (n_i . n_q <= 0) repels only within the tangent
            // plane of x_i, so that it spaces the sheets' particles without pushing x_i off its own
            // sheet (extension of Eq. 3.4, measured in the manual).
            repulsion_gather(i, buf);
            gaussian_weights(buf, c_theta, 0.0);
            Vec3 repulsion = Vec3::Zero();
            double b_sum = 0.0;
            const Vec3 nx = oa ? normals[i] : Vec3::Zero();
            for (std::size_t e = 0; e < buf.size(); ++e) {
              const Index q = buf.indices()[e];
              const double b = w[q] * buf.values()[e] / std::max(std::sqrt(buf.squared_distances()[e]), r_min_b);
              b_sum += b;
              const Vec3 d = x - cur[q];
              if (!oa || nx.dot(normals[q]) > 0.0)
                repulsion += d * b;
              else
                repulsion += (d - nx * nx.dot(d)) * b;
            }
            if (b_sum > 0.0) target += (mu / b_sum) * repulsion;
            next[i] = target;
          },
          64);
    }
    std::swap(cur, next);  // statics hold the same value in both buffers
    if (!progress.report(double(it + 1) / double(s.iterations + (want_normals || oa ? 1 : 0)))) return false;
  }

  if (oa || (want_normals && ref.has_normals())) estimate_normals();
  if (!progress.report(1.0)) return false;
  particles.swap(cur);
  if (oa || (want_normals && ref.has_normals())) particle_normals.swap(normals);
  return true;
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_WLOP_ENGINE_H
