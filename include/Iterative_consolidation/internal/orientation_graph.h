// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The neighbour graph of normal orientation (ALGORITHMS.md 7.3): the symmetrised kNN graph, its
// minimum spanning forest (Kruskal over radix-sorted keys, union-find) and sign propagation along it.
// Used by both policies of orient_normals (internal/orient_normals_engine.h).

#ifndef ICON_INTERNAL_ORIENTATION_GRAPH_H
#define ICON_INTERNAL_ORIENTATION_GRAPH_H

#include <Iterative_consolidation/internal/neighbor_search.h>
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

/// Steepness of the edge {a, b}: s_ab = min(|n_a . u|, |n_b . u|), u = (p_b - p_a) / |p_b - p_a|.
/// Close to 1 when the edge runs along *both* normals, i.e. jumps between two facing sheets (a thin
/// part); small along a surface, also under noise (the minimum: noise tilts one end more than the
/// other). Used by the MST cost and by the sign relaxation (doc/Iterative_consolidation/normals.md, "Post-pass").
inline double edge_steepness(const Vec3& pa, const Vec3& pb, const Vec3& na, const Vec3& nb) {
  const Vec3 d = pb - pa;
  const double len = d.norm();
  if (!(len > 0.0)) return 0.0;
  return std::min(std::abs(na.dot(d)), std::abs(nb.dot(d))) / len;
}

/// Symmetrised k-nearest-neighbour graph: the undirected edge {i, j} exists when j is among the k
/// nearest other points of i OR i among those of j (Hoppe's Riemannian graph without the EMST).
/// Unlike CGAL's mst_orient_normals (edge only when j in kNN(i) and j > i) it does not depend on the
/// point order. Each edge is stored once, from the endpoint whose list produced it.
struct Knn_graph {
  std::size_t n = 0, k = 0;
  std::vector<Index> knn;             // n * k neighbour indices (sorted by (distance, index))
  std::vector<double> knn_d2;         // their squared distances
  std::vector<Index> edge_a, edge_b;  // undirected edges, a produced it from its list
};

/// The undirected edges of a graph whose rows (g.knn, g.knn_d2: each point's g.k nearest other
/// points, sorted by (distance, index)) are written: {i, j} once, from i's row when i < j or when i
/// is not among the k nearest of j.
template <class ConcurrencyTag>
void build_knn_graph_edges(Knn_graph& g) {
  const std::size_t n = g.n, k = g.k;
  // Is i among the k nearest of j? Exact test against j's k-th neighbour under the (distance, index)
  // order of the tree (squared_distance is symmetric bit for bit).
  auto in_knn_of = [&](Index i, Index j, double d2) {
    const Neighbor last{g.knn[j * k + k - 1], g.knn_d2[j * k + k - 1]};
    const Neighbor cand{i, d2};
    return !neighbor_less(last, cand);
  };
  auto keep = [&](std::size_t i, std::size_t r) {
    const Index j = g.knn[i * k + r];
    return Index(i) < j || !in_knn_of(Index(i), j, g.knn_d2[i * k + r]);
  };
  std::vector<std::size_t> count(n + 1, 0);
  for_each_index<ConcurrencyTag>(n, [&](std::size_t i) {
    std::size_t c = 0;
    for (std::size_t r = 0; r < k; ++r) c += keep(i, r);
    count[i + 1] = c;
  });
  for (std::size_t i = 0; i < n; ++i) count[i + 1] += count[i];
  g.edge_a.resize(count[n]);
  g.edge_b.resize(count[n]);
  for_each_index<ConcurrencyTag>(n, [&](std::size_t i) {
    std::size_t pos = count[i];
    for (std::size_t r = 0; r < k; ++r)
      if (keep(i, r)) {
        g.edge_a[pos] = Index(i);
        g.edge_b[pos] = g.knn[i * k + r];
        ++pos;
      }
  });
}

template <class ConcurrencyTag>
void build_knn_graph(const Vec3_array& points, const Kd_tree& tree, std::size_t k, Knn_graph& g) {
  const std::size_t n = points.size();
  k = std::min(k, n - 1);
  g.n = n;
  g.k = k;
  g.knn.resize(n * k);
  g.knn_d2.resize(n * k);
  const std::vector<Index> order = spatial_order<ConcurrencyTag>(points);
  // The k + 1 nearest points in Z-order through a Knn_chain (each query bounded by the previous
  // one), i itself dropped: the k nearest other points, as Kd_tree::knn_excluding() gives them.
  for_each_block<ConcurrencyTag>(n, normal_block_size, [&](std::size_t b, std::size_t e) {
    Knn_buffer buf;
    buf.reserve(k + 1);
    Knn_chain chain;
    for (std::size_t j = b; j < e; ++j) {
      const std::size_t i = order[j];
      chain.knn(tree, points[i], k + 1, buf);
      std::size_t r = 0;
      for (std::size_t q = 0; q < buf.size() && r < k; ++q) {
        if (buf[q].index == Index(i)) continue;
        g.knn[i * k + r] = buf[q].index;
        g.knn_d2[i * k + r] = buf[q].squared_distance;
        ++r;
      }
    }
  });
  build_knn_graph_edges<ConcurrencyTag>(g);
}

/// Union-find with path halving and union by size.
class Disjoint_sets {
 public:
  explicit Disjoint_sets(std::size_t n) : parent_(n), size_(n, 1) {
    std::iota(parent_.begin(), parent_.end(), Index(0));
  }
  Index find(Index x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
      x = parent_[x];
    }
    return x;
  }
  bool unite(Index a, Index b) {
    a = find(a);
    b = find(b);
    if (a == b) return false;
    if (size_[a] < size_[b] || (size_[a] == size_[b] && b < a)) std::swap(a, b);
    parent_[b] = a;
    size_[a] += size_[b];
    return true;
  }

 private:
  std::vector<Index> parent_;
  std::vector<Index> size_;
};

/// Stable LSD radix sort of `order` (edge ids) by the 32-bit keys key[id]: equal keys keep their
/// relative order, so the result is (key, id) order when `order` starts increasing. At most 4 passes
/// of 8 bits: a byte equal in every key is skipped (the patch flips' 16-bit keys take two).
inline void radix_sort_by_key(const std::vector<std::uint32_t>& key, std::vector<Index>& order) {
  // The four histograms in one pass over the keys; a byte that is the same in every key moves nothing.
  std::size_t hist[4][257] = {{0}};
  for (Index id : order) {
    const std::uint32_t k = key[id];
    for (int pass = 0; pass < 4; ++pass) ++hist[pass][((k >> (8 * pass)) & 0xFFu) + 1];
  }
  std::vector<Index> tmp;
  for (int pass = 0; pass < 4; ++pass) {
    std::size_t* h = hist[pass];
    if (std::find(h + 1, h + 257, order.size()) != h + 257) continue;  // constant byte
    if (tmp.empty()) tmp.resize(order.size());
    for (int b = 0; b < 256; ++b) h[b + 1] += h[b];
    const int shift = 8 * pass;
    for (Index id : order) tmp[h[(key[id] >> shift) & 0xFFu]++] = id;
    order.swap(tmp);
  }
}

/// Monotone 32-bit key of a non-negative float weight (IEEE bits of a positive float sort as integers).
inline std::uint32_t weight_key(double w) {
  float f = float(std::max(w, 0.0));
  std::uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return u;
}

/// Representative = smallest index of each set of `ds` (over points 0..n-1).
inline void representatives(Disjoint_sets& ds, std::size_t n, std::vector<Index>& component) {
  component.assign(n, std::numeric_limits<Index>::max());
  std::vector<Index> smallest(n, std::numeric_limits<Index>::max());
  for (std::size_t i = 0; i < n; ++i) {
    const Index r = ds.find(Index(i));
    if (smallest[r] == std::numeric_limits<Index>::max()) smallest[r] = Index(i);
    component[i] = smallest[r];
  }
}

/// Minimum spanning forest (Kruskal) of the graph under the 32-bit keys; returns the tree edges as
/// ids into g.edge_a/edge_b, and the component representative of every point in `component`
/// (the smallest point index of its component). `use` (optional, one flag per edge): only the
/// edges flagged take part (the forest of that subgraph, without copying it).
inline void spanning_forest(const Knn_graph& g, const std::vector<std::uint32_t>& key, std::vector<Index>& tree_edges,
                            std::vector<Index>& component, const std::vector<unsigned char>* use = nullptr) {
  const std::size_t m = g.edge_a.size();
  std::vector<Index> order;
  if (use) {
    order.reserve(m);
    for (std::size_t e = 0; e < m; ++e)
      if ((*use)[e]) order.push_back(Index(e));
  } else {
    order.resize(m);
    std::iota(order.begin(), order.end(), Index(0));
  }
  radix_sort_by_key(key, order);
  Disjoint_sets ds(g.n);
  tree_edges.clear();
  tree_edges.reserve(g.n);
  for (Index id : order)
    if (ds.unite(g.edge_a[id], g.edge_b[id])) {
      tree_edges.push_back(id);
      if (tree_edges.size() + 1 == g.n) break;
    }
  representatives(ds, g.n, component);
}

/// The component representative (smallest point index) of every point of the graph: the
/// `component` of spanning_forest(), without the forest.
inline void connected_components(const Knn_graph& g, std::vector<Index>& component) {
  Disjoint_sets ds(g.n);
  for (std::size_t e = 0; e < g.edge_a.size(); ++e) ds.unite(g.edge_a[e], g.edge_b[e]);
  representatives(ds, g.n, component);
}

/// Depth-first walk of the spanning forest from the component representatives (in increasing
/// order), tree edges in adjacency order: `enter(u)` when u is taken from the stack, `reach(edge id,
/// u, v)` when v is first reached from u (then pushed). Deterministic.
template <class Enter, class Reach>
void walk_forest(const Knn_graph& g, const std::vector<Index>& tree_edges, const std::vector<Index>& component,
                 Enter&& enter, Reach&& reach) {
  const std::size_t n = g.n;
  std::vector<Index> start(n + 1, 0), adj(2 * tree_edges.size());
  for (Index id : tree_edges) {
    ++start[g.edge_a[id] + 1];
    ++start[g.edge_b[id] + 1];
  }
  for (std::size_t i = 0; i < n; ++i) start[i + 1] += start[i];
  std::vector<Index> cursor(start.begin(), start.end() - 1);
  for (Index id : tree_edges) {
    adj[cursor[g.edge_a[id]]++] = id;
    adj[cursor[g.edge_b[id]]++] = id;
  }
  std::vector<unsigned char> done(n, 0);
  std::vector<Index> stack;
  for (std::size_t s = 0; s < n; ++s) {
    if (component[s] != Index(s)) continue;
    done[s] = 1;
    stack.push_back(Index(s));
    while (!stack.empty()) {
      const Index u = stack.back();
      stack.pop_back();
      enter(u);
      for (Index t = start[u]; t < start[u + 1]; ++t) {
        const Index id = adj[t];
        const Index v = g.edge_a[id] == u ? g.edge_b[id] : g.edge_a[id];
        if (done[v]) continue;
        reach(id, u, v);
        done[v] = 1;
        stack.push_back(v);
      }
    }
  }
}

/// Propagates signs along the forest. `flip_rule(edge id, from, to)` returns true when, with
/// normals[from] final, normals[to] must be negated. Roots: the component representatives.
template <class FlipRule>
void propagate_on_forest(const Knn_graph& g, const std::vector<Index>& tree_edges, const std::vector<Index>& component,
                         Vec3_array& normals, FlipRule&& flip_rule) {
  walk_forest(
      g, tree_edges, component, [](Index) {},
      [&](Index id, Index u, Index v) {
        if (flip_rule(id, u, v)) normals[v] = -normals[v];
      });
}

}  // namespace internal
}  // namespace ICon

#endif  // ICON_INTERNAL_ORIENTATION_GRAPH_H
