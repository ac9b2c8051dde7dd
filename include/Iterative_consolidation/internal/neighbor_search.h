// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Internal neighbour search over a contiguous array of Vec3 (DESIGN.md section 6):
//
//  - Uniform_grid: fixed-radius ball queries (WLOP, APSS, refinement). A CSR grid: points sorted by
//    cell with a stable counting sort, one offsets array. Dense cell index when the bounding box
//    allows it, hashed cell index otherwise (planar, linear or sparse sets of any size).
//  - Kd_tree: k-nearest-neighbour queries (PCA, mean-shift, spacing, orientation). A flat
//    nanoflann-style tree, median split on the widest axis, the k best in a caller-owned buffer
//    (sorted insertion for small k, a bounded max-heap for large k).
//  - Nearest_distance_tree (nearest_distance_tree.h, included at the end): the exact nearest
//    distance for queries far from the set (bounds by exact node boxes), used by shape modelling.
//
// Both are built from `const Vec3*` + count, copy the points they need (so the caller may move or
// free its array after build), never allocate in a query once the caller's buffers are warm, and
// are safe to query concurrently from several threads through const methods once built.
// Distances are always `squared_distance()` below, so results are bit-identical to a brute-force
// loop using the same function.
// Precondition everywhere: coordinates and query points are finite (operators validate input first).
#ifndef ICON_INTERNAL_NEIGHBOR_SEARCH_H
#define ICON_INTERNAL_NEIGHBOR_SEARCH_H

#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/types.h>

#include <CGAL/tags.h>

#ifdef CGAL_LINKED_WITH_TBB
#include <tbb/parallel_invoke.h>
#endif

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

namespace ICon {
namespace internal {

/// Squared Euclidean distance, summed in the order x, y, z. Every engine in this file uses exactly
/// this expression, so a brute-force loop calling it reproduces their distances bit for bit.
inline double squared_distance(const Vec3& a, const Vec3& b) {
  const double dx = a.x() - b.x();
  const double dy = a.y() - b.y();
  const double dz = a.z() - b.z();
  return dx * dx + dy * dy + dz * dz;
}

// =====================================================================================================
// Uniform grid
// =====================================================================================================

/// \brief Caller-owned, reusable result buffer of Uniform_grid::gather_in_ball() (one per thread).
///
/// Holds the reported points' indices and squared distances as two packed arrays, plus a scratch
/// array of the same length for the caller's per-point values (kernel weights), so that a kernel
/// can be evaluated over the whole ball in one vectorisable loop. Storage grows to the largest
/// ball gathered and is then reused: no allocation per query after warm-up.
class Ball_buffer {
 public:
  std::size_t size() const { return n_; }
  bool empty() const { return n_ == 0; }
  const Index* indices() const { return ids_.data(); }
  const double* squared_distances() const { return d2_.data(); }
  /// Scratch: size() doubles the caller may overwrite (kept until the next gather).
  double* values() { return values_.data(); }

 private:
  friend class Uniform_grid;
  // Makes room for `more` further entries (written before they are tested, see Uniform_grid).
  void reserve_more(std::size_t more) {
    if (n_ + more <= ids_.size()) return;
    const std::size_t cap = std::max(2 * ids_.size(), n_ + more);
    ids_.resize(cap);
    d2_.resize(cap);
    values_.resize(cap);
  }
  std::vector<Index> ids_;
  std::vector<double> d2_, values_;
  std::size_t n_ = 0;
};

/// \brief CSR uniform grid for fixed-radius ball queries.
///
/// Build: O(n) time (bounding box, cell of every point, stable counting sort by cell), memory
/// O(n + dense cells). The dense index is used only while it has at most
/// `max(dense_cells_per_point * n, min_dense_cells)` cells; otherwise cells are addressed through an
/// open-addressing hash table over the non-empty cells, so memory stays O(n) for any shape (a 1M-point
/// tilted plane or diagonal line does not allocate a huge dense grid).
/// `build()` reuses every buffer: rebuilding for particles that moved costs no allocation unless the
/// point count or the grid grows.
///
/// Query: visits the cells overlapping the cube [q - r, q + r]^3 (the rows of cells along x, each
/// clipped to the ball, see `visit_rows`; a dense row is one run of points, a hashed one a run per
/// non-empty cell) and tests each of their points,
/// O(cells visited + points in them); when the cube covers more cells than are non-empty (huge
/// radius) the non-empty cells are scanned instead, so a query never costs more than O(n + cells).
/// No allocation.
///
/// Thread-safety: `build()` is not; const members may be called concurrently once built.
class Uniform_grid {
 public:
  /// Dense cells allowed per point before switching to the hashed cell index (a hashed query looks
  /// up each cell of its rows). 16 keeps the grid of WLOP's particles dense on the 1M bench scan
  /// (49 740 particles in 509 000 cells: hashed at 8, their gathers took 0.8 s more of the run's
  /// 5.6 s of WLOP; benchmarks.md, session 17), while capping the offsets array at 64 bytes per
  /// point; a 1M-point scan's own grids need 1-5 cells per point.
  static constexpr double dense_cells_per_point = 16.0;
  /// Small sets may always use a dense grid of this many cells (256 KiB of offsets).
  static constexpr std::size_t min_dense_cells = std::size_t(1) << 16;
  /// Cells per axis are capped at 2^21 so that a cell key packs into 63 bits; a requested cell size
  /// smaller than extent / (2^21 - 8) (e.g. 0 for radius-0 queries) is enlarged, which only costs a
  /// few extra distance tests.
  static constexpr std::int64_t max_cells_per_axis = std::int64_t(1) << 21;

  Uniform_grid() = default;
  Uniform_grid(const Vec3* points, std::size_t n, double cell_size, unsigned x_subdivision = 1) {
    build(points, n, cell_size, x_subdivision);
  }

  /// Builds (or rebuilds, reusing buffers) the grid over `points[0..n)` with cells of side
  /// `cell_size` in y and z, normally the query radius, and `cell_size / x_subdivision` in x.
  /// Queries of any radius are correct; radius == cell size is the fast case (9 rows of cells).
  /// A row of cells along x is one contiguous run of points, clipped to the ball's chord, so
  /// thinner x cells (x_subdivision 2-4) scan fewer points outside the ball for the same number of
  /// rows, at the price of x_subdivision times more dense cells. Non-positive or too small sizes
  /// are enlarged (see `max_cells_per_axis`); if all points coincide any positive size is used.
  /// O(n) time; the points are copied in cell order, `points` need not outlive the grid.
  void build(const Vec3* points, std::size_t n, double cell_size, unsigned x_subdivision = 1) {
    assert(n < std::size_t(std::numeric_limits<Index>::max()));
    n_ = n;
    cell_count_ = 0;
    if (n == 0) {
      dims_[0] = dims_[1] = dims_[2] = 0;
      return;
    }
    Vec3 lo = points[0], hi = points[0];
    for (std::size_t i = 1; i < n; ++i) {
      lo = lo.cwiseMin(points[i]);
      hi = hi.cwiseMax(points[i]);
    }
    origin_ = lo;
    const double extent = (hi - lo).maxCoeff();
    double c = cell_size;
    const double min_c = extent / double(max_cells_per_axis - 8);
    if (!(c >= min_c)) c = min_c;  // also catches NaN
    if (!(c > 0.0) || !std::isfinite(1.0 / c)) c = (extent > 0.0 ? extent : 1.0);
    cell_size_ = c;
    double cx = c / double(std::max(x_subdivision, 1u));
    if (!(cx >= min_c)) cx = min_c;
    if (!(cx > 0.0) || !std::isfinite(1.0 / cx)) cx = c;
    inv_cell_[0] = 1.0 / cx;
    inv_cell_[1] = inv_cell_[2] = 1.0 / c;

    double total = 1.0;
    for (int d = 0; d < 3; ++d) {
      dims_[d] = std::min<std::int64_t>(std::int64_t(raw_coord(hi[d], d)) + 1, max_cells_per_axis);
      total *= double(dims_[d]);
    }
    const double dense_budget = std::max(dense_cells_per_point * double(n), double(min_dense_cells));
    hashed_ = !(total <= dense_budget && total < double(std::numeric_limits<Index>::max() - 1));

    // Cell id of every point: dense linear index, or id of first appearance in the hash table
    // (a deterministic function of the point order).
    cell_of_.resize(n);
    if (!hashed_) {
      cell_count_ = std::size_t(total);
      for (std::size_t i = 0; i < n; ++i) {
        std::int64_t c3[3];
        point_cell(points[i], c3);
        cell_of_[i] = Index(c3[0] + dims_[0] * (c3[1] + dims_[1] * c3[2]));
      }
    } else {
      reset_table(2 * n);
      cell_keys_.clear();
      for (std::size_t i = 0; i < n; ++i) {
        std::int64_t c3[3];
        point_cell(points[i], c3);
        cell_of_[i] = insert_key(pack(c3));
      }
      cell_count_ = cell_keys_.size();
      // Re-index into a table sized for the non-empty cells: smaller, so more cache-friendly.
      if (table_size_for(2 * cell_count_) < table_keys_.size()) {
        reset_table(2 * cell_count_);
        for (Index id = 0; id < Index(cell_count_); ++id) place_key(cell_keys_[id], id);
      }
    }

    // Stable counting sort by cell: within a cell, points keep increasing original index.
    // offsets_[c] first holds the end of cell c; scattering backwards decrements it to the start,
    // which keeps the sort stable without a second cursor array.
    offsets_.assign(cell_count_ + 1, 0);
    for (std::size_t i = 0; i < n; ++i) ++offsets_[cell_of_[i]];
    for (std::size_t cidx = 1; cidx < cell_count_; ++cidx) offsets_[cidx] += offsets_[cidx - 1];
    offsets_[cell_count_] = Index(n);
    sorted_x_.resize(n);
    sorted_y_.resize(n);
    sorted_z_.resize(n);
    sorted_ids_.resize(n);
    for (std::size_t i = n; i-- > 0;) {
      const Index pos = --offsets_[cell_of_[i]];
      sorted_x_[pos] = points[i].x();
      sorted_y_[pos] = points[i].y();
      sorted_z_[pos] = points[i].z();
      sorted_ids_[pos] = Index(i);
    }
  }

  /// Calls `f(Index i, double squared_distance)` for every point i with
  /// `squared_distance(points[i], q) <= radius * radius` (inclusive: radius 0 reports the points
  /// equal to q; negative or NaN radius reports nothing). Each point is reported once.
  ///
  /// Order: cell by cell in increasing (z, y, x) cell coordinates (when the hashed index meets a
  /// cube of more cells than are non-empty, cells in order of first appearance in the point array
  /// instead), and within a cell by increasing original index. It depends only on the point array,
  /// the cell size, q and radius: never on threads or timing. It is *not* sorted by distance or
  /// index; sort if you need that.
  /// Complexity: see the class. Thread-safe (const). No allocation.
  template <class F>
  void for_each_in_ball(const Vec3& q, double radius, F&& f) const {
    visit_ball(q, radius, [&](Index i, double d2) { f(i, d2); });
  }

  /// As `for_each_in_ball()`, but never reports the index `self` (the query's own point; its
  /// duplicates at other indices are reported).
  template <class F>
  void for_each_in_ball_excluding(const Vec3& q, Index self, double radius, F&& f) const {
    visit_ball(q, radius, [&](Index i, double d2) {
      if (i != self) f(i, d2);
    });
  }

  /// Number of points with squared distance <= radius^2 to q. O(as a query), thread-safe.
  std::size_t count_in_ball(const Vec3& q, double radius) const {
    std::size_t count = 0;
    visit_ball(q, radius, [&](Index, double) { ++count; });
    return count;
  }

  /// Ball query into a buffer: replaces the content of `out` with the points i != `self` (pass
  /// `no_index` to keep all) with `min_squared_distance <= squared_distance(points[i], q) <= radius^2`,
  /// in the order of `for_each_in_ball()`; returns how many points i != self lie in the ball, those
  /// closer than min_squared_distance included (CGAL's "ball hits"). Same exactness and
  /// complexity as `for_each_in_ball()`; it is branch-free per point (the in-ball test of a surface
  /// sampling fails for about 2/3 of the visited points, unpredictably), which is why it is faster
  /// than the callback form when the caller then evaluates a kernel over the buffer (in a hashed
  /// grid, per cell rather than per row).
  /// Thread-safe (const); no allocation once `out` has grown to the largest ball.
  std::size_t gather_in_ball(const Vec3& q, double radius, Index self, double min_squared_distance,
                             Ball_buffer& out) const {
    out.n_ = 0;
    std::size_t hits = 0;
    const double r2 = radius * radius, lo2 = min_squared_distance;
    {
      const double qx = q.x(), qy = q.y(), qz = q.z();
      visit_rows(q, radius, [&, qx, qy, qz, r2, lo2, self](Index begin, Index end) {
        // Two passes over the row, locals only (stores through the buffer could alias captured
        // references): (1) the squared distances of the whole run into the free tail of the
        // buffer, a loop that vectorises on the coordinate arrays; (2) in-place compaction of the
        // entries that pass, written unconditionally and kept by advancing n, so there is no
        // branch on the in-ball test (measured: 20% faster WLOP than a 64-bit mask of the test
        // followed by one copy per set bit). Pass 2 writes slot n <= the slot it reads: never ahead.
        const std::size_t len = end - begin, n0 = out.n_;
        out.reserve_more(len);
        Index* ids = out.ids_.data();
        double* d2s = out.d2_.data();
        const double* xs = sorted_x_.data() + begin;
        const double* ys = sorted_y_.data() + begin;
        const double* zs = sorted_z_.data() + begin;
        double* row_d2 = d2s + n0;
        for (std::size_t k = 0; k < len; ++k) {
          const double dx = xs[k] - qx, dy = ys[k] - qy, dz = zs[k] - qz;
          row_d2[k] = dx * dx + dy * dy + dz * dz;  // == squared_distance(point, q)
        }
        const Index* sid = sorted_ids_.data() + begin;
        std::size_t n = n0, row_hits = 0;
        for (std::size_t k = 0; k < len; ++k) {
          const double d2 = row_d2[k];
          const Index id = sid[k];
          ids[n] = id;
          d2s[n] = d2;
          const bool in = (d2 <= r2) & (id != self);
          row_hits += in;
          n += in & (d2 >= lo2);
        }
        out.n_ = n;
        hits += row_hits;
      });
    }
    return hits;
  }

  /// "No index excluded" for `gather_in_ball()`.
  static constexpr Index no_index = std::numeric_limits<Index>::max();

  std::size_t size() const { return n_; }
  bool empty() const { return n_ == 0; }
  /// The cell size actually used (after the enlargements documented in `build()`).
  double cell_size() const { return cell_size_; }
  /// True when the cells are addressed through the hash table rather than a dense array.
  bool is_hashed() const { return hashed_; }
  /// Number of cells: dense cells, or non-empty cells when hashed.
  std::size_t cell_count() const { return cell_count_; }
  /// Original indices in cell order. Looping queries in this order (writing results into per-point
  /// arrays) gives neighbouring queries neighbouring memory, which is faster on unordered scans.
  const std::vector<Index>& indices_in_cell_order() const { return sorted_ids_; }
  /// Cell ranges of `indices_in_cell_order()`: cell c holds positions [offsets[c], offsets[c+1]),
  /// c < cell_count(). Dense cells are numbered by their (z, y, x) coordinates, which depend on the
  /// points' positions only; hashed cells in the order of their first point in the array.
  const std::vector<Index>& cell_offsets() const { return offsets_; }

 private:
  static constexpr std::uint64_t empty_key = ~std::uint64_t(0);

  double raw_coord(double x, int d) const { return std::floor((x - origin_[d]) * inv_cell_[d]); }

  // Same monotone formula for points and query bounds: if x <= y then coord(x) <= coord(y), which
  // is what makes the query cube enclose every reported point despite rounding.
  void point_cell(const Vec3& p, std::int64_t c3[3]) const {
    for (int d = 0; d < 3; ++d) {
      const double t = raw_coord(p[d], d);
      c3[d] = t <= 0.0 ? 0 : (t >= double(dims_[d] - 1) ? dims_[d] - 1 : std::int64_t(t));
    }
  }

  static std::uint64_t pack(const std::int64_t c3[3]) {
    return std::uint64_t(c3[0]) | (std::uint64_t(c3[1]) << 21) | (std::uint64_t(c3[2]) << 42);
  }

  static std::size_t table_size_for(std::size_t min_size) {
    std::size_t s = 16;
    while (s < min_size) s *= 2;
    return s;
  }

  void reset_table(std::size_t min_size) {
    const std::size_t s = table_size_for(min_size);
    table_keys_.assign(s, empty_key);
    table_ids_.resize(s);
    table_shift_ = 64;
    for (std::size_t t = s; t > 1; t /= 2) --table_shift_;
  }

  std::size_t slot_of(std::uint64_t key) const {
    return std::size_t((key * 0x9E3779B97F4A7C15ull) >> table_shift_);  // Fibonacci hashing
  }

  Index insert_key(std::uint64_t key) {
    const std::size_t mask = table_keys_.size() - 1;
    for (std::size_t s = slot_of(key);; s = (s + 1) & mask) {
      if (table_keys_[s] == key) return table_ids_[s];
      if (table_keys_[s] == empty_key) {
        table_keys_[s] = key;
        table_ids_[s] = Index(cell_keys_.size());
        cell_keys_.push_back(key);
        return table_ids_[s];
      }
    }
  }

  void place_key(std::uint64_t key, Index id) {
    const std::size_t mask = table_keys_.size() - 1;
    std::size_t s = slot_of(key);
    while (table_keys_[s] != empty_key) s = (s + 1) & mask;
    table_keys_[s] = key;
    table_ids_[s] = id;
  }

  // Cell id of a key, or -1 when the cell is empty.
  std::int64_t find_key(std::uint64_t key) const {
    const std::size_t mask = table_keys_.size() - 1;
    for (std::size_t s = slot_of(key);; s = (s + 1) & mask) {
      const std::uint64_t k = table_keys_[s];
      if (k == key) return std::int64_t(table_ids_[s]);
      if (k == empty_key) return -1;
    }
  }

  template <class G>
  void scan(Index begin, Index end, const Vec3& q, double r2, G& g) const {
    for (Index j = begin; j < end; ++j) {
      const double dx = sorted_x_[j] - q.x(), dy = sorted_y_[j] - q.y(), dz = sorted_z_[j] - q.z();
      const double d2 = dx * dx + dy * dy + dz * dz;  // == squared_distance(point j, q)
      if (d2 <= r2) g(sorted_ids_[j], d2);
    }
  }

  // Cells overlapping the cube [q - r, q + r]^3, clamped to the grid: [lo, hi] per axis; false when
  // the cube misses the bounding box.
  bool cube_cells(const Vec3& q, double radius, std::int64_t lo[3], std::int64_t hi[3]) const {
    // A point whose rounded squared distance is <= r2 can lie a few ulps of r outside the exact
    // ball; widening the cube by a relative 64 ulps keeps its cell inside the visited range.
    const double re = radius * (1.0 + 64.0 * std::numeric_limits<double>::epsilon());
    for (int d = 0; d < 3; ++d) {
      const double a = raw_coord(q[d] - re, d);
      const double b = raw_coord(q[d] + re, d);
      if (b < 0.0 || a > double(dims_[d] - 1)) return false;  // cube misses the bounding box
      lo[d] = a <= 0.0 ? 0 : std::int64_t(a);
      hi[d] = b >= double(dims_[d] - 1) ? dims_[d] - 1 : std::int64_t(b);
    }
    return true;
  }

  // Calls row(begin, end) for the sorted-array runs that can hold points of the ball, in
  // increasing (z, y, x) cell order. In a dense grid a row of cells along x is one contiguous run;
  // in a hashed one each non-empty cell of the row's clipped range is a run of its own (unless the
  // cube holds more cells than the grid has non-empty ones: then every non-empty cell meeting the
  // cube, in the order of its first point, as `visit_ball()` documents). Within
  // the cube, a row whose (y, z) slab lies farther than r from q is skipped, and the others are
  // clipped to the cells meeting the chord [q.x - w, q.x + w], w = sqrt(r^2 - d_yz^2) (the ball's
  // x-extent at that slab distance). For cubic cells of side r this scans ~0.76x the cube's 27
  // cells (20.6 r^3 on average for uniform q; 14.5 r^3 with x_subdivision 4, against 4.19 r^3 for
  // the ball). Computed in cell units u = (x - origin) * inv_cell (per axis);
  // `slack` bounds the rounding of every u (a few ulps of the largest |u|), so no row or cell
  // holding a point of the ball is ever dropped: the result equals the unclipped scan's.
  template <class Row>
  void visit_rows(const Vec3& q, double radius, Row&& row) const {
    if (n_ == 0 || !(radius >= 0.0)) return;
    std::int64_t lo[3], hi[3];
    if (!cube_cells(q, radius, lo, hi)) return;
    if (hashed_) {
      double range_cells = 1.0;
      for (int d = 0; d < 3; ++d) range_cells *= double(hi[d] - lo[d] + 1);
      if (range_cells > double(cell_count_)) {
        // Huge cube: cheaper to walk the non-empty cells than the cube.
        const std::uint64_t m21 = (std::uint64_t(1) << 21) - 1;
        for (std::size_t cidx = 0; cidx < cell_count_; ++cidx) {
          const std::uint64_t key = cell_keys_[cidx];
          const std::int64_t x = std::int64_t(key & m21), y = std::int64_t((key >> 21) & m21),
                             z = std::int64_t(key >> 42);
          if (x < lo[0] || x > hi[0] || y < lo[1] || y > hi[1] || z < lo[2] || z > hi[2]) continue;
          if (offsets_[cidx] < offsets_[cidx + 1]) row(offsets_[cidx], offsets_[cidx + 1]);
        }
        return;
      }
    }
    double u[3], umax = 0.0;
    for (int d = 0; d < 3; ++d) {
      u[d] = (q[d] - origin_[d]) * inv_cell_[d];
      umax = std::max(umax, std::max(std::abs(u[d]), double(dims_[d])));
    }
    const double slack = 16.0 * std::numeric_limits<double>::epsilon() * (umax + 1.0);
    const double widen = 1.0 + 64.0 * std::numeric_limits<double>::epsilon();
    const double ru = radius * inv_cell_[1] * widen + slack;  // y and z cells have the same size
    const double ru2 = ru * ru;
    const double x_per_yz = inv_cell_[0] / inv_cell_[1] * widen;  // chord: y/z units -> x units
    // Distance (cell units) from u to the slab [c, c + 1).
    auto gap = [](double uc, std::int64_t c) {
      const double below = double(c) - uc, above = uc - double(c + 1);
      return below > 0.0 ? below : (above > 0.0 ? above : 0.0);
    };
    for (std::int64_t z = lo[2]; z <= hi[2]; ++z) {
      const double gz = gap(u[2], z);
      for (std::int64_t y = lo[1]; y <= hi[1]; ++y) {
        const double gy = gap(u[1], y);
        const double rest = ru2 - gz * gz - gy * gy;
        if (rest < 0.0) continue;
        const double w = std::sqrt(rest) * x_per_yz + slack;
        const double a = std::floor(u[0] - w), b = std::floor(u[0] + w);
        const std::int64_t x0 = a <= double(lo[0]) ? lo[0] : std::int64_t(a);
        const std::int64_t x1 = b >= double(hi[0]) ? hi[0] : std::int64_t(b);
        if (x0 > x1) continue;
        if (hashed_) {
          for (std::int64_t x = x0; x <= x1; ++x) {
            const std::int64_t c3[3] = {x, y, z};
            const std::int64_t id = find_key(pack(c3));
            if (id < 0) continue;
            const Index begin = offsets_[std::size_t(id)], end = offsets_[std::size_t(id) + 1];
            if (begin < end) row(begin, end);
          }
          continue;
        }
        const std::int64_t r0 = dims_[0] * (y + dims_[1] * z);
        const Index begin = offsets_[std::size_t(r0 + x0)], end = offsets_[std::size_t(r0 + x1 + 1)];
        if (begin < end) row(begin, end);
      }
    }
  }

  template <class G>
  void visit_ball(const Vec3& q, double radius, G&& g) const {
    if (n_ == 0 || !(radius >= 0.0)) return;
    const double r2 = radius * radius;
    visit_rows(q, radius, [&](Index begin, Index end) { scan(begin, end, q, r2, g); });
  }

  std::size_t n_ = 0;
  Vec3 origin_ = Vec3::Zero();
  double cell_size_ = 1.0;  // y and z (x: cell_size_ / x_subdivision)
  double inv_cell_[3] = {1.0, 1.0, 1.0};
  std::int64_t dims_[3] = {0, 0, 0};
  bool hashed_ = false;
  std::size_t cell_count_ = 0;

  std::vector<Index> offsets_;  // CSR: points of cell c are [offsets_[c], offsets_[c+1])
  // Points in cell order, one array per coordinate (contiguous scans; the distance pass of
  // gather_in_ball() vectorises on them).
  std::vector<double> sorted_x_, sorted_y_, sorted_z_;
  std::vector<Index> sorted_ids_;          // original index of each sorted point
  std::vector<Index> cell_of_;             // build scratch, kept for cheap rebuilds
  std::vector<std::uint64_t> cell_keys_;   // hashed: packed (x, y, z) of each cell id
  std::vector<std::uint64_t> table_keys_;  // hashed: open addressing, linear probing
  std::vector<Index> table_ids_;
  int table_shift_ = 60;
};

// =====================================================================================================
// k-nearest neighbours
// =====================================================================================================

/// One kNN result.
struct Neighbor {
  Index index;
  double squared_distance;
};

/// The tie rule of every kNN query: by squared distance, then by index.
inline bool neighbor_less(const Neighbor& a, const Neighbor& b) {
  return a.squared_distance < b.squared_distance || (a.squared_distance == b.squared_distance && a.index < b.index);
}

/// `neighbor_less` as a function object (a function pointer handed to std::push_heap is not inlined).
struct Neighbor_less {
  bool operator()(const Neighbor& a, const Neighbor& b) const { return neighbor_less(a, b); }
};

/// \brief Caller-owned, reusable result buffer of a kNN query (one per thread).
///
/// After a query it holds the results sorted by (squared distance, index). Its storage grows to the
/// largest k used and is then reused: no allocation per query after warm-up.
class Knn_buffer {
 public:
  std::size_t size() const { return items_.size(); }
  bool empty() const { return items_.empty(); }
  const Neighbor& operator[](std::size_t i) const { return items_[i]; }
  std::vector<Neighbor>::const_iterator begin() const { return items_.begin(); }
  std::vector<Neighbor>::const_iterator end() const { return items_.end(); }
  const std::vector<Neighbor>& neighbors() const { return items_; }
  /// Pre-allocates for queries up to k results.
  void reserve(std::size_t k) { items_.reserve(k); }

 private:
  friend class Kd_tree;
  friend class Grid_knn_cursor;
  friend class Growing_kd_index;
  std::vector<Neighbor> items_;
};

/// \brief Flat kd-tree for exact k-nearest-neighbour queries (nanoflann-style).
///
/// Build: O(n log n); median split (nth_element on (coordinate, index)) along the widest axis of each
/// node's points, leaves of at most `leaf_size` points, points copied in leaf order. Buffers are
/// reused across rebuilds.
/// Query: depth-first, near child first, far child pruned with the exact box distance; the running
/// k best are kept in the caller's Knn_buffer. About O(log n + k^2) for k <= 300, O(log n + k log k)
/// above, on well-spread data. Ties are resolved by (squared distance, index), so the result is
/// unique and identical to a brute-force sort: also on duplicated or all-coincident points, where
/// subtrees are pruned by their smallest index.
/// Thread-safety: `build()` is not; const members may be called concurrently once built, each thread
/// with its own Knn_buffer.
class Kd_tree {
 public:
  /// Leaves of 4 to 32 points were within 10 % of each other on noisy spheres of 50k and 200k
  /// points at k = 20 (doc/Iterative_consolidation/benchmarks.md); 12 was among the fastest there.
  /// On the scans the driver sees (anisotropic, noise above the spacing) and at the k it uses
  /// (1-128), 32 was faster than 12 at every k measured: the 1M bench scan, Z-order queries, 2
  /// threads, k = 16 0.51 s against 0.63-0.78 s, k = 91 2.18-2.26 against 2.55-2.63 s
  /// (benchmarks.md, "kNN: leaves of 32").
  static constexpr std::size_t default_leaf_size = 32;
  /// Larger requested leaves are capped (the leaf scan works in a fixed stack buffer).
  static constexpr std::size_t max_leaf_size = 64;
  /// Up to this k the k best are kept in an ascending array with insertion (branch-predictable:
  /// measured 1.8 -> 1.3 us per k = 20 query on 50k points against a binary heap); above it, in a
  /// bounded max-heap. The insertion stays ahead far beyond small k (benchmarks.md, "kNN: the
  /// sorted insertion up to k = 300"; 200k bear scan, 2 threads, Z-order queries: k = 61 0.30 s
  /// against the heap's 0.51 s, k = 201 1.01 against 1.74 s, k = 301 2.24 against 2.64 s, k = 501
  /// 4.87 against 4.47 s). Both keep the same k best in the same order.
  static constexpr std::size_t max_k_sorted_insertion = 300;
  /// "No index excluded".
  static constexpr Index no_index = std::numeric_limits<Index>::max();

  Kd_tree() = default;
  Kd_tree(const Vec3* points, std::size_t n, std::size_t leaf_size = default_leaf_size) { build(points, n, leaf_size); }

  /// Builds (or rebuilds, reusing buffers) the tree over `points[0..n)`; the points are copied.
  /// With a parallel `ConcurrencyTag` the subtrees of large nodes are built concurrently; the tree
  /// is the same, node for node, as the sequential build's (every node's slot is known in advance:
  /// the shape of a median-split tree depends only on the point count).
  template <typename ConcurrencyTag = CGAL::Sequential_tag>
  void build(const Vec3* points, std::size_t n, std::size_t leaf_size = default_leaf_size) {
    assert(n < std::size_t(no_index));
    n_ = n;
    leaf_size_ = std::clamp<std::size_t>(leaf_size, 1, max_leaf_size);
    items_.resize(n);
    perm_.resize(n);
    for_each_index<ConcurrencyTag>(
        n,
        [&](std::size_t i) {
          items_[i] = Item{points[i], Index(i)};
        },
        4096);
    node_count_cache_.clear();
    nodes_.resize(n == 0 ? 0 : subtree_nodes(n));
    if (n == 0) return;
    build_node(0, 0, Index(n), is_parallel<ConcurrencyTag>());
    xs_.resize(n);
    ys_.resize(n);
    zs_.resize(n);
    for_each_index<ConcurrencyTag>(
        n,
        [&](std::size_t j) {
          perm_[j] = items_[j].id;
          xs_[j] = items_[j].p.x();
          ys_[j] = items_[j].p.y();
          zs_[j] = items_[j].p.z();
        },
        4096);
  }

  /// The min(k, n) points nearest to q, sorted by (squared distance, index), into `out`
  /// (previous content replaced). k == 0 or an empty tree gives no result. The point equal to q, if
  /// any, is included (distance 0). O(see class), thread-safe, no allocation once `out` is warm.
  void knn(const Vec3& q, std::size_t k, Knn_buffer& out) const { search(q, no_index, k, out); }

  /// As `knn()` but the point of index `self` is skipped ("k nearest other points"): min(k, n - 1)
  /// results when self < n. Duplicates of q at other indices are kept (distance 0).
  void knn_excluding(const Vec3& q, Index self, std::size_t k, Knn_buffer& out) const { search(q, self, k, out); }

  /// As `knn()`, given `bound`: an upper bound on the squared distance from q to its k-th nearest
  /// point (e.g. knn_bound_from() a nearby query). Points beyond it are rejected from the start,
  /// which skips insertions and prunes subtrees before k points are kept (measured through
  /// Knn_chain, Z-order queries, 1 thread: k = 21 among 10k particles 10.3 -> 9.0 ms; no gain for
  /// queries far apart relative to the spacing, e.g. particles into a 20x denser input). The result
  /// is the same as knn()'s, bit for bit; should the bound be too small (it cannot,
  /// mathematically), the query is repeated without it.
  void knn_within_bound(const Vec3& q, std::size_t k, double bound, Knn_buffer& out) const {
    search(q, no_index, k, out, bound);
    if (out.size() < std::min(k, n_)) search(q, no_index, k, out);
  }

  std::size_t size() const { return n_; }
  bool empty() const { return n_ == 0; }
  /// Original indices in leaf order (a spatial order). Looping queries in this order, writing
  /// results into per-point arrays, keeps the tree's working set in cache on unordered scans.
  const std::vector<Index>& indices_in_leaf_order() const { return perm_; }

 private:
  struct Node {
    double split;       // inner: left points have coord <= split, right points coord >= split
    Index first, last;  // leaf: points [first, last) of items_
    Index right;        // inner: index of the right child (the left child is the next node)
    Index min_index;    // smallest original index in the subtree (tie pruning)
    int dim;            // split axis, or -1 for a leaf
  };

  /// Nodes of the subtree of a node holding m points (leaves of at most leaf_size_ points, median
  /// split m -> m/2 + (m - m/2)). At each depth only two sizes occur, so the cache stays tiny.
  std::size_t subtree_nodes(std::size_t m) {
    if (m <= leaf_size_) return 1;
    for (const auto& e : node_count_cache_)
      if (e.first == m) return e.second;
    const std::size_t count = 1 + subtree_nodes(m / 2) + subtree_nodes(m - m / 2);
    node_count_cache_.emplace_back(m, count);
    return count;
  }

  /// Below this many points a subtree is built on the calling thread (spawning costs more).
  static constexpr Index parallel_build_threshold = 32768;

  // Builds the subtree of items_[first, last) rooted at node `id` (nodes in preorder: the left
  // child is id + 1); returns one past the last node id of the subtree.
  Index build_node(Index id, Index first, Index last, bool parallel) {
    if (std::size_t(last - first) <= leaf_size_) {
      Index m = items_[first].id;
      for (Index j = first + 1; j < last; ++j) m = std::min(m, items_[j].id);
      nodes_[id] = Node{0.0, first, last, 0, m, -1};
      return id + 1;
    }
    Vec3 lo = items_[first].p, hi = lo;
    for (Index j = first + 1; j < last; ++j) {
      lo = lo.cwiseMin(items_[j].p);
      hi = hi.cwiseMax(items_[j].p);
    }
    int dim = 0;
    const Vec3 ext = hi - lo;
    if (ext[1] > ext[dim]) dim = 1;
    if (ext[2] > ext[dim]) dim = 2;
    // Median on (coordinate, index): balanced even when all points coincide, and on equal
    // coordinates the left subtree holds the smaller indices, which lets ties be pruned.
    const Index mid = first + (last - first) / 2;
    std::nth_element(items_.begin() + first, items_.begin() + mid, items_.begin() + last,
                     [dim](const Item& a, const Item& b) {
                       const double ca = a.p[dim], cb = b.p[dim];
                       return ca < cb || (ca == cb && a.id < b.id);
                     });
    const double split = items_[mid].p[dim];
    Index right, end;
#ifdef CGAL_LINKED_WITH_TBB
    if (parallel && last - first > parallel_build_threshold) {
      right = id + 1 + Index(subtree_nodes(mid - first));
      tbb::parallel_invoke([&] { build_node(id + 1, first, mid, true); },
                           [&] { end = build_node(right, mid, last, true); });
    } else
#endif
    {
      (void)parallel;
      right = build_node(id + 1, first, mid, false);
      end = build_node(right, mid, last, false);
    }
    nodes_[id] = Node{split, first, last, right, std::min(nodes_[id + 1].min_index, nodes_[right].min_index), dim};
    return end;
  }

  struct Context {
    Vec3 q;
    Index self;
    std::size_t k;
    std::vector<Neighbor>* best;  // the k best so far: ascending array, or max-heap (front = worst)
    bool sorted_insertion;
    double off[3];      // signed distance from q to the current node's box, per axis
    double worst;       // squared distance of the worst kept once k are kept, else the
                        // caller's bound (+inf by default)
    Index worst_index;  // its index
  };

  static const Neighbor& worst_of(const Context& c) {
    return c.sorted_insertion ? c.best->back() : c.best->front();
  }

  // Can a subtree at box distance `bound` (squared) with smallest index `min_index` improve the
  // current k best? Equality in distance must still be explored when a smaller index may be inside.
  static bool may_improve(const Context& c, double bound, Index min_index) {
    // worst = +inf while fewer than k are kept, so this also covers a buffer not yet full.
    return bound < c.worst || (bound == c.worst && min_index < c.worst_index);
  }

  void search(const Vec3& q, Index self, std::size_t k, Knn_buffer& out,
              double bound = std::numeric_limits<double>::infinity()) const {
    std::vector<Neighbor>& best = out.items_;
    best.clear();
    const std::size_t available = (self < n_) ? n_ - 1 : n_;
    k = std::min(k, available);
    if (k == 0) return;
    best.reserve(k);
    Context c{q, self, k, &best, k <= max_k_sorted_insertion, {0.0, 0.0, 0.0}, bound, no_index};
    descend(0, c);
    if (!c.sorted_insertion) std::sort_heap(best.begin(), best.end(), Neighbor_less());
  }

  // Replaces the worst kept neighbour and restores the max-heap with a single sift-down (cheaper
  // than pop_heap + push_heap; same heap invariant, so the final sort_heap is unchanged).
  static void replace_top(std::vector<Neighbor>& heap, const Neighbor& cand) {
    const std::size_t size = heap.size();
    std::size_t hole = 0;
    for (;;) {
      std::size_t child = 2 * hole + 1;
      if (child >= size) break;
      if (child + 1 < size && neighbor_less(heap[child], heap[child + 1])) ++child;
      if (!neighbor_less(cand, heap[child])) break;
      heap[hole] = heap[child];
      hole = child;
    }
    heap[hole] = cand;
  }

  void descend(Index node, Context& c) const {
    const Node& nd = nodes_[node];
    if (nd.dim < 0) {
      // Two passes: (1) the leaf's squared distances from the coordinate arrays (a loop that
      // vectorises) and a branch-free compaction of the ones within the current worst (most
      // leaves visited hold few of them, at unpredictable places); (2) insertion of those.
      // Measured against testing and inserting point by point (1 thread, Z-order queries):
      // PCA k = 18 on 200k points 7% faster, chained k = 21 kNN among 10k points 9% faster.
      std::vector<Neighbor>& best = *c.best;
      const std::size_t len = nd.last - nd.first;
      double d2s[max_leaf_size];
      Index pos[max_leaf_size];
      {
        const double qx = c.q.x(), qy = c.q.y(), qz = c.q.z();
        const double* xs = xs_.data() + nd.first;
        const double* ys = ys_.data() + nd.first;
        const double* zs = zs_.data() + nd.first;
        for (std::size_t j = 0; j < len; ++j) {
          const double dx = xs[j] - qx, dy = ys[j] - qy, dz = zs[j] - qz;
          d2s[j] = dx * dx + dy * dy + dz * dz;  // == squared_distance(point, q)
        }
      }
      std::size_t m = 0;
      const double worst = c.worst;
      for (std::size_t j = 0; j < len; ++j) {
        pos[m] = Index(j);
        m += d2s[j] <= worst;
      }
      for (std::size_t t = 0; t < m; ++t) {
        const double d2 = d2s[pos[t]];
        if (d2 > c.worst) continue;  // the worst has tightened since the compaction
        const Index id = perm_[nd.first + pos[t]];
        if (id == c.self) continue;
        const Neighbor cand{id, d2};
        if (best.size() == c.k && !neighbor_less(cand, worst_of(c))) continue;
        if (c.sorted_insertion) {
          // Ascending array: shift the larger ones up (a predictable loop; no final sort).
          std::size_t i = best.size();
          if (i < c.k)
            best.push_back(cand);
          else
            --i;
          for (; i > 0 && neighbor_less(cand, best[i - 1]); --i) best[i] = best[i - 1];
          best[i] = cand;
        } else if (best.size() < c.k) {
          best.push_back(cand);
          std::push_heap(best.begin(), best.end(), Neighbor_less());
        } else {
          replace_top(best, cand);
        }
        if (best.size() == c.k) {
          c.worst = worst_of(c).squared_distance;
          c.worst_index = worst_of(c).index;
        }
      }
      return;
    }
    const int d = nd.dim;
    const double diff = c.q[d] - nd.split;
    const Index near_child = diff < 0.0 ? node + 1 : nd.right;
    const Index far_child = diff < 0.0 ? nd.right : node + 1;
    descend(near_child, c);
    // Box distance of the far child: this axis' offset becomes |q - split|, the others are
    // inherited. Summed in x, y, z order with |offset| <= |coordinate difference| on every axis, so
    // by monotonicity of rounding it never exceeds a computed squared_distance() inside the box:
    // pruning is exact, not approximate.
    const double saved = c.off[d];
    c.off[d] = diff;
    const double bound = c.off[0] * c.off[0] + c.off[1] * c.off[1] + c.off[2] * c.off[2];
    if (may_improve(c, bound, nodes_[far_child].min_index)) descend(far_child, c);
    c.off[d] = saved;
  }

  std::size_t n_ = 0;
  std::size_t leaf_size_ = default_leaf_size;
  struct Item {
    Vec3 p;
    Index id;
  };

  std::vector<Node> nodes_;
  std::vector<std::pair<std::size_t, std::size_t>> node_count_cache_;  // (points, nodes) of subtree_nodes()
  std::vector<Item> items_;           // points in leaf order with their original index (build; kept for rebuilds)
  std::vector<Index> perm_;           // the same indices alone (queries, indices_in_leaf_order())
  std::vector<double> xs_, ys_, zs_;  // the same points, one array per coordinate (leaf scans)
};

/// \brief Exact kNN over a point array that grows at its end (a refinement's passes): a kd-tree
/// over the first points and a second one over the points appended since, which alone is rebuilt
/// while it holds at most `rebuild_fraction` of the first (then both are rebuilt as one).
///
/// Results are those of one Kd_tree over all the points, bit for bit: each tree returns its k best
/// under (squared distance, index), the same distances, and the indices of the second follow those
/// of the first, so the k best of the two lists are the k best of the union. Measured on the 200k
/// bear scan (benchmarks.md, "End to end"): the late passes of the first up-sampling add a few
/// hundred points each to 257 000, whose rebuilds took 0.03 s each.
class Growing_kd_index {
 public:
  /// Makes the index cover points[0..n) (the points before the previous n unchanged).
  template <typename ConcurrencyTag>
  void update(const Vec3* points, std::size_t n, double rebuild_fraction) {
    if (main_count_ == 0 || n < main_count_ || double(n - main_count_) > rebuild_fraction * double(main_count_)) {
      main_.build<ConcurrencyTag>(points, n);
      main_count_ = n;
      recent_count_ = 0;
    } else {
      recent_count_ = n - main_count_;
      if (recent_count_ > 0) recent_.build<ConcurrencyTag>(points + main_count_, recent_count_);
    }
  }
  /// As Kd_tree::knn(); `scratch` is a second per-thread buffer.
  void knn(const Vec3& q, std::size_t k, Knn_buffer& out, Knn_buffer& scratch) const {
    search(q, Kd_tree::no_index, k, out, scratch);
  }
  /// As Kd_tree::knn_excluding().
  void knn_excluding(const Vec3& q, Index self, std::size_t k, Knn_buffer& out, Knn_buffer& scratch) const {
    search(q, self, k, out, scratch);
  }

 private:
  void search(const Vec3& q, Index self, std::size_t k, Knn_buffer& out, Knn_buffer& scratch) const {
    const bool self_in_main = self != Kd_tree::no_index && std::size_t(self) < main_count_;
    main_.knn_excluding(q, self_in_main ? self : Kd_tree::no_index, k, out);
    if (recent_count_ == 0) return;
    const Index offset = Index(main_count_);
    recent_.knn_excluding(q, self != Kd_tree::no_index && !self_in_main ? Index(self - offset) : Kd_tree::no_index, k,
                          scratch);
    if (scratch.empty()) return;
    for (Neighbor& nb : scratch.items_) nb.index += offset;
    std::vector<Neighbor>& a = out.items_;
    const std::vector<Neighbor>& b = scratch.items_;
    // In-place merge from the back into a, then truncate to k.
    const std::size_t na = a.size(), nb = b.size();
    a.resize(na + nb);
    std::size_t i = na, j = nb, w = na + nb;
    while (j > 0) {
      if (i > 0 && neighbor_less(b[j - 1], a[i - 1]))
        a[--w] = a[--i];
      else
        a[--w] = b[--j];
    }
    if (a.size() > k) a.resize(k);
  }

  Kd_tree main_, recent_;
  std::size_t main_count_ = 0, recent_count_ = 0;
};

/// Upper bound on the squared k-th nearest distance at q, from the squared k-th nearest distance
/// `d2_at_p` at p: the k-th nearest distance is 1-Lipschitz, d_k(q) <= d_k(p) + |q - p|. Enlarged by
/// a relative 1e-9 so that rounding of the distances compared with it can never exclude a true
/// neighbour. For Kd_tree::knn_within_bound() on consecutive, nearby queries.
inline double knn_bound_from(const Vec3& p, double d2_at_p, const Vec3& q) {
  const double d = std::sqrt(d2_at_p) + std::sqrt(squared_distance(p, q));
  return d * d * (1.0 + 1e-9);
}

/// \brief A chain of kNN queries that bounds each query by the previous one (knn_bound_from()).
///
/// For loops that visit points in a spatial order (one chain per thread or per block, like the
/// Knn_buffer): results are exactly those of Kd_tree::knn(), only faster when consecutive queries
/// are close. The bound is used only when the previous query had the same k and found k points.
class Knn_chain {
 public:
  void knn(const Kd_tree& tree, const Vec3& q, std::size_t k, Knn_buffer& out) {
    if (valid_ && k == k_)
      tree.knn_within_bound(q, k, knn_bound_from(previous_, previous_d2_, q), out);
    else
      tree.knn(q, k, out);
    valid_ = k > 0 && out.size() == k;
    if (valid_) {
      k_ = k;
      previous_ = q;
      previous_d2_ = out[k - 1].squared_distance;
    }
  }

 private:
  bool valid_ = false;
  std::size_t k_ = 0;
  Vec3 previous_ = Vec3::Zero();
  double previous_d2_ = 0.0;
};

/// \brief Exact k-nearest-neighbour queries on a Uniform_grid, for loops over nearby queries.
///
/// A query gathers the ball of radius r around q (Uniform_grid::gather_in_ball, branch-free) and
/// keeps its k nearest by (squared distance, index). When the ball holds at least k points they are
/// the k nearest of the whole set (the k-th nearest distance is then <= r), so the result equals
/// Kd_tree::knn()'s bit for bit; otherwise r doubles and the query is repeated. r starts at
/// next_radius_growth times the k-th distance of the previous query of this cursor, or at the
/// grid's cell size for the first one. One cursor per thread or block.
/// Measured (noisy sphere, queries in Z-order, 1 thread): about as fast as the kd-tree (18-NN of
/// 10k particles into 200k points 12.0 vs 11.5 ms; k = 21 among 10k points 12.1 vs 10.5 ms), so it
/// pays where a grid exists anyway and a kd-tree would be built only for these queries (OAWLOP's
/// reference normals: the input grid of the sums; that kd-tree cost 54 ms to build).
class Grid_knn_cursor {
 public:
  /// Start radius of a query: this times the previous query's k-th distance. The Lipschitz bound
  /// knn_bound_from() is safe but, between Z-order neighbours, about 3x the k-th distance (2x
  /// slower); 1.1 repeats too many queries; 1.25 and 1.4 measured equal.
  static constexpr double next_radius_growth = 1.25;

  explicit Grid_knn_cursor(const Uniform_grid& grid) : grid_(&grid) {}

  void knn(const Vec3& q, std::size_t k, Knn_buffer& out) {
    std::vector<Neighbor>& best = out.items_;
    best.clear();
    k = std::min(k, grid_->size());
    if (k == 0) return;
    double r = grid_->cell_size();
    if (valid_ && k == k_) r = next_radius_growth * std::sqrt(previous_d2_);
    for (;;) {
      if (grid_->gather_in_ball(q, r, Uniform_grid::no_index, 0.0, ball_) >= k) break;
      r = std::max(2.0 * r, grid_->cell_size());
    }
    const std::size_t m = ball_.size();
    best.resize(m);
    const Index* ids = ball_.indices();
    const double* d2 = ball_.squared_distances();
    for (std::size_t j = 0; j < m; ++j) best[j] = Neighbor{ids[j], d2[j]};
    if (m > k) {
      std::nth_element(best.begin(), best.begin() + std::ptrdiff_t(k - 1), best.end(), Neighbor_less());
      best.resize(k);
    }
    std::sort(best.begin(), best.end(), Neighbor_less());
    valid_ = true;
    k_ = k;
    previous_d2_ = best.back().squared_distance;
  }

 private:
  const Uniform_grid* grid_;
  Ball_buffer ball_;
  bool valid_ = false;
  std::size_t k_ = 0;
  double previous_d2_ = 0.0;
};

}  // namespace internal
}  // namespace ICon

// The third search structure, in its own header (it needs squared_distance() above).
#include <Iterative_consolidation/internal/nearest_distance_tree.h>

#endif  // ICON_INTERNAL_NEIGHBOR_SEARCH_H
