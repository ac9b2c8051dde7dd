// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Closure of the holes that the local stages leave (the driver's last stage; ours, not the
// thesis': consolidation.md "Closing the remaining holes").
//
// The rim extension, its interpolation across holes and the densification grow the surface from
// the points they see: they stop where a hole's rim is not detected (a grazing border whose ring
// shows no gap) or where no local fit explains the points around it (a concave corner). A
// watertight implicit of the whole set sees past them. The stage:
//
//   1. thins P on a grid to at most `max_implicit_points` points S (the first point of each cell,
//      the cell grown from the spacing until S is small enough: the implicit's cost is per point,
//      and its resolution need only match the holes', a few spacings);
//   2. solves a Poisson implicit f of S (Kazhdan et al. 2006, discretised as CGAL's is: piecewise
//      linear on a refined Delaunay triangulation; poisson_implicit.h, ours so that f depends on S
//      only);
//   3. walks the zero set of f on a regular grid of S's cell size, from the cells of the points of
//      S across the cell faces where f changes sign, never farther than `reach` from P; marching
//      tetrahedra (six per cube, along its main diagonal: the faces' diagonals of neighbouring
//      cubes agree, so the triangles form a manifold) give its triangles;
//   4. keeps the triangles whose centroid is farther than uncovered_ratio spacings from P (the
//      surface where P has no point: its holes), in components linked through shared edges;
//   5. keeps a component when it is a disk (Euler characteristic V - E + F = 1) and lies, on
//      average, neither far behind nor far in front of the tangent planes of the points nearest
//      to it:
//        - a bridge between two sheets that pass close to each other (the tubes of a knot) is an
//          annulus (characteristic 0), and so is the closure of an open border wider than twice
//          the reach (the walk stops at the reach: the cap's middle is missing);
//        - the mean of the elevation (c - p).n_p / |c - p| over the
//          hole_closure_elevation_neighbors nearest points p of each triangle's centroid c, by
//          area, lies in [min_elevation, max_elevation]: below, a sheet closed across the mouth of
//          a crevice (behind the points around it, whose normals point away from it); above, a
//          bulge of the implicit over a narrow gap between two parts;
//      and no point of it is near a blocked point (an anchor or a context point);
//   6. samples the kept triangles (a barycentric lattice of half a spacing), keeps the samples
//      farther than uncovered_ratio spacings from P, moves each onto f = 0 by Newton steps along
//      f's gradient (finite differences), gives it the direction of f's gradient over a cell as
//      normal (oriented as P's normals are), drops it when it lies in front of the tangent planes
//      of more than max_front_fraction of the points of P within hole_closure_front_radius_ratio
//      spacings (it floats above the data around it), and merges the rest by decreasing distance
//      from P, none closer than the spacing to another.
//
// Deterministic for any ConcurrencyTag and thread count: f's refinement and solver and the walk's
// evaluations of f run on one thread in a fixed order; the thinning's keys, f's assembly, the
// walk's reach tests, the coverage and elevation queries run in parallel, each writing its own
// slot; the sorts that find the components sort unique keys, and the thinning's count sorts keys
// whose equal ones are identical.
#ifndef ICON_INTERNAL_HOLE_CLOSURE_ENGINE_H
#define ICON_INTERNAL_HOLE_CLOSURE_ENGINE_H

#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/poisson_implicit.h>
#include <Iterative_consolidation/internal/thread_buffers.h>
#include <Iterative_consolidation/internal/types.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <exception>
#include <functional>
#include <limits>
#include <new>
#include <numeric>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

namespace ICon {
namespace internal {

/// Points in the implicit's input at most (the stage's cost is about 30 microseconds per point of
/// it; measured in consolidation.md "Closing the remaining holes").
constexpr std::size_t hole_closure_default_max_implicit_points = 10000;
/// A triangle or a sample is in a hole when no point of P is within this many spacings.
constexpr double hole_closure_uncovered_ratio = 1.5;
/// Smallest mean elevation of a closing surface above the tangent planes of its nearest points
/// (about -30 degrees; a crevice's wrong sheet measured -0.72, the holes' surfaces -0.57 to 0.77).
constexpr double hole_closure_min_elevation = -0.5;
/// Largest mean elevation (about 30 degrees): a bulge of the implicit over a gap between two
/// parts (the elk's antlers and legs: 37 of its 144 far points, in components of mean elevation
/// 0.6-0.8, none of the four test meshes' points but 4 of the homer's).
constexpr double hole_closure_max_elevation = 0.5;
constexpr std::size_t hole_closure_elevation_neighbors = 8;
/// A sample is dropped when it lies in front of the tangent planes (elevation above
/// hole_closure_front_elevation) of more than this share of the points of P within
/// hole_closure_front_radius_ratio spacings: it floats above the data around it.
constexpr double hole_closure_max_front_fraction = 0.6;
constexpr double hole_closure_front_elevation = 0.3;
constexpr double hole_closure_front_radius_ratio = 4.0;
constexpr std::size_t hole_closure_front_neighbors = 32;
/// Fewer points than this: no implicit (the stage adds nothing).
constexpr std::size_t hole_closure_min_points = 100;
/// Newton steps of a sample onto f = 0; a sample that moves farther than a cell is dropped.
constexpr unsigned hole_closure_newton_steps = 2;
/// Step of f's finite-difference gradient, in cells (f is piecewise linear on tetrahedra of about a
/// cell: a quarter cell averages over the few around the point).
constexpr double hole_closure_gradient_step_ratio = 0.25;
/// Step of the gradient that gives a new point its normal, in cells: wider than the Newton steps
/// (their values matter near the point; the direction is better averaged over the several
/// tetrahedra of a cell: on the cap-hole test, min cosine to the sphere's normal 0.47 at a quarter
/// cell, 0.84 at one cell).
constexpr double hole_closure_normal_step_ratio = 1.0;
/// Spacing of the barycentric lattice of samples on a kept triangle, in target spacings (twice as
/// dense as the merge keeps).
constexpr double hole_closure_sample_step_ratio = 0.5;
/// Points of S whose normals decide on which side of f = 0 the outside lies (at most).
constexpr std::size_t hole_closure_orientation_samples = 256;

struct Hole_closure_settings {
  double spacing = 0.0;  ///< target spacing: separation of the new points, unit of the coverage test (> 0)
  double reach = 0.0;    ///< a closing surface lies within this distance of P (> 0)
  std::size_t max_implicit_points = hole_closure_default_max_implicit_points;
  double uncovered_ratio = hole_closure_uncovered_ratio;
  double min_elevation = hole_closure_min_elevation;
  double max_elevation = hole_closure_max_elevation;
  double max_front_fraction = hole_closure_max_front_fraction;
};

/// What the stage saw (for the report and the tests).
struct Hole_closure_stats {
  std::size_t implicit_points = 0;    ///< |S|
  double cell = 0.0;                  ///< the grid's cell size (S's thinning cell)
  std::size_t surface_cells = 0;      ///< cells of the zero set walked
  std::size_t hole_components = 0;    ///< components of the uncovered triangles
  std::size_t closed_components = 0;  ///< of them, kept (disks, not behind, not blocked)
  bool implicit_failed = false;       ///< the implicit could not be built (no volume, solver): nothing added
  /// Per component of the uncovered triangles: its triangles, Euler characteristic, mean
  /// elevation (measured on the disks only, else 0), area, whether it was kept; per new point, its
  /// component.
  struct Component {
    std::size_t triangles = 0;
    std::int64_t euler = 0;
    double elevation = 0.0, area = 0.0;
    bool kept = false;
  };
  std::vector<Component> components;
  std::vector<std::size_t> point_component;
  std::vector<double> point_clearance;
};

namespace hole_closure_detail {

/// Key of the integer grid point (ix, iy, iz), each in [0, 2^21).
inline std::uint64_t corner_key(std::int64_t ix, std::int64_t iy, std::int64_t iz) {
  return (std::uint64_t(ix) << 42) | (std::uint64_t(iy) << 21) | std::uint64_t(iz);
}

struct Edge_key_hash {
  std::size_t operator()(const std::pair<std::uint64_t, std::uint64_t>& e) const {
    return std::hash<std::uint64_t>()(e.first * 0x9E3779B97F4A7C15ULL ^ e.second);
  }
};

/// The six tetrahedra of a cube along its diagonal 0-7 (corner c = x + 2y + 4z).
constexpr int cube_tets[6][4] = {{0, 1, 3, 7}, {0, 2, 3, 7}, {0, 2, 6, 7}, {0, 4, 6, 7}, {0, 4, 5, 7}, {0, 1, 5, 7}};
/// The four corners of each face of a cube, and the neighbour's offset across it.
constexpr int cube_faces[6][4] = {{0, 2, 4, 6}, {1, 3, 5, 7}, {0, 1, 4, 5}, {2, 3, 6, 7}, {0, 1, 2, 3}, {4, 5, 6, 7}};
constexpr int face_offsets[6][3] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0, 1}};

inline std::size_t find_root(std::vector<std::size_t>& parent, std::size_t x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

}  // namespace hole_closure_detail

/// Closes the holes of P (see the file comment): appends the new points to `out_points` and
/// their unit normals to `out_normals`. `blocked[k]` (size of P or empty): no closing surface near
/// point k. Returns false only when `keep_going` asked to stop.
template <typename ConcurrencyTag, typename KeepGoing>
bool close_holes(const Vec3_array& P, const Vec3_array& PN, const std::vector<std::uint8_t>& blocked,
                 const Hole_closure_settings& s, Vec3_array& out_points, Vec3_array& out_normals,
                 Hole_closure_stats& stats, KeepGoing&& keep_going) {
  namespace hd = hole_closure_detail;
  out_points.clear();
  out_normals.clear();
  stats = Hole_closure_stats{};
  const std::size_t n = P.size();
  if (n < hole_closure_min_points || s.max_implicit_points < hole_closure_min_points || !(s.spacing > 0.0) ||
      !(s.reach > 0.0) || !std::isfinite(s.reach))
    return true;

  // 1. S: the first point of each cell, the cell grown until |S| <= max_implicit_points.
  Vec3 lo = P[0], hi = P[0];
  for (std::size_t k = 1; k < n; ++k) {
    lo = lo.cwiseMin(P[k]);
    hi = hi.cwiseMax(P[k]);
  }
  auto cell_of = [&](const Vec3& p, double cell) {
    return hd::corner_key(std::int64_t(std::floor((p.x() - lo.x()) / cell)),
                          std::int64_t(std::floor((p.y() - lo.y()) / cell)),
                          std::int64_t(std::floor((p.z() - lo.z()) / cell)));
  };
  // The grid's extent in cells must fit 21 bits per axis, with the reach around it.
  const double extent = (hi - lo).maxCoeff() + 2.0 * s.reach;
  double cell = std::max(s.spacing, extent / double((1 << 20) - 8));
  std::vector<Index> subset;
  {
    // Each attempt counts the distinct cells from the sorted keys (computed and sorted in
    // parallel; the serial hash set of the keys this replaces took 0.10-0.20 s at 200k points);
    // the last one keeps the lowest index of each cell, in increasing order of index (the points
    // a sequential first-come pass over P keeps).
    std::vector<std::uint64_t> keys(n);
    for (unsigned attempt = 0;; ++attempt) {
      for_each_index<ConcurrencyTag>(n, [&](std::size_t k) { keys[k] = cell_of(P[k], cell); });
      sort_range<ConcurrencyTag>(keys.begin(), keys.end(), std::less<std::uint64_t>());
      const std::size_t cells = std::size_t(std::unique(keys.begin(), keys.end()) - keys.begin());
      if (cells <= s.max_implicit_points) {
        std::vector<std::uint64_t>().swap(keys);
        std::vector<std::pair<std::uint64_t, Index>> keyed(n);
        for_each_index<ConcurrencyTag>(n, [&](std::size_t k) { keyed[k] = {cell_of(P[k], cell), Index(k)}; });
        sort_range<ConcurrencyTag>(keyed.begin(), keyed.end(), std::less<std::pair<std::uint64_t, Index>>());
        subset.reserve(cells);
        for (std::size_t j = 0; j < n; ++j)
          if (j == 0 || keyed[j].first != keyed[j - 1].first) subset.push_back(keyed[j].second);
        std::sort(subset.begin(), subset.end());
        break;
      }
      // A surface's cell count falls as the square of the cell size.
      cell *= std::max(1.05, std::sqrt(double(cells) / double(s.max_implicit_points)));
      if (attempt > 64) return true;
    }
  }
  if (subset.size() < hole_closure_min_points) return true;
  stats.implicit_points = subset.size();
  stats.cell = cell;
  if (!keep_going()) return false;

  // 2. The implicit (its refinement and solver run on one thread; poisson_implicit.h), and beside
  // it the kd-tree of P that the later steps query.
  Poisson_implicit f;
  Kd_tree tree;
  {
    std::vector<Vec3> sp, sn;
    sp.reserve(subset.size());
    sn.reserve(subset.size());
    for (Index k : subset) {
      sp.push_back(P[k]);
      sn.push_back(PN[k]);
    }
    bool built = false;
    auto build_implicit = [&] {
      try {
        built = f.build<ConcurrencyTag>(sp, sn, Poisson_implicit_settings{}, keep_going);
      } catch (const std::bad_alloc&) {
        throw;
      } catch (const std::exception&) {
        built = false;
      }
    };
    invoke_both<ConcurrencyTag>(build_implicit, [&] { tree.build<ConcurrencyTag>(P.data(), n); });
    if (!keep_going()) return false;
    if (!built) {
      stats.implicit_failed = true;
      return true;
    }
  }
  Poisson_implicit::Evaluator evaluate(f);
  auto value = [&](const Vec3& x) { return evaluate(x); };
  auto gradient = [&](const Vec3& x, double h) {
    Vec3 g;
    for (int a = 0; a < 3; ++a) {
      Vec3 dx = Vec3::Zero();
      dx[a] = h;
      g[a] = (value(x + dx) - value(x - dx)) / (2.0 * h);
    }
    return g;
  };
  // Which side is outside: f grows along P's (outward) normals or against them.
  double outward = 0.0;
  {
    const std::size_t stride = std::max<std::size_t>(1, subset.size() / hole_closure_orientation_samples);
    for (std::size_t j = 0; j < subset.size(); j += stride) {
      const Index k = subset[j];
      outward += value(P[k] + 0.5 * cell * PN[k]) - value(P[k] - 0.5 * cell * PN[k]);
    }
  }
  if (!(outward != 0.0) || !std::isfinite(outward)) return true;
  const double sign_out = outward > 0.0 ? 1.0 : -1.0;

  auto nearest_distance = [&](const Vec3& q, Knn_buffer& b) {
    tree.knn(q, 1, b);
    return b.empty() ? std::numeric_limits<double>::infinity() : std::sqrt(b[0].squared_distance);
  };

  // 3. The zero set's cells, walked from the cells of S (grid origin: lo - reach - cell).
  const Vec3 origin = lo - Vec3::Constant(s.reach + cell);
  auto cell_index = [&](const Vec3& p) {
    return std::array<std::int64_t, 3>{std::int64_t(std::floor((p.x() - origin.x()) / cell)),
                                       std::int64_t(std::floor((p.y() - origin.y()) / cell)),
                                       std::int64_t(std::floor((p.z() - origin.z()) / cell))};
  };
  const std::int64_t limit = (std::int64_t(1) << 21) - 2;
  auto corner_point = [&](std::int64_t ix, std::int64_t iy, std::int64_t iz) {
    return Vec3(origin.x() + double(ix) * cell, origin.y() + double(iy) * cell, origin.z() + double(iz) * cell);
  };
  std::unordered_map<std::uint64_t, double> corner_value;
  auto corner_f = [&](std::int64_t ix, std::int64_t iy, std::int64_t iz) {
    const std::uint64_t key = hd::corner_key(ix, iy, iz);
    auto it = corner_value.find(key);
    if (it != corner_value.end()) return it->second;
    const double v = value(corner_point(ix, iy, iz));
    corner_value.emplace(key, v);
    return v;
  };
  struct Cell {
    std::array<std::int64_t, 3> i;
    std::array<double, 8> v;
  };
  std::vector<Cell> surface;
  {
    std::unordered_set<std::uint64_t> visited;
    std::vector<std::array<std::int64_t, 3>> queue;
    auto inside_grid = [&](const std::array<std::int64_t, 3>& c) {
      return c[0] >= 0 && c[1] >= 0 && c[2] >= 0 && c[0] < limit && c[1] < limit && c[2] < limit;
    };
    for (Index k : subset) {
      const auto c = cell_index(P[k]);
      if (inside_grid(c) && visited.insert(hd::corner_key(c[0], c[1], c[2])).second) queue.push_back(c);
    }
    // Layer by layer (the cells first reached from the previous layer): the corners in queue
    // order on this thread (CGAL's evaluation is not thread-safe), the reach test of the cells
    // just reached in parallel; the queue is the same as a cell-by-cell walk's.
    Per_thread<Knn_buffer> bufs;
    std::vector<std::array<std::int64_t, 3>> reached;
    std::vector<std::uint8_t> within_reach;
    for (std::size_t head = 0; head < queue.size();) {
      const std::size_t layer_end = queue.size();
      reached.clear();
      for (; head < layer_end; ++head) {
        if ((head & 4095) == 0 && !keep_going()) return false;
        const auto c = queue[head];
        Cell cl;
        cl.i = c;
        bool neg = false, pos = false;
        for (int q = 0; q < 8; ++q) {
          cl.v[q] = corner_f(c[0] + (q & 1), c[1] + ((q >> 1) & 1), c[2] + ((q >> 2) & 1));
          (cl.v[q] < 0.0 ? neg : pos) = true;
        }
        if (!(neg && pos)) continue;
        surface.push_back(cl);
        for (int fc = 0; fc < 6; ++fc) {
          bool fneg = false, fpos = false;
          for (int q = 0; q < 4; ++q) (cl.v[hd::cube_faces[fc][q]] < 0.0 ? fneg : fpos) = true;
          if (!(fneg && fpos)) continue;
          const std::array<std::int64_t, 3> nb{c[0] + hd::face_offsets[fc][0], c[1] + hd::face_offsets[fc][1],
                                               c[2] + hd::face_offsets[fc][2]};
          if (inside_grid(nb) && visited.insert(hd::corner_key(nb[0], nb[1], nb[2])).second) reached.push_back(nb);
        }
      }
      within_reach.assign(reached.size(), 0);
      for_each_index<ConcurrencyTag>(reached.size(), [&](std::size_t j) {
        const Vec3 centre = corner_point(reached[j][0], reached[j][1], reached[j][2]) + Vec3::Constant(0.5 * cell);
        within_reach[j] = !(nearest_distance(centre, bufs.local()) > s.reach + cell) ? 1 : 0;
      });
      for (std::size_t j = 0; j < reached.size(); ++j)
        if (within_reach[j]) queue.push_back(reached[j]);
    }
  }
  stats.surface_cells = surface.size();
  if (!keep_going()) return false;

  // Marching tetrahedra: vertices on the grid's edges (keyed by their two corners), triangles.
  std::unordered_map<std::pair<std::uint64_t, std::uint64_t>, Index, hd::Edge_key_hash> vertex_of_edge;
  Vec3_array vertices;
  std::vector<std::array<Index, 3>> triangles;
  for (const Cell& cl : surface) {
    std::array<std::uint64_t, 8> key;
    std::array<Vec3, 8> pos;
    for (int q = 0; q < 8; ++q) {
      const std::int64_t ix = cl.i[0] + (q & 1), iy = cl.i[1] + ((q >> 1) & 1), iz = cl.i[2] + ((q >> 2) & 1);
      key[q] = hd::corner_key(ix, iy, iz);
      pos[q] = corner_point(ix, iy, iz);
    }
    auto vertex = [&](int a, int b) {
      if (key[a] > key[b]) std::swap(a, b);
      auto [it, fresh] = vertex_of_edge.emplace(std::make_pair(key[a], key[b]), Index(vertices.size()));
      if (fresh) {
        const double t = cl.v[a] / (cl.v[a] - cl.v[b]);
        vertices.push_back(pos[a] + t * (pos[b] - pos[a]));
      }
      return it->second;
    };
    for (const auto& tet : hd::cube_tets) {
      int in[4], out[4], ni = 0, no = 0;
      for (int q = 0; q < 4; ++q) (cl.v[tet[q]] < 0.0 ? in[ni++] : out[no++]) = tet[q];
      if (ni == 0 || no == 0) continue;
      if (ni == 1 || no == 1) {
        const int apex = ni == 1 ? in[0] : out[0];
        const int* others = ni == 1 ? out : in;
        triangles.push_back({vertex(apex, others[0]), vertex(apex, others[1]), vertex(apex, others[2])});
      } else {
        // The quad on edges in0-out0, in0-out1, in1-out1, in1-out0 (a cycle).
        const Index a = vertex(in[0], out[0]), b = vertex(in[0], out[1]), c = vertex(in[1], out[1]),
                    d = vertex(in[1], out[0]);
        triangles.push_back({a, b, c});
        triangles.push_back({a, c, d});
      }
    }
  }
  surface.clear();
  surface.shrink_to_fit();

  // 4. The uncovered triangles (centroid farther than uncovered_ratio spacings from P, within the
  // reach), and their components through shared edges.
  const std::size_t nt = triangles.size();
  std::vector<double> centroid_distance(nt);
  {
    Per_thread<Knn_buffer> bufs;
    for_each_index<ConcurrencyTag>(nt, [&](std::size_t t) {
      const Vec3 c = (vertices[triangles[t][0]] + vertices[triangles[t][1]] + vertices[triangles[t][2]]) / 3.0;
      centroid_distance[t] = nearest_distance(c, bufs.local());
    });
  }
  const double uncovered = s.uncovered_ratio * s.spacing;
  std::vector<std::size_t> hole;  // uncovered triangles, in order
  for (std::size_t t = 0; t < nt; ++t)
    if (centroid_distance[t] > uncovered && centroid_distance[t] <= s.reach) hole.push_back(t);
  if (hole.empty()) return true;
  // Each triangle's three edges as (smaller vertex << 32 | larger vertex, triangle), sorted: the
  // triangles on one edge are consecutive (sorting rather than hashing: the walk of an open scan's
  // implicit gives a few hundred thousand uncovered triangles).
  auto edge_key = [&](const std::array<Index, 3>& tr, int e) {
    const Index a = std::min(tr[e], tr[(e + 1) % 3]), b = std::max(tr[e], tr[(e + 1) % 3]);
    return (std::uint64_t(a) << 32) | std::uint64_t(b);
  };
  std::vector<std::pair<std::uint64_t, std::size_t>> edge_of(3 * hole.size());
  for (std::size_t j = 0; j < hole.size(); ++j)
    for (int e = 0; e < 3; ++e) edge_of[3 * j + e] = {edge_key(triangles[hole[j]], e), j};
  sort_range<ConcurrencyTag>(edge_of.begin(), edge_of.end(), std::less<>());  // pairs unique: one order
  std::vector<std::size_t> parent(hole.size());
  std::iota(parent.begin(), parent.end(), std::size_t(0));
  for (std::size_t t = 1; t < edge_of.size(); ++t)
    if (edge_of[t].first == edge_of[t - 1].first)
      parent[hd::find_root(parent, edge_of[t].second)] = hd::find_root(parent, edge_of[t - 1].second);
  // Components numbered by their first triangle.
  std::vector<std::size_t> component(hole.size());
  std::size_t nc = 0;
  {
    constexpr std::size_t unnumbered = std::numeric_limits<std::size_t>::max();
    std::vector<std::size_t> number_of_root(hole.size(), unnumbered);
    for (std::size_t j = 0; j < hole.size(); ++j) {
      std::size_t& number = number_of_root[hd::find_root(parent, j)];
      if (number == unnumbered) number = nc++;
      component[j] = number;
    }
  }
  stats.hole_components = nc;

  // 5. Per component: Euler characteristic (its distinct edges and vertices: two components may
  // share a vertex, none an edge), then for the disks the mean elevation over the nearest points'
  // tangent planes (by area) and the blocked neighbours.
  std::vector<std::int64_t> faces(nc, 0), edges(nc, 0), verts(nc, 0);
  for (std::size_t j = 0; j < hole.size(); ++j) ++faces[component[j]];
  for (std::size_t t = 0; t < edge_of.size(); ++t)
    if (t == 0 || edge_of[t].first != edge_of[t - 1].first) ++edges[component[edge_of[t].second]];
  {
    std::vector<std::pair<std::size_t, Index>> vertex_of(3 * hole.size());  // (component, vertex)
    for (std::size_t j = 0; j < hole.size(); ++j)
      for (int e = 0; e < 3; ++e) vertex_of[3 * j + e] = {component[j], triangles[hole[j]][e]};
    sort_range<ConcurrencyTag>(vertex_of.begin(), vertex_of.end(), std::less<>());  // equal only in full
    for (std::size_t t = 0; t < vertex_of.size(); ++t)
      if (t == 0 || vertex_of[t] != vertex_of[t - 1]) ++verts[vertex_of[t].first];
  }
  edge_of.clear();
  edge_of.shrink_to_fit();
  std::vector<std::uint8_t> disk(nc, 0);
  for (std::size_t c = 0; c < nc; ++c) disk[c] = verts[c] - edges[c] + faces[c] == 1 ? 1 : 0;
  std::vector<double> elevation_sum(hole.size(), 0.0), area(hole.size(), 0.0);
  std::vector<std::uint8_t> near_blocked(hole.size(), 0);
  {
    Per_thread<Knn_buffer> bufs;
    for_each_index<ConcurrencyTag>(hole.size(), [&](std::size_t j) {
      const auto& tr = triangles[hole[j]];
      const Vec3 &a = vertices[tr[0]], &b = vertices[tr[1]], &c = vertices[tr[2]];
      area[j] = 0.5 * (b - a).cross(c - a).norm();
      if (!disk[component[j]]) return;
      const Vec3 centre = (a + b + c) / 3.0;
      Knn_buffer& buf = bufs.local();
      tree.knn(centre, hole_closure_elevation_neighbors, buf);
      double e = 0.0;
      for (std::size_t i = 0; i < buf.size(); ++i) {
        const Index k = buf[i].index;
        const Vec3 d = centre - P[k];
        const double len = d.norm();
        if (len > 0.0) e += d.dot(PN[k]) / len;
        if (!blocked.empty() && blocked[k]) near_blocked[j] = 1;
      }
      elevation_sum[j] = buf.size() > 0 ? e / double(buf.size()) : 0.0;
    });
  }
  std::vector<double> comp_elevation(nc, 0.0), comp_area(nc, 0.0);
  std::vector<std::uint8_t> comp_blocked(nc, 0);
  for (std::size_t j = 0; j < hole.size(); ++j) {
    comp_elevation[component[j]] += area[j] * elevation_sum[j];
    comp_area[component[j]] += area[j];
    if (near_blocked[j]) comp_blocked[component[j]] = 1;
  }
  std::vector<std::uint8_t> keep(nc, 0);
  for (std::size_t c = 0; c < nc; ++c) {
    const bool in_front = comp_area[c] > 0.0 && comp_elevation[c] >= s.min_elevation * comp_area[c] &&
                          comp_elevation[c] <= s.max_elevation * comp_area[c];
    keep[c] = disk[c] && in_front && !comp_blocked[c] ? 1 : 0;
    stats.closed_components += keep[c];
    stats.components.push_back({std::size_t(faces[c]), verts[c] - edges[c] + faces[c],
                                comp_area[c] > 0.0 ? comp_elevation[c] / comp_area[c] : 0.0, comp_area[c],
                                keep[c] != 0});
  }
  if (!keep_going()) return false;

  // 6. Samples of the kept triangles, onto f = 0, merged by decreasing distance from P.
  struct Sample {
    Vec3 p, n;
    double clearance;
    std::size_t component;
  };
  std::vector<Sample> samples;
  {
    Knn_buffer b;
    const double h = hole_closure_gradient_step_ratio * cell;
    for (std::size_t j = 0; j < hole.size(); ++j) {
      if (!keep[component[j]]) continue;
      const auto& tr = triangles[hole[j]];
      const Vec3 &a = vertices[tr[0]], &bv = vertices[tr[1]], &c = vertices[tr[2]];
      const double longest = std::max({(bv - a).norm(), (c - bv).norm(), (a - c).norm()});
      const int m = std::max(1, int(std::ceil(longest / (hole_closure_sample_step_ratio * s.spacing))));
      for (int u = 0; u <= m; ++u)
        for (int v = 0; u + v <= m; ++v) {
          Vec3 x = a + (double(u) / m) * (bv - a) + (double(v) / m) * (c - a);
          if (!(nearest_distance(x, b) > uncovered)) continue;
          const Vec3 start = x;
          Vec3 g = Vec3::Zero();
          bool ok = true;
          for (unsigned it = 0; it < hole_closure_newton_steps && ok; ++it) {
            g = gradient(x, h);
            const double g2 = g.squaredNorm();
            if (!(g2 > 0.0) || !std::isfinite(g2)) {
              ok = false;
              break;
            }
            x -= (value(x) / g2) * g;
          }
          if (!ok || !x.allFinite() || !((x - start).norm() <= cell)) continue;
          g = gradient(x, hole_closure_normal_step_ratio * cell);
          if (!(g.squaredNorm() > 0.0) || !g.allFinite()) continue;
          const double clearance = nearest_distance(x, b);
          if (!(clearance > uncovered) || !(clearance <= s.reach)) continue;
          if (s.max_front_fraction < 1.0) {
            // A bulge: x floats in front of the tangent planes of (nearly) all the points around it.
            tree.knn(x, hole_closure_front_neighbors, b);
            const double r2 = hole_closure_front_radius_ratio * hole_closure_front_radius_ratio * s.spacing * s.spacing;
            std::size_t around = 0, front = 0;
            for (std::size_t i = 0; i < b.size(); ++i) {
              if (b[i].squared_distance > r2) break;
              const Vec3 d = x - P[b[i].index];
              ++around;
              if (d.dot(PN[b[i].index]) > hole_closure_front_elevation * d.norm()) ++front;
            }
            if (around > 0 && double(front) > s.max_front_fraction * double(around)) continue;
          }
          samples.push_back({x, sign_out * g.normalized(), clearance, component[j]});
        }
    }
  }
  // Decreasing clearance, ties by position in the list (a stable sort): the merge's order.
  std::stable_sort(samples.begin(), samples.end(),
                   [](const Sample& a, const Sample& b) { return a.clearance > b.clearance; });
  {
    const double sep2 = s.spacing * s.spacing;
    std::unordered_map<std::uint64_t, std::vector<Index>> taken;
    auto key = [&](std::int64_t x, std::int64_t y, std::int64_t z) { return hd::corner_key(x, y, z); };
    for (const Sample& smp : samples) {
      const auto ci = std::array<std::int64_t, 3>{std::int64_t(std::floor((smp.p.x() - origin.x()) / s.spacing)),
                                                  std::int64_t(std::floor((smp.p.y() - origin.y()) / s.spacing)),
                                                  std::int64_t(std::floor((smp.p.z() - origin.z()) / s.spacing))};
      bool free = true;
      for (int dx = -1; dx <= 1 && free; ++dx)
        for (int dy = -1; dy <= 1 && free; ++dy)
          for (int dz = -1; dz <= 1 && free; ++dz) {
            if (ci[0] + dx < 0 || ci[1] + dy < 0 || ci[2] + dz < 0) continue;
            auto it = taken.find(key(ci[0] + dx, ci[1] + dy, ci[2] + dz));
            if (it == taken.end()) continue;
            for (Index q : it->second)
              if ((out_points[q] - smp.p).squaredNorm() < sep2) {
                free = false;
                break;
              }
          }
      if (!free) continue;
      taken[key(ci[0], ci[1], ci[2])].push_back(Index(out_points.size()));
      out_points.push_back(smp.p);
      out_normals.push_back(smp.n);
      stats.point_component.push_back(smp.component);
      stats.point_clearance.push_back(smp.clearance);
    }
  }
  return true;
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_HOLE_CLOSURE_ENGINE_H
