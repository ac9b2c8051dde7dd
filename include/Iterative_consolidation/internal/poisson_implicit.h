// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// A Poisson implicit function of oriented points (Kazhdan, Bolitho & Hoppe, "Poisson surface
// reconstruction", SGP 2006), discretised the way CGAL's Poisson_reconstruction_function does
// (Alliez, Saboret et al.; CGAL's manual, "Poisson Surface Reconstruction"):
//
//   - f is piecewise linear on a Delaunay triangulation of the points, refined by inserting the
//     circumcentres of tetrahedra that are too big (circumradius above radius_bound_ratio of the
//     points' bounding radius) or badly shaped (circumradius / shortest edge above
//     radius_edge_ratio), within enlarge_ratio times the bounding sphere; the points are inserted
//     in batches that double in size, the triangulation refined after each (CGAL's scheme: the
//     first batch gives a coarse, well-shaped mesh that the later points then subdivide);
//   - the Laplacian's weight of an edge is the area of its dual Voronoi face over its length
//     (the cotangent formula of the tetrahedral mesh), plus `lambda` on the diagonal of the input
//     points' rows (a pull of f towards a constant at the data), one hull vertex fixed to 0;
//   - the right-hand side is CGAL's normalized divergence of the field of the cells' normals
//     (each cell: the normalised sum of its input vertices' normals; the circumcentres carry none):
//     at vertex x, 3 sum over its cells of (n_cell . n_face) area_face / (|a - x| + |b - x| + |c - x|),
//     (a, b, c) the face opposite x, n_face its unit normal. This is CGAL's CGAL_DIV_NORMALIZED
//     variant; CGAL's default is its "non-normalized" divergence (the opposite face's area-weighted
//     normal dotted with the sum of that face's vertex normals), which makes f scale with the
//     coordinates and, tried here, closed a bridge between knot1's tubes on a test scan (1.27% of
//     the points far from the mesh against 0.28%; consolidation.md, "Closing the remaining holes");
//   - f is shifted so that its median over the input points is 0, and negated if more than half of
//     the hull's vertices are negative (f < 0 inside).
//
// Why not CGAL's class itself: its refinement queue (a Boost bimap, CGAL's Double_map) orders cells
// of equal quality by their address, so the same points can give different triangulations from run
// to run (measured: 16 302 or 16 305 vertices for the same 9 481 points; consolidation.md, "Closing
// the remaining holes"). Here the queue breaks ties by the order in which the cells were made, so
// the triangulation, the system and f depend on the points only. The points are also mapped to
// their bounding sphere's unit ball first: CGAL's lambda (0.1) is an absolute weight next to
// weights that scale with the coordinates, so its f changes with the unit of the data; and a scan
// far from the origin loses no precision in the circumcentres.
//
// The assembly (the edges' weights, the cells' divergence terms) runs in parallel, each writing its
// own slot, and is summed in a fixed order; the refinement and the solver (Eigen's conjugate
// gradient, sequential) run on one thread. Evaluation walks the triangulation from the last cell
// found: one evaluator per thread.
#ifndef ICON_INTERNAL_POISSON_IMPLICIT_H
#define ICON_INTERNAL_POISSON_IMPLICIT_H

#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/random.h>
#include <Iterative_consolidation/internal/types.h>

#include <CGAL/Delaunay_triangulation_3.h>
#include <CGAL/Delaunay_triangulation_cell_base_3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Robust_weighted_circumcenter_filtered_traits_3.h>
#include <CGAL/Spatial_sort_traits_adapter_3.h>
#include <CGAL/Triangulation_cell_base_with_info_3.h>
#include <CGAL/Triangulation_data_structure_3.h>
#include <CGAL/Triangulation_vertex_base_with_info_3.h>
#include <CGAL/property_map.h>
#include <CGAL/spatial_sort.h>

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/LU>
#include <Eigen/Sparse>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <queue>
#include <vector>

namespace ICon {
namespace internal {

struct Poisson_implicit_settings {
  /// Largest circumradius / shortest edge of a tetrahedron (CGAL: 2.5; 2.0 here: a finer mesh
  /// whose zero set varies less with the refinement's order: consolidation.md, "Closing the
  /// remaining holes").
  double radius_edge_ratio = 2.0;
  /// Largest circumradius, relative to the points' bounding radius (CGAL: 1/5).
  double radius_bound_ratio = 0.2;
  /// Refinement domain: circumcentres within this many bounding radii of the centre (CGAL: 1.5).
  double enlarge_ratio = 1.5;
  /// Weight pulling f towards a constant at the input points, in the unit ball (CGAL: 0.1, absolute).
  double lambda = 0.1;
  /// The first batch of points has at most this many (CGAL: 500).
  std::size_t first_batch = 500;
  /// The refinement stops at this many vertices per input point (a safeguard; a thinned scan
  /// reaches about 2.2 here, 1.7 with CGAL's Poisson).
  double max_vertices_per_point = 32.0;
  /// Relative residual of the conjugate gradient (CGAL: Eigen's default, machine epsilon; 1e-8
  /// gave the same closing points on the homer scan in two thirds of the iterations).
  double solver_tolerance = 1e-8;
};

/// What the construction saw.
struct Poisson_implicit_stats {
  std::size_t input_points = 0, vertices = 0, cells = 0;
  std::size_t solver_iterations = 0;
  double solver_error = 0.0;
  /// Wall-clock seconds: the triangulation and its refinement, the system's assembly, the solver.
  double triangulation_seconds = 0.0, assembly_seconds = 0.0, solver_seconds = 0.0;
};

class Poisson_implicit {
  struct Vertex_data {
    Vec3 normal = Vec3::Zero();  // unit normal of an input point, zero for a circumcentre
    double f = 0.0;
    std::int64_t index = -1;  // unknown's index, -1 for the fixed vertex
    std::int64_t order = -1;  // position in the triangulation's vertex order
    bool input = false;
  };
  // Circumcentres computed exactly when the floating-point ones are not reliable (slivers: a thinned
  // surface sample has many), as CGAL's Poisson does.
  using K = CGAL::Robust_circumcenter_filtered_traits_3<CGAL::Exact_predicates_inexact_constructions_kernel>;
  using Vb = CGAL::Triangulation_vertex_base_with_info_3<Vertex_data, K>;
  using Cb = CGAL::Triangulation_cell_base_with_info_3<std::int64_t, K, CGAL::Delaunay_triangulation_cell_base_3<K>>;
  using Tds = CGAL::Triangulation_data_structure_3<Vb, Cb>;
  using Dt = CGAL::Delaunay_triangulation_3<K, Tds>;
  using Point = K::Point_3;
  using Vertex_handle = Dt::Vertex_handle;
  using Cell_handle = Dt::Cell_handle;

 public:
  /// Evaluates f; walks from the last cell it found (not thread-safe: one per thread).
  class Evaluator {
   public:
    explicit Evaluator(const Poisson_implicit& f) : f_(&f) {}
    double operator()(const Vec3& x) { return f_->value(x, hint_); }

   private:
    const Poisson_implicit* f_;
    Cell_handle hint_;
  };

  /// Builds f from `points` and their unit `normals`. Returns false when the points span less
  /// than a volume, a coordinate is not finite, the solver fails, or `keep_going()` returned false.
  template <typename ConcurrencyTag, typename KeepGoing>
  bool build(const std::vector<Vec3>& points, const std::vector<Vec3>& normals, const Poisson_implicit_settings& s,
             KeepGoing&& keep_going) {
    const auto start = std::chrono::steady_clock::now();
    dt_.clear();
    stats_ = Poisson_implicit_stats{};
    const std::size_t n = points.size();
    stats_.input_points = n;
    if (n < 4 || normals.size() != n) return false;
    Vec3 lo = points[0], hi = points[0];
    for (const Vec3& p : points) {
      if (!p.allFinite()) return false;
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    center_ = 0.5 * (lo + hi);
    radius_ = 0.5 * (hi - lo).norm();
    if (!(radius_ > 0.0) || !std::isfinite(radius_)) return false;

    std::vector<Point> q(n);
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3 u = (points[i] - center_) / radius_;
      q[i] = Point(u.x(), u.y(), u.z());
    }
    // A fixed shuffle (the batches are random samples of the points), then batches of doubling size.
    std::vector<std::size_t> order(n);
    for (std::size_t i = 0; i < n; ++i) order[i] = i;
    Random rng(default_random_seed);
    for (std::size_t i = n; i > 1; --i) std::swap(order[i - 1], order[rng.uniform_index(i)]);
    std::vector<std::size_t> batch_end{n};
    for (double m = double(n); m > double(s.first_batch);) {
      m /= 2.0;
      batch_end.insert(batch_end.begin(), std::size_t(m));
    }

    // The cap, with room for the refinement of the bounding region on small inputs.
    constexpr std::size_t small_input_allowance = 1000;
    const std::size_t max_vertices =
        std::size_t(std::max(1.0, s.max_vertices_per_point) * double(n)) + small_input_allowance;
    const double max_sq_radius = s.radius_bound_ratio * s.radius_bound_ratio;
    const double max_sq_ratio = s.radius_edge_ratio * s.radius_edge_ratio;
    const double sq_domain = s.enlarge_ratio * s.enlarge_ratio;
    std::uint64_t serial = 0;
    // Priority: too big first (the bigger the sooner), then the worst shaped; ties by creation.
    auto after = [](const Bad_cell& a, const Bad_cell& b) {
      const bool a_big = a.size > 1.0, b_big = b.size > 1.0;
      if (a_big != b_big) return b_big;
      if (a_big) {
        if (a.size != b.size) return a.size < b.size;
      } else if (a.aspect != b.aspect) {
        return a.aspect < b.aspect;
      }
      return a.serial > b.serial;
    };
    std::priority_queue<Bad_cell, std::vector<Bad_cell>, decltype(after)> queue(after);
    auto test = [&](Cell_handle c) {
      if (dt_.is_infinite(c)) return;
      const Point& p0 = c->vertex(0)->point();
      const Point& p1 = c->vertex(1)->point();
      const Point& p2 = c->vertex(2)->point();
      const Point& p3 = c->vertex(3)->point();
      const Point cc = circumcenter(p0, p1, p2, p3);
      if (!((cc - CGAL::ORIGIN).squared_length() < sq_domain)) return;
      const double sq_r = CGAL::squared_distance(cc, p0);
      Bad_cell b;
      b.size = sq_r / max_sq_radius;
      b.aspect = 1.0;
      if (!(b.size > 1.0)) {
        double e = CGAL::squared_distance(p0, p1);
        e = std::min({e, CGAL::squared_distance(p0, p2), CGAL::squared_distance(p0, p3), CGAL::squared_distance(p1, p2),
                      CGAL::squared_distance(p1, p3), CGAL::squared_distance(p2, p3)});
        b.aspect = sq_r / e;
        if (!(b.aspect > max_sq_ratio)) return;
      }
      for (int i = 0; i < 4; ++i) b.v[i] = c->vertex(i);
      b.cell = c;
      b.serial = serial++;
      queue.push(b);
    };
    std::vector<Cell_handle> star;
    auto refine = [&]() {
      if (dt_.dimension() < 3) return true;
      for (auto c = dt_.finite_cells_begin(); c != dt_.finite_cells_end(); ++c) test(c);
      for (std::size_t steps = 0; !queue.empty(); ++steps) {
        if ((steps & 4095) == 4095 && !keep_going()) return false;
        const Bad_cell b = queue.top();
        queue.pop();
        if (dt_.number_of_vertices() >= max_vertices) continue;
        if (!still_a_cell(b)) continue;  // destroyed since
        const Cell_handle c = b.cell;
        const Point cc =
            circumcenter(c->vertex(0)->point(), c->vertex(1)->point(), c->vertex(2)->point(), c->vertex(3)->point());
        const std::size_t before = dt_.number_of_vertices();
        const Vertex_handle v = dt_.insert(cc, c);
        if (dt_.number_of_vertices() == before) continue;  // on an existing vertex
        v->info() = Vertex_data{};
        star.clear();
        dt_.incident_cells(v, std::back_inserter(star));
        for (Cell_handle sc : star) test(sc);
      }
      return true;
    };

    using Pmap = CGAL::Pointer_property_map<Point>::type;
    using Sort_traits = CGAL::Spatial_sort_traits_adapter_3<K, Pmap>;
    std::size_t done = 0;
    for (std::size_t end : batch_end) {
      std::vector<std::size_t> batch(order.begin() + std::ptrdiff_t(done), order.begin() + std::ptrdiff_t(end));
      CGAL::spatial_sort(batch.begin(), batch.end(), Sort_traits(CGAL::make_property_map(q)));
      Cell_handle hint;
      for (std::size_t i : batch) {
        const Vertex_handle v = dt_.insert(q[i], hint);
        hint = v->cell();
        if (!v->info().input) {
          Vertex_data d;
          d.input = true;
          const double len = normals[i].norm();
          if (len > 0.0 && std::isfinite(len)) d.normal = normals[i] / len;
          v->info() = d;
        }
      }
      done = end;
      if (!keep_going() || !refine()) return false;
    }
    if (dt_.dimension() < 3) return false;
    stats_.triangulation_seconds = seconds_since(start);
    return solve<ConcurrencyTag>(s, keep_going);
  }

  const Poisson_implicit_stats& stats() const { return stats_; }

 private:
  /// f at x; `hint` is the walk's start, updated (through Evaluator: one per thread).
  double value(const Vec3& x, Cell_handle& hint) const {
    const Vec3 u = (x - center_) / radius_;
    const Point p(u.x(), u.y(), u.z());
    hint = dt_.locate(p, hint);
    if (dt_.is_infinite(hint)) {
      const int i = hint->index(dt_.infinite_vertex());
      return hint->vertex((i + 1) & 3)->info().f;
    }
    const Point& d = hint->vertex(3)->point();
    Eigen::Matrix3d m;
    for (int k = 0; k < 3; ++k) {
      const Point& a = hint->vertex(k)->point();
      m.col(k) = Vec3(a.x() - d.x(), a.y() - d.y(), a.z() - d.z());
    }
    const Vec3 w = m.inverse() * Vec3(p.x() - d.x(), p.y() - d.y(), p.z() - d.z());
    return w[0] * hint->vertex(0)->info().f + w[1] * hint->vertex(1)->info().f + w[2] * hint->vertex(2)->info().f +
           (1.0 - w[0] - w[1] - w[2]) * hint->vertex(3)->info().f;
  }

  struct Bad_cell {
    double size = 0.0, aspect = 0.0;
    std::uint64_t serial = 0;
    std::array<Vertex_handle, 4> v;
    Cell_handle cell;  // the cell when it was queued; its slot may hold another cell since
  };

  /// Whether the cell `b` was queued for still exists: its slot is in use and holds the same four
  /// vertices. Only insertions happen here (CGAL's Delaunay insertion creates the new cells, each
  /// with the new vertex, then deletes the cells in conflict; none is edited in place), so every
  /// cell made after `b` was queued has a vertex newer than `b`'s four: no cell but the queued
  /// one can hold those four, in its slot or another. Equivalent to `dt_.is_cell(v0, v1, v2, v3)`,
  /// which collects the cells around v0 (0.07 s for the 65 000 queue entries of a thinned
  /// 200k-point scan).
  bool still_a_cell(const Bad_cell& b) const {
    if (!dt_.tds().cells().is_used(b.cell)) return false;
    for (const Vertex_handle& v : b.v)
      if (!b.cell->has_vertex(v)) return false;
    return true;
  }

  Point circumcenter(const Point& p, const Point& q, const Point& r, const Point& t) const {
    return dt_.geom_traits().construct_circumcenter_3_object()(p, q, r, t);
  }
  Point circumcenter(const Point& p, const Point& q, const Point& r) const {
    return dt_.geom_traits().construct_circumcenter_3_object()(p, q, r);
  }

  static double triangle_area(const Point& a, const Point& b, const Point& c) {
    return std::sqrt(CGAL::squared_area(a, b, c));
  }

  static double seconds_since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  }

  template <typename ConcurrencyTag, typename KeepGoing>
  bool solve(const Poisson_implicit_settings& s, KeepGoing&& keep_going) {
    auto start = std::chrono::steady_clock::now();
    // Vertices in the triangulation's order; the fixed one: the hull vertex of smallest coordinates.
    std::vector<Vertex_handle> vertices;
    vertices.reserve(dt_.number_of_vertices());
    for (auto v = dt_.finite_vertices_begin(); v != dt_.finite_vertices_end(); ++v) vertices.push_back(v);
    std::vector<Vertex_handle> hull;
    dt_.adjacent_vertices(dt_.infinite_vertex(), std::back_inserter(hull));
    Vertex_handle fixed = hull.front();
    for (Vertex_handle v : hull)
      if (v->point() < fixed->point()) fixed = v;
    std::int64_t unknowns = 0;
    for (std::size_t i = 0; i < vertices.size(); ++i) vertices[i]->info().order = std::int64_t(i);
    for (Vertex_handle v : vertices) {
      v->info().f = 0.0;
      v->info().index = v == fixed ? -1 : unknowns++;
    }
    std::vector<Cell_handle> cells;
    cells.reserve(dt_.number_of_finite_cells());
    for (auto c = dt_.finite_cells_begin(); c != dt_.finite_cells_end(); ++c) {
      c->info() = std::int64_t(cells.size());
      cells.push_back(c);
    }
    stats_.vertices = vertices.size();
    stats_.cells = cells.size();
    const std::size_t nc = cells.size();
    std::vector<Point> dual(nc);
    std::vector<Vec3> cell_normal(nc);
    for_each_index<ConcurrencyTag>(nc, [&](std::size_t i) {
      const Cell_handle c = cells[i];
      dual[i] =
          circumcenter(c->vertex(0)->point(), c->vertex(1)->point(), c->vertex(2)->point(), c->vertex(3)->point());
      Vec3 m = Vec3::Zero();
      for (int k = 0; k < 4; ++k) m += c->vertex(k)->info().normal;
      const double len = m.norm();
      cell_normal[i] = len > 0.0 ? Vec3(m / len) : Vec3(Vec3::Zero());
    });
    if (!keep_going()) return false;

    // Edge weights: area of the dual Voronoi face / length (the face is cut by the hull when an
    // infinite cell is around the edge: then the parts of the finite cells, from the edge's
    // midpoint to each cell's circumcentre (its centroid when the circumcentre is outside it) and
    // to the circumcentres of its two faces on the edge).
    // (Not CGAL's edge iterator: it reports an edge from the incident cell of smallest address,
    // so its order and its edges' starting cells change from run to run.)
    std::vector<Dt::Edge> edges;
    edges.reserve(vertices.size() * 7);
    {
      std::vector<std::size_t> last_seen(vertices.size(), std::size_t(-1));
      std::vector<Cell_handle> around;
      for (std::size_t a = 0; a < vertices.size(); ++a) {
        around.clear();
        dt_.incident_cells(vertices[a], std::back_inserter(around));
        for (Cell_handle c : around) {
          if (dt_.is_infinite(c)) continue;
          const int ia = c->index(vertices[a]);
          for (int ib = 0; ib < 4; ++ib) {
            if (ib == ia) continue;
            const std::size_t b = std::size_t(c->vertex(ib)->info().order);
            if (b <= a || last_seen[b] == a) continue;
            last_seen[b] = a;
            edges.emplace_back(c, ia, ib);
          }
        }
      }
    }
    std::vector<double> weight(edges.size());
    for_each_index<ConcurrencyTag>(edges.size(), [&](std::size_t j) {
      const Dt::Edge& e = edges[j];
      const Vertex_handle vi = e.first->vertex(e.second), vj = e.first->vertex(e.third);
      const Point& pi = vi->point();
      const Point& pj = vj->point();
      bool boundary = false;
      auto circ = dt_.incident_cells(e), done = circ;
      do
        if (dt_.is_infinite(circ)) boundary = true;
      while (!boundary && ++circ != done);
      double area = 0.0;
      if (!boundary) {
        // The Voronoi face is convex: a fan from its first corner.
        const Point& first = dual[std::size_t(circ->info())];
        ++circ;
        const Point* previous = &dual[std::size_t(circ->info())];
        while (++circ != done) {
          const Point& next = dual[std::size_t(circ->info())];
          area += triangle_area(first, *previous, next);
          previous = &next;
        }
      } else {
        const Point m = CGAL::midpoint(pi, pj);
        circ = done;
        do {
          if (dt_.is_infinite(circ)) continue;
          const int i = circ->index(vi), jj = circ->index(vj);
          const Point& pk = circ->vertex(Dt::next_around_edge(i, jj))->point();
          const Point& pl = circ->vertex(Dt::next_around_edge(jj, i))->point();
          Point c = dual[std::size_t(circ->info())];
          if (K::Tetrahedron_3(pi, pj, pk, pl).has_on_unbounded_side(c)) c = CGAL::centroid(pi, pj, pk, pl);
          area += triangle_area(m, c, circumcenter(pi, pj, pk)) + triangle_area(m, c, circumcenter(pi, pj, pl));
        } while (++circ != done);
      }
      weight[j] = area / std::sqrt(CGAL::squared_distance(pi, pj));
    });
    if (!keep_going()) return false;

    // Divergence terms: per cell, the term of each of its four vertices.
    std::vector<std::array<double, 4>> div_term(nc);
    for_each_index<ConcurrencyTag>(nc, [&](std::size_t i) {
      div_term[i] = {0.0, 0.0, 0.0, 0.0};
      const Vec3& n = cell_normal[i];
      if (n.isZero(0.0)) return;
      const Cell_handle c = cells[i];
      for (int k = 0; k < 4; ++k) {
        const Point& x = c->vertex(k)->point();
        const Point& a = c->vertex((k + 1) & 3)->point();
        const Point& b = c->vertex((k + 2) & 3)->point();
        const Point& d = c->vertex((k + 3) & 3)->point();
        // The face's normal, oriented the same way for every vertex of a positively oriented cell.
        const K::Vector_3 cr = (k % 2 == 0) ? CGAL::cross_product(b - a, d - a) : CGAL::cross_product(d - a, b - a);
        const double len2 = cr.squared_length();
        if (!(len2 > 0.0)) continue;
        const double inv = 1.0 / std::sqrt(len2);
        const Vec3 nf(cr.x() * inv, cr.y() * inv, cr.z() * inv);
        const double length = std::sqrt(CGAL::squared_distance(a, x)) + std::sqrt(CGAL::squared_distance(b, x)) +
                              std::sqrt(CGAL::squared_distance(d, x));
        div_term[i][k] = 3.0 * n.dot(nf) * (0.5 / inv) / length;
      }
    });

    // The system: rows of the unknowns (the fixed vertex's f is 0: nothing moves to the right side).
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(unknowns), diagonal = Eigen::VectorXd::Zero(unknowns);
    for (std::size_t i = 0; i < nc; ++i)
      for (int k = 0; k < 4; ++k) {
        const std::int64_t r = cells[i]->vertex(k)->info().index;
        if (r >= 0) rhs[r] += div_term[i][k];
      }
    std::vector<Eigen::Triplet<double>> entries;
    entries.reserve(2 * edges.size() + std::size_t(unknowns));
    for (std::size_t j = 0; j < edges.size(); ++j) {
      const std::int64_t a = edges[j].first->vertex(edges[j].second)->info().index;
      const std::int64_t b = edges[j].first->vertex(edges[j].third)->info().index;
      if (a >= 0) diagonal[a] += weight[j];
      if (b >= 0) diagonal[b] += weight[j];
      if (a >= 0 && b >= 0) {
        entries.emplace_back(Eigen::Index(a), Eigen::Index(b), -weight[j]);
        entries.emplace_back(Eigen::Index(b), Eigen::Index(a), -weight[j]);
      }
    }
    for (Vertex_handle v : vertices) {
      const std::int64_t r = v->info().index;
      if (r >= 0)
        entries.emplace_back(Eigen::Index(r), Eigen::Index(r), diagonal[r] + (v->info().input ? s.lambda : 0.0));
    }
    Eigen::SparseMatrix<double> A(unknowns, unknowns);
    A.setFromTriplets(entries.begin(), entries.end());
    entries.clear();
    entries.shrink_to_fit();
    if (!keep_going()) return false;
    stats_.assembly_seconds = seconds_since(start);
    start = std::chrono::steady_clock::now();
    Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper> cg;
    if (s.solver_tolerance > 0.0) cg.setTolerance(s.solver_tolerance);
    cg.compute(A);
    if (cg.info() != Eigen::Success) return false;
    const Eigen::VectorXd x = cg.solve(rhs);
    stats_.solver_iterations = std::size_t(cg.iterations());
    stats_.solver_error = cg.error();
    if (cg.info() != Eigen::Success || !x.allFinite()) return false;
    for (Vertex_handle v : vertices)
      if (v->info().index >= 0) v->info().f = x[v->info().index];

    // f = 0 at the input points' median value; f < 0 inside.
    std::vector<double> at_input;
    for (Vertex_handle v : vertices)
      if (v->info().input) at_input.push_back(v->info().f);
    if (at_input.empty()) return false;
    const std::size_t mid = at_input.size() / 2;
    std::nth_element(at_input.begin(), at_input.begin() + std::ptrdiff_t(mid), at_input.end());
    double median = at_input[mid];
    if (at_input.size() % 2 == 0)
      median = 0.5 * (median + *std::max_element(at_input.begin(), at_input.begin() + std::ptrdiff_t(mid)));
    std::size_t negative = 0;
    for (Vertex_handle v : hull)
      if (v->info().f - median < 0.0) ++negative;
    const double sign = negative > hull.size() / 2 ? -1.0 : 1.0;
    for (Vertex_handle v : vertices) v->info().f = sign * (v->info().f - median);
    stats_.solver_seconds = seconds_since(start);
    return true;
  }

  Dt dt_;
  Vec3 center_ = Vec3::Zero();
  double radius_ = 1.0;
  Poisson_implicit_stats stats_;
};

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_POISSON_IMPLICIT_H
