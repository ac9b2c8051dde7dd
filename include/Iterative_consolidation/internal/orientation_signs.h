// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The sign post-pass of normal orientation (doc/Iterative_consolidation/normals.md, "Post-pass"):
// a signed coupling per graph edge, Jacobi sign relaxation, and flips of whole spanning subtrees.

#ifndef ICON_INTERNAL_ORIENTATION_SIGNS_H
#define ICON_INTERNAL_ORIENTATION_SIGNS_H

#include <Iterative_consolidation/internal/orientation_graph.h>
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/types.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <numeric>
#include <vector>

namespace ICon {
namespace internal {

/// Sign relaxation (post-pass): at most this many Jacobi rounds per call.
constexpr std::size_t relaxation_rounds = 3;

/// Subtree flips (MST post-pass): at most this many subtrees flipped, each of at least k points.
constexpr std::size_t subtree_flip_passes = 4;

/// The neighbour graph with one signed coupling per edge, as adjacency lists, for the sign
/// post-pass. c_ab > 0: the ends should keep their relative sign, c_ab < 0: they should not; |c_ab|
/// is the confidence. For signs s (s_i = +-1, applied to the current normals) the energy is
/// E(s) = - sum_edges c_ab s_a s_b. The neighbours of i are its k nearest (kNN slots, `knn`, with
/// `slot_coupling`) followed by the extra list [start[i], start[i + 1]) (`neighbor`, `coupling`).
struct Signed_graph {
  std::size_t k = 0;
  const Index* knn = nullptr;
  std::vector<float> slot_coupling;
  std::vector<Index> start, neighbor;
  std::vector<float> coupling;
  template <class F>
  void for_each_neighbor(std::size_t i, F&& f) const {
    for (std::size_t r = 0; r < k; ++r) f(knn[i * k + r], slot_coupling[i * k + r]);
    for (Index t = start[i]; t < start[i + 1]; ++t) f(neighbor[t], coupling[t]);
  }
};

/// From the edge list: every edge in the extra lists of both ends (no kNN slots).
inline void build_signed_graph(const Knn_graph& g, const std::vector<float>& edge_coupling, Signed_graph& sg) {
  const std::size_t n = g.n, m = g.edge_a.size();
  sg.k = 0;
  sg.knn = nullptr;
  sg.slot_coupling.clear();
  sg.start.assign(n + 1, 0);
  sg.neighbor.resize(2 * m);
  sg.coupling.resize(2 * m);
  for (std::size_t e = 0; e < m; ++e) {
    ++sg.start[g.edge_a[e] + 1];
    ++sg.start[g.edge_b[e] + 1];
  }
  for (std::size_t i = 0; i < n; ++i) sg.start[i + 1] += sg.start[i];
  std::vector<Index> cursor(sg.start.begin(), sg.start.end() - 1);
  for (std::size_t e = 0; e < m; ++e) {
    const Index a = g.edge_a[e], b = g.edge_b[e];
    sg.neighbor[cursor[a]] = b;
    sg.coupling[cursor[a]++] = edge_coupling[e];
    sg.neighbor[cursor[b]] = a;
    sg.coupling[cursor[b]++] = edge_coupling[e];
  }
}

/// From the kNN lists (faster: the slots are filled in parallel, in place): the k nearest of i, plus
/// the reverse-only neighbours j (i among the k nearest of j, j not among those of i) in the extra
/// list. `pair_coupling(a, b)` must be symmetric.
template <class ConcurrencyTag, class PairCoupling>
void build_signed_graph_from_knn(const Knn_graph& g, PairCoupling&& pair_coupling, Signed_graph& sg) {
  const std::size_t n = g.n, k = g.k;
  sg.k = k;
  sg.knn = g.knn.data();
  sg.slot_coupling.resize(n * k);
  // Slot (i, r) holding j needs the reverse entry i in j's extra list when i is not among the k
  // nearest of j (same exact test as build_knn_graph).
  std::vector<unsigned char> reverse_only(n * k);
  for_each_index<ConcurrencyTag>(n, [&](std::size_t i) {
    for (std::size_t r = 0; r < k; ++r) {
      const Index j = g.knn[i * k + r];
      sg.slot_coupling[i * k + r] = pair_coupling(Index(i), j);
      const Neighbor last{g.knn[j * k + k - 1], g.knn_d2[j * k + k - 1]};
      reverse_only[i * k + r] = neighbor_less(last, Neighbor{Index(i), g.knn_d2[i * k + r]});
    }
  });
  sg.start.assign(n + 1, 0);
  for (std::size_t s = 0; s < n * k; ++s)
    if (reverse_only[s]) ++sg.start[g.knn[s] + 1];
  for (std::size_t i = 0; i < n; ++i) sg.start[i + 1] += sg.start[i];
  sg.neighbor.resize(sg.start[n]);
  sg.coupling.resize(sg.start[n]);
  std::vector<Index> cursor(sg.start.begin(), sg.start.end() - 1);
  for (std::size_t s = 0; s < n * k; ++s)
    if (reverse_only[s]) {
      const Index j = g.knn[s];
      sg.neighbor[cursor[j]] = Index(s / k);
      sg.coupling[cursor[j]++] = sg.slot_coupling[s];
    }
}

/// Coupling of the post-pass: c_ab = (n_a . n_b) (1 - s_ab)^2 (s_ab: edge_steepness). Its sign is
/// Hoppe's rule, its weight the agreement |n_a . n_b| (a neighbour whose normal is nearly
/// perpendicular hardly votes), lowered on steep edges, which join facing sheets and vote wrong.
inline float relaxation_coupling(const Vec3& pa, const Vec3& pb, const Vec3& na, const Vec3& nb) {
  const double t = 1.0 - edge_steepness(pa, pb, na, nb);
  return float(na.dot(nb) * t * t);
}

/// Coupling of the priority policy's last pass (orient_normals_priority, step 6): the interaction
/// energy of two surface dipoles, the kernel of the generalized winding number's gradient,
///   c_ab = (n_a . n_b - 3 (n_a . u)(n_b . u)) (rho / |d|)^3,  d = p_b - p_a, u = d / |d|,
/// rho the geometric mean of the two ends' nearest-neighbour distances (so |c_ab| <= 2 on a kNN edge).
/// On a tangential edge (u perpendicular to both normals) it is Hoppe's n_a . n_b; on an edge across
/// a thin part (u along the normals) it is -2 n_a . n_b: facing sheets with opposite normals agree,
/// the case Hoppe's rule and relaxation_coupling get wrong where the slab test sees no two sheets.
/// Per edge it is noisy (depth noise tilts u), so it only decides whole subtrees (flip_subtrees).
inline float dipole_coupling(const Vec3& pa, const Vec3& pb, const Vec3& na, const Vec3& nb, double rho) {
  const Vec3 d = pb - pa;
  const double len = d.norm();
  if (!(len > 0.0) || !(rho > 0.0)) return float(na.dot(nb));  // coincident points: one surface point
  const Vec3 u = d / len;
  const double r = std::min(1.0, rho / len);
  return float((na.dot(nb) - 3.0 * na.dot(u) * nb.dot(u)) * r * r * r);
}

/// Sign relaxation: point i flips when its weighted vote disagrees,
///   v_i = s_i sum_j c_ij s_j < 0,
/// in Jacobi rounds (every vote reads the previous round's signs), until no point flips or after
/// `max_rounds`. Each point sums its own list in a fixed order: bit-identical for any thread count.
/// Returns the number of flips.
template <class ConcurrencyTag>
std::size_t relax_signs(const Signed_graph& sg, std::vector<signed char>& sign, std::size_t max_rounds) {
  const std::size_t n = sign.size();
  std::vector<signed char> next(n);
  std::size_t flips = 0;
  for (std::size_t round = 0; round < max_rounds; ++round) {
    for_each_index<ConcurrencyTag>(n, [&](std::size_t i) {
      double v = 0.0;
      sg.for_each_neighbor(i, [&](Index j, float c) { v += double(c) * double(sign[j]); });
      next[i] = double(sign[i]) * v < 0.0 ? static_cast<signed char>(-sign[i]) : sign[i];
    });
    std::size_t f = 0;
    for (std::size_t i = 0; i < n; ++i) f += next[i] != sign[i];
    sign.swap(next);
    flips += f;
    if (f == 0) break;
  }
  return flips;
}

/// Subtree flips (MST post-pass): a whole patch that the tree entered through a wrong edge (across a
/// thin part) cannot be fixed point by point. For the tree edge above c, let S(c) be the subtree of
/// c; the cut value V(c) = sum over graph edges {a, b} with exactly one end in S(c) of c_ab s_a s_b.
/// Negating S(c) changes the energy by 2 V(c): when V(c) < 0 the graph as a whole disagrees with the
/// tree's decision at that edge. Computed for every c at once: V(c) = sum_{v in S(c)} (x_v - 2 y_v),
/// x_v = s_v sum_j c_vj s_j (all edges at v), y_v = sum of c_ab s_a s_b over the edges whose lowest
/// common ancestor is v (Tarjan's offline LCA over a reverse preorder). Per pass, the subtree of at
/// least `min_size` points (and as many in the rest of its tree) with the most negative V is
/// negated, provided V < -min_margin * A(c), A(c) the sum of |c_ab| over the same cut edges (the
/// same LCA sums, on |c_ab|): a cut that its edges contradict by a small majority is kept; at most
/// `passes` passes. With `counts`, only the points i with (*counts)[i] != 0 count towards min_size.
/// Sequential, fixed order: deterministic. Returns the number of subtrees flipped.
inline std::size_t flip_subtrees(const Knn_graph& g, const Signed_graph& sg, const std::vector<Index>& tree_edges,
                                 const std::vector<Index>& component, std::vector<signed char>& sign,
                                 std::size_t passes, std::size_t min_size, double min_margin = 0.0,
                                 const std::vector<unsigned char>* counts = nullptr) {
  const std::size_t n = g.n;
  const Index none = std::numeric_limits<Index>::max();
  // x_v = s_v sum_j c_vj s_j; no edge with c_ab s_a s_b < 0 means V >= 0 everywhere: nothing to do
  // (the usual case on clean data: the tree is skipped). za: the same sums on |c|.
  std::vector<double> z(n), za(n);
  auto sweep = [&]() {
    bool any = false;
    for (std::size_t i = 0; i < n; ++i) {
      double x = 0.0, xa = 0.0;
      sg.for_each_neighbor(i, [&](Index j, float c) {
        const double q = double(c) * double(sign[j]);
        x += q;
        xa += std::abs(double(c));
        any = any || double(sign[i]) * q < 0.0;
      });
      z[i] = double(sign[i]) * x;
      za[i] = xa;
    }
    return any;
  };
  if (passes == 0 || !sweep()) return 0;
  // Preorder from the component representatives: every subtree is a contiguous range of `pre`.
  std::vector<Index> parent(n, none), pre, pos(n), size(n, 1);
  pre.reserve(n);
  walk_forest(
      g, tree_edges, component, [&](Index u) { pre.push_back(u); }, [&](Index, Index u, Index v) { parent[v] = u; });
  for (std::size_t k = 0; k < n; ++k) pos[pre[k]] = Index(k);
  // counted[u]: the points of the subtree of u that count towards min_size.
  std::vector<Index> counted(n);
  for (std::size_t i = 0; i < n; ++i) counted[i] = (!counts || (*counts)[i]) ? 1 : 0;
  for (std::size_t k = n; k-- > 0;)
    if (parent[pre[k]] != none) {
      size[parent[pre[k]]] += size[pre[k]];
      counted[parent[pre[k]]] += counted[pre[k]];
    }
  // Negating a subtree is negating the rest of its tree, relative to it: both must hold min_size
  // points (a subtree of all points but one would flip one point in effect).
  std::vector<Index> tree_counted(n);
  for (std::size_t k = 0; k < n; ++k) {
    const Index u = pre[k];
    tree_counted[u] = parent[u] == none ? counted[u] : tree_counted[parent[u]];
  }
  std::vector<Index> ancestor(n);
  std::vector<unsigned char> done(n);
  std::size_t flipped = 0;
  for (std::size_t pass = 0; pass < passes; ++pass) {
    if (pass > 0 && !sweep()) break;
    // Reverse preorder = a postorder: each edge is seen once, from the end processed second.
    Disjoint_sets ds(n);
    std::fill(done.begin(), done.end(), 0);
    for (std::size_t k = n; k-- > 0;) {
      const Index u = pre[k];
      done[u] = 1;
      ancestor[ds.find(u)] = u;
      sg.for_each_neighbor(u, [&](Index w, float c) {
        if (done[w] && w != u) {
          const Index lca = ancestor[ds.find(w)];
          z[lca] -= 2.0 * double(c) * double(sign[u]) * double(sign[w]);
          za[lca] -= 2.0 * std::abs(double(c));
        }
      });
      if (parent[u] != none) {
        ds.unite(parent[u], u);
        ancestor[ds.find(parent[u])] = parent[u];
      }
    }
    double best = 0.0;
    Index at = none;
    for (std::size_t k = n; k-- > 0;) {  // subtree sums, children first
      const Index u = pre[k];
      if (parent[u] == none) continue;
      if (z[u] < best && counted[u] >= min_size && tree_counted[u] - counted[u] >= min_size &&
          z[u] < -min_margin * za[u]) {
        best = z[u];
        at = u;
      }
      z[parent[u]] += z[u];
      za[parent[u]] += za[u];
    }
    if (at == none) break;
    for (Index k = pos[at]; k < pos[at] + size[at]; ++k) sign[pre[k]] = static_cast<signed char>(-sign[pre[k]]);
    ++flipped;
  }
  return flipped;
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_ORIENTATION_SIGNS_H
