// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Consistent orientation of the normals of a whole point cloud (ALGORITHMS.md section 7).
#ifndef ICON_ORIENT_NORMALS_H
#define ICON_ORIENT_NORMALS_H

#include <Iterative_consolidation/exceptions.h>
#include <Iterative_consolidation/internal/callback.h>
#include <Iterative_consolidation/internal/neighbor_search.h>
#include <Iterative_consolidation/internal/normal_estimation.h>
#include <Iterative_consolidation/internal/parallel.h>
#include <Iterative_consolidation/internal/point_range.h>
#include <Iterative_consolidation/internal/types.h>
#include <Iterative_consolidation/internal/validation.h>
#include <Iterative_consolidation/named_parameters.h>

#include <CGAL/tags.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <numeric>
#include <vector>

namespace ICon {

/// \ingroup PkgIconNormals
/// The orientation policies of `orient_normals()` (option `orientation_policy`).
enum class Orientation_policy {
  /// Hoppe et al. 1992: minimum spanning tree of the symmetrised kNN graph with edge cost
  /// 1 - |n_i . n_j| + s_ij (s_ij: steepness of the edge, see internal::edge_steepness), signs
  /// propagated along the tree, then a sign post-pass (relaxation and subtree flips). The default.
  MINIMUM_SPANNING_TREE,
  /// In the spirit of [HLZ*09] (ALGORITHMS.md 7.2): priority-driven propagation in which fronts stop
  /// at thin features (regions on either side are then related by a vote over all their edges, with
  /// the "back to back" rule across the feature), alternated with orientation-aware PCA, which also
  /// re-estimates the normals.
  PRIORITY_PROPAGATION
};

/// \ingroup PkgIconNormals
/// What `orient_normals()` did.
struct Orientation_report {
  /// Connected components of the neighbour graph; each was oriented (and seeded outward) on its own.
  std::size_t number_of_components = 0;
  /// Components whose outward direction could not be decided from their own geometry (an open
  /// sheet, a plane); they were oriented away from the centroid of the whole cloud, or, failing
  /// that, so that their highest point's normal points up (+z), as CGAL does.
  std::size_t number_of_ambiguous_components = 0;
  /// Graph edges recognised as joining two facing sheets of a thin feature (PRIORITY_PROPAGATION only).
  std::size_t number_of_thin_feature_edges = 0;
  /// False when the callback cancelled the operation (the normals are then left unchanged).
  bool completed = true;
};

namespace internal {

/// Outward test of a component (ALGORITHMS.md 7.1 [R], "or better" than an extreme point): by the
/// divergence theorem, for a closed surface with outward normals sum_i a_i n_i . (p_i - c) = 3 V > 0
/// for any c (a_i the area of sample i, estimated by its squared k-th neighbour distance). The sign
/// is trusted when the sum is at least `outward_confidence` times the sum of the absolute terms.
constexpr double outward_confidence = 0.1;
/// The area proxy of a sample in the outward test is clamped at this many times the median of its
/// component (a surface sample's squared k-th neighbour distance varies by a few times with the
/// sampling density; an isolated outlier's by orders of magnitude).
constexpr double outward_area_clamp = 4.0;

/// Thin-feature detection (PRIORITY_PROPAGATION): the signed heights n_i . (p_j - p_i) of i's
/// neighbours are split at their largest gap; when that gap exceeds `thin_gap_factor` times the RMS
/// spread of the heights on i's own side (and `thin_min_gap` of the neighbourhood radius), with at
/// least `thin_min_points` neighbours beyond it, those neighbours lie on a facing sheet.
constexpr double thin_gap_factor = 4.0;
constexpr double thin_min_gap = 0.05;
constexpr std::size_t thin_min_points = 3;

/// Steepness of the edge {a, b}: s_ab = min(|n_a . u|, |n_b . u|), u = (p_b - p_a) / |p_b - p_a|.
/// Close to 1 when the edge runs along *both* normals, i.e. jumps between two facing sheets (a thin
/// part); small along a surface, also under noise (the minimum: noise tilts one end more than the
/// other). Used by the MST cost and by the sign relaxation (orient_normals.md, "Post-pass").
inline double edge_steepness(const Vec3& pa, const Vec3& pb, const Vec3& na, const Vec3& nb)
{
  const Vec3 d = pb - pa;
  const double len = d.norm();
  if(!(len > 0.0)) return 0.0;
  return std::min(std::abs(na.dot(d)), std::abs(nb.dot(d))) / len;
}

/// MST policy: edge cost 1 - |n_a . n_b| + sheet_penalty * s_ab (s_ab: edge_steepness), so that the
/// tree goes around a thin part rather than across it. Measured (normals.md, "Post-pass"): with 1,
/// no test shape is behind CGAL's mst_orient_normals; with 0.5 or 2 the cow is (by 5 / 2 points).
constexpr double sheet_penalty = 1.0;

/// Sign relaxation (post-pass): at most this many Jacobi rounds per call.
constexpr std::size_t relaxation_rounds = 3;

/// Subtree flips (MST post-pass): at most this many subtrees flipped, each of at least k points.
constexpr std::size_t subtree_flip_passes = 4;

/// Symmetrised k-nearest-neighbour graph: the undirected edge {i, j} exists when j is among the k
/// nearest other points of i OR i among those of j (Hoppe's Riemannian graph without the EMST).
/// Unlike CGAL's mst_orient_normals (edge only when j in kNN(i) and j > i) it does not depend on the
/// point order. Each edge is stored once, from the endpoint whose list produced it.
struct Knn_graph {
  std::size_t n = 0, k = 0;
  std::vector<Index> knn;        // n * k neighbour indices (sorted by (distance, index))
  std::vector<double> knn_d2;    // their squared distances
  std::vector<Index> edge_a, edge_b;  // undirected edges, a produced it from its list
};

template <class ConcurrencyTag>
void build_knn_graph(const Vec3_array& points, const Kd_tree& tree, std::size_t k, Knn_graph& g)
{
  const std::size_t n = points.size();
  k = std::min(k, n - 1);
  g.n = n;
  g.k = k;
  g.knn.resize(n * k);
  g.knn_d2.resize(n * k);
  const std::vector<Index> order = spatial_order<ConcurrencyTag>(points);
  for_each_block<ConcurrencyTag>(n, normal_block_size, [&](std::size_t b, std::size_t e) {
    Knn_buffer buf;
    buf.reserve(k);
    for(std::size_t j = b; j < e; ++j) {
      const std::size_t i = order[j];
      tree.knn_excluding(points[i], Index(i), k, buf);
      for(std::size_t r = 0; r < k; ++r) {
        g.knn[i * k + r] = buf[r].index;
        g.knn_d2[i * k + r] = buf[r].squared_distance;
      }
    }
  });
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
    for(std::size_t r = 0; r < k; ++r) c += keep(i, r);
    count[i + 1] = c;
  });
  for(std::size_t i = 0; i < n; ++i) count[i + 1] += count[i];
  g.edge_a.resize(count[n]);
  g.edge_b.resize(count[n]);
  for_each_index<ConcurrencyTag>(n, [&](std::size_t i) {
    std::size_t pos = count[i];
    for(std::size_t r = 0; r < k; ++r)
      if(keep(i, r)) {
        g.edge_a[pos] = Index(i);
        g.edge_b[pos] = g.knn[i * k + r];
        ++pos;
      }
  });
}

/// Union-find with path halving and union by size.
class Disjoint_sets {
public:
  explicit Disjoint_sets(std::size_t n) : parent_(n), size_(n, 1) { std::iota(parent_.begin(), parent_.end(), Index(0)); }
  Index find(Index x) {
    while(parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
      x = parent_[x];
    }
    return x;
  }
  bool unite(Index a, Index b) {
    a = find(a);
    b = find(b);
    if(a == b) return false;
    if(size_[a] < size_[b] || (size_[a] == size_[b] && b < a)) std::swap(a, b);
    parent_[b] = a;
    size_[a] += size_[b];
    return true;
  }
private:
  std::vector<Index> parent_;
  std::vector<Index> size_;
};

/// Stable LSD radix sort of `order` (edge ids) by the 32-bit keys key[id]: equal keys keep their
/// relative order, so the result is (key, id) order when `order` starts increasing. 4 passes of 8 bits.
inline void radix_sort_by_key(const std::vector<std::uint32_t>& key, std::vector<Index>& order)
{
  std::vector<Index> tmp(order.size());
  for(int pass = 0; pass < 4; ++pass) {
    const int shift = 8 * pass;
    std::size_t hist[257] = {0};
    for(Index id : order) ++hist[((key[id] >> shift) & 0xFFu) + 1];
    if(hist[1] == order.size()) continue;  // this byte is constant: nothing moves
    for(int b = 0; b < 256; ++b) hist[b + 1] += hist[b];
    for(Index id : order) tmp[hist[(key[id] >> shift) & 0xFFu]++] = id;
    order.swap(tmp);
  }
}

/// Monotone 32-bit key of a non-negative float weight (IEEE bits of a positive float sort as integers).
inline std::uint32_t weight_key(double w)
{
  float f = float(std::max(w, 0.0));
  std::uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return u;
}

/// Minimum spanning forest (Kruskal) of the graph under the 32-bit keys; returns the tree edges as
/// ids into g.edge_a/edge_b, and the component representative of every point in `component`
/// (the smallest point index of its component).
inline void spanning_forest(const Knn_graph& g, const std::vector<std::uint32_t>& key,
                            std::vector<Index>& tree_edges, std::vector<Index>& component)
{
  const std::size_t m = g.edge_a.size();
  std::vector<Index> order(m);
  std::iota(order.begin(), order.end(), Index(0));
  radix_sort_by_key(key, order);
  Disjoint_sets ds(g.n);
  tree_edges.clear();
  tree_edges.reserve(g.n);
  for(Index id : order)
    if(ds.unite(g.edge_a[id], g.edge_b[id])) {
      tree_edges.push_back(id);
      if(tree_edges.size() + 1 == g.n) break;
    }
  // Representative = smallest index of the component.
  component.assign(g.n, std::numeric_limits<Index>::max());
  std::vector<Index> smallest(g.n, std::numeric_limits<Index>::max());
  for(std::size_t i = 0; i < g.n; ++i) {
    const Index r = ds.find(Index(i));
    if(smallest[r] == std::numeric_limits<Index>::max()) smallest[r] = Index(i);
    component[i] = smallest[r];
  }
}

/// Depth-first walk of the spanning forest from the component representatives (in increasing
/// order), tree edges in adjacency order: `enter(u)` when u is taken from the stack, `reach(edge id,
/// u, v)` when v is first reached from u (then pushed). Deterministic.
template <class Enter, class Reach>
void walk_forest(const Knn_graph& g, const std::vector<Index>& tree_edges, const std::vector<Index>& component,
                 Enter&& enter, Reach&& reach)
{
  const std::size_t n = g.n;
  std::vector<Index> start(n + 1, 0), adj(2 * tree_edges.size());
  for(Index id : tree_edges) {
    ++start[g.edge_a[id] + 1];
    ++start[g.edge_b[id] + 1];
  }
  for(std::size_t i = 0; i < n; ++i) start[i + 1] += start[i];
  std::vector<Index> cursor(start.begin(), start.end() - 1);
  for(Index id : tree_edges) {
    adj[cursor[g.edge_a[id]]++] = id;
    adj[cursor[g.edge_b[id]]++] = id;
  }
  std::vector<unsigned char> done(n, 0);
  std::vector<Index> stack;
  for(std::size_t s = 0; s < n; ++s) {
    if(component[s] != Index(s)) continue;
    done[s] = 1;
    stack.push_back(Index(s));
    while(!stack.empty()) {
      const Index u = stack.back();
      stack.pop_back();
      enter(u);
      for(Index t = start[u]; t < start[u + 1]; ++t) {
        const Index id = adj[t];
        const Index v = g.edge_a[id] == u ? g.edge_b[id] : g.edge_a[id];
        if(done[v]) continue;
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
void propagate_on_forest(const Knn_graph& g, const std::vector<Index>& tree_edges,
                         const std::vector<Index>& component, Vec3_array& normals, FlipRule&& flip_rule)
{
  walk_forest(g, tree_edges, component, [](Index) {}, [&](Index id, Index u, Index v) {
    if(flip_rule(id, u, v)) normals[v] = -normals[v];
  });
}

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
  void for_each_neighbor(std::size_t i, F&& f) const
  {
    for(std::size_t r = 0; r < k; ++r) f(knn[i * k + r], slot_coupling[i * k + r]);
    for(Index t = start[i]; t < start[i + 1]; ++t) f(neighbor[t], coupling[t]);
  }
};

/// From the edge list: every edge in the extra lists of both ends (no kNN slots).
inline void build_signed_graph(const Knn_graph& g, const std::vector<float>& edge_coupling, Signed_graph& sg)
{
  const std::size_t n = g.n, m = g.edge_a.size();
  sg.k = 0;
  sg.knn = nullptr;
  sg.slot_coupling.clear();
  sg.start.assign(n + 1, 0);
  sg.neighbor.resize(2 * m);
  sg.coupling.resize(2 * m);
  for(std::size_t e = 0; e < m; ++e) {
    ++sg.start[g.edge_a[e] + 1];
    ++sg.start[g.edge_b[e] + 1];
  }
  for(std::size_t i = 0; i < n; ++i) sg.start[i + 1] += sg.start[i];
  std::vector<Index> cursor(sg.start.begin(), sg.start.end() - 1);
  for(std::size_t e = 0; e < m; ++e) {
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
void build_signed_graph_from_knn(const Knn_graph& g, PairCoupling&& pair_coupling, Signed_graph& sg)
{
  const std::size_t n = g.n, k = g.k;
  sg.k = k;
  sg.knn = g.knn.data();
  sg.slot_coupling.resize(n * k);
  // Slot (i, r) holding j needs the reverse entry i in j's extra list when i is not among the k
  // nearest of j (same exact test as build_knn_graph).
  std::vector<unsigned char> reverse_only(n * k);
  for_each_index<ConcurrencyTag>(n, [&](std::size_t i) {
    for(std::size_t r = 0; r < k; ++r) {
      const Index j = g.knn[i * k + r];
      sg.slot_coupling[i * k + r] = pair_coupling(Index(i), j);
      const Neighbor last{g.knn[j * k + k - 1], g.knn_d2[j * k + k - 1]};
      reverse_only[i * k + r] = neighbor_less(last, Neighbor{Index(i), g.knn_d2[i * k + r]});
    }
  });
  sg.start.assign(n + 1, 0);
  for(std::size_t s = 0; s < n * k; ++s)
    if(reverse_only[s]) ++sg.start[g.knn[s] + 1];
  for(std::size_t i = 0; i < n; ++i) sg.start[i + 1] += sg.start[i];
  sg.neighbor.resize(sg.start[n]);
  sg.coupling.resize(sg.start[n]);
  std::vector<Index> cursor(sg.start.begin(), sg.start.end() - 1);
  for(std::size_t s = 0; s < n * k; ++s)
    if(reverse_only[s]) {
      const Index j = g.knn[s];
      sg.neighbor[cursor[j]] = Index(s / k);
      sg.coupling[cursor[j]++] = sg.slot_coupling[s];
    }
}

/// Coupling of the post-pass: c_ab = (n_a . n_b) (1 - s_ab)^2 (s_ab: edge_steepness). Its sign is
/// Hoppe's rule, its weight the agreement |n_a . n_b| (a neighbour whose normal is nearly
/// perpendicular hardly votes), lowered on steep edges, which join facing sheets and vote wrong.
inline float relaxation_coupling(const Vec3& pa, const Vec3& pb, const Vec3& na, const Vec3& nb)
{
  const double t = 1.0 - edge_steepness(pa, pb, na, nb);
  return float(na.dot(nb) * t * t);
}

/// Sign relaxation: point i flips when its weighted vote disagrees,
///   v_i = s_i sum_j c_ij s_j < 0,
/// in Jacobi rounds (every vote reads the previous round's signs), until no point flips or after
/// `max_rounds`. Each point sums its own list in a fixed order: bit-identical for any thread count.
/// Returns the number of flips.
template <class ConcurrencyTag>
std::size_t relax_signs(const Signed_graph& sg, std::vector<signed char>& sign, std::size_t max_rounds)
{
  const std::size_t n = sign.size();
  std::vector<signed char> next(n);
  std::size_t flips = 0;
  for(std::size_t round = 0; round < max_rounds; ++round) {
    for_each_index<ConcurrencyTag>(n, [&](std::size_t i) {
      double v = 0.0;
      sg.for_each_neighbor(i, [&](Index j, float c) { v += double(c) * double(sign[j]); });
      next[i] = double(sign[i]) * v < 0.0 ? static_cast<signed char>(-sign[i]) : sign[i];
    });
    std::size_t f = 0;
    for(std::size_t i = 0; i < n; ++i) f += next[i] != sign[i];
    sign.swap(next);
    flips += f;
    if(f == 0) break;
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
/// least `min_size` points with the most negative V is negated; at most `passes` passes. Sequential,
/// fixed order: deterministic. Returns the number of subtrees flipped.
inline std::size_t flip_subtrees(const Knn_graph& g, const Signed_graph& sg, const std::vector<Index>& tree_edges,
                                 const std::vector<Index>& component, std::vector<signed char>& sign,
                                 std::size_t passes, std::size_t min_size)
{
  const std::size_t n = g.n;
  const Index none = std::numeric_limits<Index>::max();
  // x_v = s_v sum_j c_vj s_j; no edge with c_ab s_a s_b < 0 means V >= 0 everywhere: nothing to do
  // (the usual case on clean data: the tree is skipped).
  std::vector<double> z(n);
  auto sweep = [&]() {
    bool any = false;
    for(std::size_t i = 0; i < n; ++i) {
      double x = 0.0;
      sg.for_each_neighbor(i, [&](Index j, float c) {
        const double q = double(c) * double(sign[j]);
        x += q;
        any = any || double(sign[i]) * q < 0.0;
      });
      z[i] = double(sign[i]) * x;
    }
    return any;
  };
  if(passes == 0 || !sweep()) return 0;
  // Preorder from the component representatives: every subtree is a contiguous range of `pre`.
  std::vector<Index> parent(n, none), pre, pos(n), size(n, 1);
  pre.reserve(n);
  walk_forest(g, tree_edges, component, [&](Index u) { pre.push_back(u); },
              [&](Index, Index u, Index v) { parent[v] = u; });
  for(std::size_t k = 0; k < n; ++k) pos[pre[k]] = Index(k);
  for(std::size_t k = n; k-- > 0;)
    if(parent[pre[k]] != none) size[parent[pre[k]]] += size[pre[k]];
  std::vector<Index> ancestor(n);
  std::vector<unsigned char> done(n);
  std::size_t flipped = 0;
  for(std::size_t pass = 0; pass < passes; ++pass) {
    if(pass > 0 && !sweep()) break;
    // Reverse preorder = a postorder: each edge is seen once, from the end processed second.
    Disjoint_sets ds(n);
    std::fill(done.begin(), done.end(), 0);
    for(std::size_t k = n; k-- > 0;) {
      const Index u = pre[k];
      done[u] = 1;
      ancestor[ds.find(u)] = u;
      sg.for_each_neighbor(u, [&](Index w, float c) {
        if(done[w] && w != u) z[ancestor[ds.find(w)]] -= 2.0 * double(c) * double(sign[u]) * double(sign[w]);
      });
      if(parent[u] != none) {
        ds.unite(parent[u], u);
        ancestor[ds.find(parent[u])] = parent[u];
      }
    }
    double best = 0.0;
    Index at = none;
    for(std::size_t k = n; k-- > 0;) {  // subtree sums, children first
      const Index u = pre[k];
      if(parent[u] == none) continue;
      if(z[u] < best && size[u] >= min_size) {
        best = z[u];
        at = u;
      }
      z[parent[u]] += z[u];
    }
    if(at == none) break;
    for(Index k = pos[at]; k < pos[at] + size[at]; ++k) sign[pre[k]] = static_cast<signed char>(-sign[pre[k]]);
    ++flipped;
  }
  return flipped;
}

/// Orients each component outward (see `outward_confidence`); returns the number of ambiguous ones.
inline std::size_t orient_components_outward(const Vec3_array& points, const Knn_graph& g,
                                             const std::vector<Index>& component, Vec3_array& normals)
{
  const std::size_t n = points.size();
  std::vector<Index> comp_id(n);
  std::vector<Index> reps;
  {
    std::vector<Index> id_of(n, std::numeric_limits<Index>::max());
    for(std::size_t i = 0; i < n; ++i) {
      const Index r = component[i];
      if(id_of[r] == std::numeric_limits<Index>::max()) {
        id_of[r] = Index(reps.size());
        reps.push_back(r);
      }
      comp_id[i] = id_of[r];
    }
  }
  const std::size_t c = reps.size();
  // Area proxy of each sample: squared distance to its k-th neighbour (k >= 1), clamped at
  // outward_area_clamp times its component's median: isolated outliers have huge kNN distances
  // and random normals, and unclamped they decide the sign of the whole sum (a cow scan with 2%
  // outliers came out 99% inward).
  std::vector<double> area_of(n, 1.0);
  if(g.k > 0) {
    for(std::size_t i = 0; i < n; ++i) area_of[i] = g.knn_d2[i * g.k + g.k - 1];
    std::vector<std::vector<double>> per(c);
    for(std::size_t i = 0; i < n; ++i) per[comp_id[i]].push_back(area_of[i]);
    std::vector<double> cap(c);
    for(std::size_t j = 0; j < c; ++j) {
      std::vector<double>& v = per[j];
      std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
      cap[j] = outward_area_clamp * v[v.size() / 2];
    }
    for(std::size_t i = 0; i < n; ++i) area_of[i] = std::min(area_of[i], cap[comp_id[i]]);
  }
  auto area = [&](std::size_t i) { return area_of[i]; };
  std::vector<Vec3> centroid(c, Vec3::Zero());
  std::vector<double> weight(c, 0.0), flux(c, 0.0), abs_flux(c, 0.0), gflux(c, 0.0), gabs(c, 0.0);
  std::vector<Index> top(c, std::numeric_limits<Index>::max());
  Vec3 gcentroid = Vec3::Zero();
  double gweight = 0.0;
  for(std::size_t i = 0; i < n; ++i) {
    const double a = area(i);
    centroid[comp_id[i]] += a * points[i];
    weight[comp_id[i]] += a;
    gcentroid += a * points[i];
    gweight += a;
    Index& t = top[comp_id[i]];
    if(t == std::numeric_limits<Index>::max() || points[i].z() > points[t].z()) t = Index(i);
  }
  for(std::size_t j = 0; j < c; ++j) centroid[j] = weight[j] > 0.0 ? Vec3(centroid[j] / weight[j]) : points[reps[j]];
  if(gweight > 0.0) gcentroid /= gweight;
  for(std::size_t i = 0; i < n; ++i) {
    const Index j = comp_id[i];
    const double a = area(i);
    const double f = a * normals[i].dot(points[i] - centroid[j]);
    flux[j] += f;
    abs_flux[j] += std::abs(f);
    const double fg = a * normals[i].dot(points[i] - gcentroid);
    gflux[j] += fg;
    gabs[j] += std::abs(fg);
  }
  std::size_t ambiguous = 0;
  std::vector<signed char> flip(c, 0);
  for(std::size_t j = 0; j < c; ++j) {
    if(std::abs(flux[j]) > outward_confidence * abs_flux[j] && abs_flux[j] > 0.0)
      flip[j] = flux[j] < 0.0;
    else {
      ++ambiguous;
      if(std::abs(gflux[j]) > outward_confidence * gabs[j] && gabs[j] > 0.0)
        flip[j] = gflux[j] < 0.0;
      else
        flip[j] = normals[top[j]].z() < 0.0;
    }
  }
  for(std::size_t i = 0; i < n; ++i)
    if(flip[comp_id[i]]) normals[i] = -normals[i];
  return ambiguous;
}

/// Hoppe MST orientation on local arrays; `normals` are unit, any signs. Returns the report.
///  1. minimum spanning forest under the cost 1 - |n_a . n_b| + sheet_penalty * s_ab (edge_steepness),
///     signs propagated along it (child flipped when n_parent . n_child < 0);
///  2. post-pass with the couplings c_ab = (n_a . n_b)(1 - s_ab)^2: sign relaxation (relax_signs,
///     at most relaxation_rounds Jacobi rounds), subtree flips (flip_subtrees), and when a subtree
///     flipped, relaxation again;
///  3. each component turned outward.
template <class ConcurrencyTag>
Orientation_report orient_normals_mst(const Vec3_array& points, const Kd_tree& tree, std::size_t k,
                                      Vec3_array& normals, Knn_graph* graph_out = nullptr)
{
  Knn_graph local;
  Knn_graph& g = graph_out ? *graph_out : local;
  build_knn_graph<ConcurrencyTag>(points, tree, k, g);
  const std::size_t m = g.edge_a.size();
  std::vector<std::uint32_t> key(m);
  for_each_index<ConcurrencyTag>(m, [&](std::size_t e) {
    const Index a = g.edge_a[e], b = g.edge_b[e];
    key[e] = weight_key(1.0 - std::abs(normals[a].dot(normals[b])) +
                        sheet_penalty * edge_steepness(points[a], points[b], normals[a], normals[b]));
  });
  std::vector<Index> tree_edges, component;
  spanning_forest(g, key, tree_edges, component);
  propagate_on_forest(g, tree_edges, component, normals, [&](Index, Index u, Index v) {
    return normals[u].dot(normals[v]) < 0.0;
  });
  // Post-pass: sign relaxation, subtree flips, relaxation again when a subtree flipped.
  {
    Signed_graph sg;
    build_signed_graph_from_knn<ConcurrencyTag>(
        g, [&](Index a, Index b) { return relaxation_coupling(points[a], points[b], normals[a], normals[b]); }, sg);
    std::vector<signed char> sign(g.n, 1);
    relax_signs<ConcurrencyTag>(sg, sign, relaxation_rounds);
    if(flip_subtrees(g, sg, tree_edges, component, sign, subtree_flip_passes, std::max<std::size_t>(g.k, 1)) > 0)
      relax_signs<ConcurrencyTag>(sg, sign, relaxation_rounds);
    for(std::size_t i = 0; i < g.n; ++i)
      if(sign[i] < 0) normals[i] = -normals[i];
  }
  Orientation_report rep;
  rep.number_of_ambiguous_components = orient_components_outward(points, g, component, normals);
  for(std::size_t i = 0; i < g.n; ++i) rep.number_of_components += (component[i] == Index(i));
  return rep;
}

/// Thin-feature detection of point i (PRIORITY_PROPAGATION): the heights t_j = n_i . (p_j - p_i) of
/// its k neighbours and itself (t = 0) are split in two clusters by the best 1-D two-means cut. The
/// neighbourhood straddles two facing sheets ("slab") when the within-cluster variance is at most
/// `thin_bimodality` of the total (a Gaussian height profile, i.e. noise, leaves 36%), both clusters
/// hold at least `thin_min_points` points, and their means are more than `thin_min_gap` times the
/// neighbourhood radius apart.
constexpr double thin_bimodality = 0.12;

struct Thin_cut {
  bool slab = false;
  bool self_above = false;  // is p_i in the upper cluster
  // Does p_i lie on its sheet: is it closer to the mean height of its own cluster than to the cut?
  // False for a point *between* the sheets (the rim of a closed plate), whose cluster is a coin
  // toss: chains of such points would otherwise join the two sheets by safe edges.
  bool on_sheet = false;
  double cut = 0.0;         // heights > cut are in the upper cluster
  // Is a neighbour at height t (along n_i) on the other sheet?
  bool other(double t) const { return slab && ((t > cut) != self_above); }
};

template <class ConcurrencyTag>
void detect_thin_features(const Vec3_array& points, const Knn_graph& g, const Vec3_array& normals,
                          std::vector<Thin_cut>& cuts)
{
  const std::size_t n = g.n, k = g.k;
  cuts.assign(n, Thin_cut());
  for_each_block<ConcurrencyTag>(n, normal_block_size, [&](std::size_t b, std::size_t e) {
    std::vector<double> h, prefix;
    h.reserve(k + 1);
    prefix.reserve(k + 2);
    for(std::size_t i = b; i < e; ++i) {
      h.clear();
      h.push_back(0.0);
      for(std::size_t r = 0; r < k; ++r) h.push_back(normals[i].dot(points[g.knn[i * k + r]] - points[i]));
      std::sort(h.begin(), h.end());
      const std::size_t m = h.size();
      double mean = 0.0;
      for(double t : h) mean += t;
      mean /= double(m);
      double total = 0.0;
      for(double t : h) total += (t - mean) * (t - mean);
      if(!(total > 0.0)) continue;
      prefix.assign(1, 0.0);
      for(double t : h) prefix.push_back(prefix.back() + (t - mean));
      // Two-means on sorted values: maximise the between-cluster sum of squares over the cut.
      double best = -1.0;
      std::size_t at = 0;
      for(std::size_t c = thin_min_points; c + thin_min_points <= m; ++c) {
        const double s = prefix[c];  // sum of (t - mean) over the lower c values
        const double between = s * s / double(c) + s * s / double(m - c);
        if(between > best) { best = between; at = c; }
      }
      if(best < 0.0) continue;
      const double within = total - best;
      const double lo_mean = mean + prefix[at] / double(at);
      const double hi_mean = mean - prefix[at] / double(m - at);
      const double radius = std::sqrt(g.knn_d2[i * k + k - 1]);
      if(within <= thin_bimodality * total && hi_mean - lo_mean > thin_min_gap * radius) {
        cuts[i].slab = true;
        cuts[i].cut = 0.5 * (h[at - 1] + h[at]);
        cuts[i].self_above = 0.0 > cuts[i].cut;
        cuts[i].on_sheet = std::abs(cuts[i].self_above ? hi_mean : lo_mean) < std::abs(cuts[i].cut);
      }
    }
  });
}

/// PRIORITY_PROPAGATION on local arrays (see Orientation_policy). `normals` unit, any signs; on
/// return they are re-estimated by OAPCA and oriented. Per round:
///  1. thin features are detected (detect_thin_features); an edge is *thin* when one end lies on
///     the other sheet of the other end's slab, *safe* when it is not thin and either no slab is
///     near (neither end nor any of their neighbours is a slab) or both ends are slabs that lie on
///     their sheet (Thin_cut::on_sheet: not between the sheets, as the rim of a closed plate is) and
///     see each other on their own sheet (one end's word is not enough: a tilted normal misplaces a
///     few points of the other sheet);
///  2. regions: the spanning forest of the safe edges under the priority cost
///     1 - |n_i . n_j| + sigma_i + sigma_j (sigma: surface variation; confident, flat, agreeing
///     neighbours first), signs propagated inside each region (fronts stop at thin features);
///  3. regions are oriented relative to each other by a vote over all the edges between them
///     (thin edges vote "back to back": each normal points away from the other point; the other
///     edges vote Hoppe's n_i . n_j > 0), along the maximum spanning forest of the vote magnitudes:
///     one wrong edge cannot flip a sheet;
///  4. each connected component is turned outward; one OAPCA pass re-estimates the normals;
///  5. sign relaxation (relax_signs) of the OAPCA normals over the edges that are not thin, with the
///     MST policy's couplings, and each component outward again.
template <class ConcurrencyTag>
Orientation_report orient_normals_priority(const Vec3_array& points, const Kd_tree& tree, std::size_t k,
                                           std::size_t rounds, Vec3_array& normals,
                                           Progress* progress = nullptr)
{
  Knn_graph g;
  build_knn_graph<ConcurrencyTag>(points, tree, k, g);
  const std::size_t n = g.n, m = g.edge_a.size();
  std::vector<double> variation;
  {
    Vec3_array tmp;
    pca_normals<ConcurrencyTag>(points, tree, g.k, tmp, &variation);
  }
  Orientation_report rep;
  std::vector<Thin_cut> cuts;
  std::vector<unsigned char> thin(m), safe(m), near(n);
  std::vector<std::uint32_t> key(m);
  std::vector<Index> tree_edges, region, component;
  rounds = std::max<std::size_t>(rounds, 1);
  for(std::size_t round = 0; round < rounds; ++round) {
    detect_thin_features<ConcurrencyTag>(points, g, normals, cuts);
    for_each_index<ConcurrencyTag>(n, [&](std::size_t i) {
      bool s = cuts[i].slab;
      for(std::size_t r = 0; r < g.k && !s; ++r) s = cuts[g.knn[i * g.k + r]].slab;
      near[i] = s;
    });
    for_each_index<ConcurrencyTag>(m, [&](std::size_t e) {
      const Index a = g.edge_a[e], b = g.edge_b[e];
      const Vec3 d = points[b] - points[a];
      const bool other_ab = cuts[a].other(normals[a].dot(d)), other_ba = cuts[b].other(-normals[b].dot(d));
      thin[e] = other_ab || other_ba;
      safe[e] = !thin[e] && ((!near[a] && !near[b]) || (cuts[a].slab && cuts[b].slab && cuts[a].on_sheet && cuts[b].on_sheet));
      const double cost = (1.0 - std::abs(normals[a].dot(normals[b]))) + variation[a] + variation[b];
      key[e] = safe[e] ? weight_key(cost) : std::numeric_limits<std::uint32_t>::max();
    });
    // 2. Regions: spanning forest of the safe edges only.
    {
      Knn_graph safe_graph;
      safe_graph.n = n;
      safe_graph.k = g.k;
      for(std::size_t e = 0; e < m; ++e)
        if(safe[e]) {
          safe_graph.edge_a.push_back(g.edge_a[e]);
          safe_graph.edge_b.push_back(g.edge_b[e]);
        }
      std::vector<std::uint32_t> skey;
      skey.reserve(safe_graph.edge_a.size());
      for(std::size_t e = 0; e < m; ++e)
        if(safe[e]) skey.push_back(key[e]);
      spanning_forest(safe_graph, skey, tree_edges, region);
      propagate_on_forest(safe_graph, tree_edges, region, normals,
                          [&](Index, Index u, Index v) { return normals[u].dot(normals[v]) < 0.0; });
    }
    // 3. Votes between regions over the unsafe edges.
    struct Vote { Index ra, rb; double v; };
    std::vector<Vote> votes;
    for(std::size_t e = 0; e < m; ++e) {
      if(safe[e]) continue;
      const Index a = g.edge_a[e], b = g.edge_b[e];
      Index ra = region[a], rb = region[b];
      if(ra == rb) continue;
      const double w = std::abs(normals[a].dot(normals[b])) + 1e-3;
      bool wants_flip;
      if(thin[e]) {
        const Vec3 d = points[b] - points[a];
        wants_flip = (normals[a].dot(d) < 0.0) == (normals[b].dot(d) < 0.0);
      } else {
        wants_flip = normals[a].dot(normals[b]) < 0.0;
      }
      if(ra > rb) std::swap(ra, rb);
      votes.push_back(Vote{ra, rb, wants_flip ? -w : w});
    }
    std::sort(votes.begin(), votes.end(), [](const Vote& x, const Vote& y) {
      return x.ra < y.ra || (x.ra == y.ra && x.rb < y.rb);
    });
    Knn_graph region_graph;
    region_graph.n = n;
    std::vector<double> region_vote;
    for(std::size_t t = 0; t < votes.size();) {
      std::size_t u = t;
      double sum = 0.0;
      while(u < votes.size() && votes[u].ra == votes[t].ra && votes[u].rb == votes[t].rb) sum += votes[u++].v;
      region_graph.edge_a.push_back(votes[t].ra);
      region_graph.edge_b.push_back(votes[t].rb);
      region_vote.push_back(sum);
      t = u;
    }
    {
      std::vector<std::uint32_t> rkey(region_vote.size());
      for(std::size_t e = 0; e < region_vote.size(); ++e) rkey[e] = weight_key(1.0 / (1.0 + std::abs(region_vote[e])));
      std::vector<Index> rtree, rcomp;
      spanning_forest(region_graph, rkey, rtree, rcomp);
      // Region flips, propagated over the region forest. Its nodes are point ids: only the region
      // representatives carry edges, the other points are isolated roots.
      Vec3_array sign(n, Vec3(1.0, 0.0, 0.0));
      propagate_on_forest(region_graph, rtree, rcomp, sign,
                          [&](Index id, Index u, Index v) {
                            const double want = region_vote[id] < 0.0 ? -sign[u].x() : sign[u].x();
                            return want * sign[v].x() < 0.0;
                          });
      for(std::size_t i = 0; i < n; ++i)
        if(sign[region[i]].x() < 0.0) normals[i] = -normals[i];
    }
    // 4. Components of the whole graph, outward; then OAPCA.
    {
      std::vector<std::uint32_t> all(m, 0);
      spanning_forest(g, all, tree_edges, component);
    }
    rep.number_of_ambiguous_components = orient_components_outward(points, g, component, normals);
    orientation_aware_pca_normals<ConcurrencyTag>(points, tree, g.k, normals);
    // Post-pass on the OAPCA normals: sign relaxation over the edges that are not thin (a thin edge
    // joins facing sheets, whose relative sign Hoppe's rule gets wrong), then outward again.
    {
      std::vector<float> coupling(m);
      for_each_index<ConcurrencyTag>(m, [&](std::size_t e) {
        const Index a = g.edge_a[e], b = g.edge_b[e];
        coupling[e] = thin[e] ? 0.0f : relaxation_coupling(points[a], points[b], normals[a], normals[b]);
      });
      Signed_graph sg;
      build_signed_graph(g, coupling, sg);
      std::vector<signed char> sign(n, 1);
      relax_signs<ConcurrencyTag>(sg, sign, relaxation_rounds);
      for(std::size_t i = 0; i < n; ++i)
        if(sign[i] < 0) normals[i] = -normals[i];
      rep.number_of_ambiguous_components = orient_components_outward(points, g, component, normals);
    }
    if(progress && !progress->report(double(round + 1) / double(rounds + 1))) {
      rep.completed = false;
      return rep;
    }
  }
  rep.number_of_components = 0;
  for(std::size_t i = 0; i < g.n; ++i) rep.number_of_components += (component[i] == Index(i));
  rep.number_of_thin_feature_edges = std::size_t(std::count(thin.begin(), thin.end(), 1));
  return rep;
}

} // namespace internal

/// \ingroup PkgIconNormals
/// \brief Orients the normals of `points` consistently, outward on closed surfaces
/// (ALGORITHMS.md section 7; Hoppe et al. 1992, [HLZ*09]).
///
/// The normals read through `normal_map` (unoriented, e.g. from `estimate_pca_normals()`) are
/// re-signed so that neighbours agree. The neighbour graph is the *symmetrised* graph of the k
/// nearest neighbours ({i, j} is an edge when either is among the other's k nearest), so the
/// result does not depend on the order of the points (CGAL's `mst_orient_normals` keeps an edge
/// only when j is in kNN(i) and j > i). Every connected component of the graph is oriented on its
/// own and turned outward: by the divergence theorem, outward normals of a closed surface satisfy
/// sum_i a_i n_i . (p_i - c) = 3 V > 0 (a_i: area of sample i); a component for which this sum is
/// not decisive (an open sheet) is turned away from the centroid of the whole cloud, and failing
/// that so that its highest point's normal points up. The points are never reordered.
///
/// Policies (option `orientation_policy`):
/// - `Orientation_policy::MINIMUM_SPANNING_TREE` (default): minimum spanning forest (Kruskal) under
///   the cost 1 - |n_i . n_j| + s_ij, s_ij = min(|n_i . u|, |n_j . u|) for the edge direction u (edges
///   that jump between facing sheets cost more); a child is flipped when n_parent . n_child < 0. Then
///   a sign post-pass: point i flips when sum_j c_ij s_i s_j < 0, c_ij = (n_i . n_j)(1 - s_ij)^2
///   (Jacobi rounds), and a whole subtree of the spanning tree flips when the graph edges leaving it
///   disagree with it (in sum). Only signs change.
///   Default because it is as reliable as the alternative on closed, noisy shapes, several times
///   faster, and does not change normal directions (doc/Iterative_consolidation/normals.md).
/// - `Orientation_policy::PRIORITY_PROPAGATION`: priority-driven propagation in the spirit of
///   [HLZ*09] (internal::orient_normals_priority): thin features are detected from a two-means split
///   of each neighbourhood's height profile; fronts propagate by priority (cost
///   1 - |n_i . n_j| + sigma_i + sigma_j, sigma the surface variation) inside regions and stop at thin
///   features; regions are then oriented relative to each other by a vote over all the edges between
///   them (across a thin feature: "normals point away from each other"); each round ends with one
///   orientation-aware PCA pass, which changes normal directions too, and the same sign relaxation
///   as the MST policy (over the edges that are not thin); `number_of_iterations` rounds.
///   Keeps the two sheets of a slab outward on both sides and orients thin parts (legs, antlers) that
///   defeat the MST, and a closed plate up to about half the neighbourhood radius thick; slower, and
///   unreliable on a closed plate 0.75-1 radius thick (normals.md, "Which policy is the default").
///
/// \tparam ConcurrencyTag `CGAL::Sequential_tag`, `CGAL::Parallel_tag` or
///   `CGAL::Parallel_if_available_tag`; the result is bit-identical for all of them.
/// \param points the points, with normals (read and written through `normal_map`).
/// \param k number of neighbours of the graph (>= 2; CGAL's `mst_orient_normals` parameter).
/// \param np named parameters:
///   - `point_map`: point of an element; default: `CGAL::Identity_property_map` (as CGAL).
///   - `normal_map`: normal of an element; required (default only for ranges that carry one, as
///     `CGAL::Point_set_3`).
///   - `geom_traits`: kernel; default: deduced from the point type.
///   - `orientation_policy`: an `ICon::Orientation_policy`; default `MINIMUM_SPANNING_TREE`.
///   - `number_of_iterations`: rounds (propagation + OAPCA) of PRIORITY_PROPAGATION; default 1 (later
///     rounds re-propagate from the OAPCA normals; on a closed thin plate they can reconnect the two
///     faces through the rim); ignored by the MST policy.
///   - `flip_orientation`: `bool`, negate every normal at the end (the user's inside/outside
///     choice); default `false`.
///   - `callback`: `std::function<bool(double)>`, progress in [0, 1], false cancels; on cancel the
///     normals are left unchanged. Default: none.
/// \returns an `Orientation_report` (components, ambiguous components, thin-feature edges).
/// \throws ICon::Invalid_input before anything is modified when: the range is empty or has fewer than
///   k + 1 points, k < 2, a point or normal is not finite, a normal is zero, fewer than 3 distinct
///   points, or the points are collinear.
template <typename ConcurrencyTag = CGAL::Parallel_if_available_tag, typename PointRange,
          typename NamedParameters = parameters::Default_named_parameters>
Orientation_report orient_normals(PointRange& points, unsigned int k,
                                  const NamedParameters& np = parameters::default_values())
{
  using parameters::choose_parameter;
  using parameters::get_parameter;
  constexpr const char* fn = "orient_normals";
  using Access = internal::Point_range_access<PointRange, NamedParameters>;
  static_assert(Access::has_normal_map(), "orient_normals needs a normal_map");
  Access access(points, np);
  const Orientation_policy policy = choose_parameter(
      get_parameter(np, internal_np::orientation_policy), Orientation_policy::MINIMUM_SPANNING_TREE);
  const std::size_t rounds = choose_parameter(get_parameter(np, CGAL::internal_np::number_of_iterations), 1u);
  const bool flip = choose_parameter(get_parameter(np, internal_np::flip_orientation), false);
  internal::Progress progress(np);

  internal::require(k >= 2, fn, "k must be at least 2");
  internal::Vec3_array pts, normals;
  access.read_points(pts);
  access.read_normals(normals);
  internal::check_points(fn, pts, internal::Input_requirements{std::size_t(k) + 1, 1, true, true});
  internal::check_finite(fn, normals, "normal");
  const internal::Vec3_array original = normals;
  for(std::size_t i = 0; i < normals.size(); ++i) {
    const double len = normals[i].norm();
    internal::require(len > 0.0, fn, "normal " + std::to_string(i) + " is zero");
    normals[i] /= len;
  }
  internal::to_local(internal::make_local_frame(pts), pts);
  if(!progress.report(0.0)) return Orientation_report{0, 0, 0, false};

  const internal::Spatial_permutation perm(pts, ConcurrencyTag());
  const internal::Vec3_array sorted = perm.gather(pts);
  internal::Vec3_array sorted_normals = perm.gather(normals);
  internal::Kd_tree tree;
  tree.build<ConcurrencyTag>(sorted.data(), sorted.size());
  Orientation_report rep;
  if(policy == Orientation_policy::PRIORITY_PROPAGATION) {
    internal::Progress sub(progress, 0.0, 0.95);
    rep = internal::orient_normals_priority<ConcurrencyTag>(sorted, tree, k, rounds, sorted_normals, &sub);
    if(!rep.completed) return rep;
  } else {
    rep = internal::orient_normals_mst<ConcurrencyTag>(sorted, tree, k, sorted_normals);
  }
  normals = perm.scatter(sorted_normals);
  if(policy == Orientation_policy::MINIMUM_SPANNING_TREE)  // only signs change: keep the user's vectors
    for(std::size_t i = 0; i < normals.size(); ++i)
      normals[i] = normals[i].dot(original[i]) < 0.0 ? internal::Vec3(-original[i]) : original[i];
  if(flip)
    for(internal::Vec3& v : normals) v = -v;
  if(!progress.report(1.0)) {
    rep.completed = false;
    return rep;
  }
  access.write_normals(normals);
  return rep;
}

} // namespace ICon

#endif // ICON_ORIENT_NORMALS_H
