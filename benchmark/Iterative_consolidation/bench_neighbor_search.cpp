// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// internal/neighbor_search.h against CGAL's Kd_tree on the same data, in one process:
//  - ball queries: Uniform_grid::for_each_in_ball vs Kd_tree::search with a Fuzzy_sphere (eps = 0),
//  - kNN (k = 20):  Kd_tree::knn vs Orthogonal_k_neighbor_search,
// on a noisy unit sphere (random order, as an unorganized scan) of 50k / 200k / 1M points, one query
// per data point (at most 250k: an even stride beyond that), radius chosen for about 40 neighbours
// per ball. Build and query are timed separately; 1 thread is a plain loop, 2 threads is
// tbb::parallel_for in a 2-thread arena for both sides. Each figure is the median of 5 runs, CGAL and
// ours alternated run by run (the machine may be shared). Also timed: both sides with the queries
// in a spatial order (our grid's cell order). Usage: bench_neighbor_search [k=K] [n ...] (k: 20 by
// default).
#include <Iterative_consolidation/huge_page_arrays.h>
#include <Iterative_consolidation/internal/neighbor_search.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Fuzzy_sphere.h>
#include <CGAL/Kd_tree.h>
#include <CGAL/Orthogonal_k_neighbor_search.h>
#include <CGAL/Search_traits_3.h>

#include <boost/iterator/function_output_iterator.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <time.h>
#include <vector>

namespace {

using ICon::internal::Index;
using ICon::internal::Kd_tree;
using ICon::internal::Knn_buffer;
using ICon::internal::Uniform_grid;
using ICon::internal::Vec3;
using ICon::internal::Vec3_array;

using K = CGAL::Epick;
using Point = K::Point_3;
using Traits = CGAL::Search_traits_3<K>;
using Cgal_knn = CGAL::Orthogonal_k_neighbor_search<Traits>;
using Cgal_tree = Cgal_knn::Tree;
using Cgal_sphere = CGAL::Fuzzy_sphere<Traits>;

constexpr int runs = 5;

// Counts what CGAL reports (an assignable functor: CGAL copies and assigns its output iterator).
struct Counter {
  std::size_t* count;
  void operator()(const Point&) const { ++*count; }
};
std::size_t k_nn = 20;  // the kNN rows' k (argument k=N)
constexpr double target_neighbours = 40.0;
std::string knn_label(const char* what) {
  return "kNN k=" + std::to_string(k_nn) + what;
}
constexpr std::size_t max_queries = 250000;

struct Clock_pair {
  double wall, cpu;
};

// Wall-clock and this thread's CPU time. On a shared machine the CPU time of a 1-thread run is the
// steadier measure (it excludes time the thread spent descheduled).
inline double thread_cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

template <class F>
Clock_pair seconds(F&& f) {
  const double c0 = thread_cpu_seconds();
  const auto start = std::chrono::steady_clock::now();
  f();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return {wall, thread_cpu_seconds() - c0};
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Timing {
  double cgal, ours, ratio;  // medians of the CGAL wall times, our wall times, per-run ratios
  double cpu_ratio;          // median of the per-run ratios of thread CPU times (1 thread only)
};

// The machine is shared: CGAL and ours run alternately, run by run, so that both see the same load;
// the ratio is the median of the per-run ratios.
template <class Fc, class Fo>
Timing compare(Fc&& cgal, Fo&& ours) {
  std::vector<double> tc, to, ratio, cpu_ratio;
  for (int r = 0; r < runs; ++r) {
    const Clock_pair c = seconds(cgal);
    const Clock_pair o = seconds(ours);
    tc.push_back(c.wall);
    to.push_back(o.wall);
    ratio.push_back(c.wall / o.wall);
    cpu_ratio.push_back(c.cpu / o.cpu);
  }
  return {median(tc), median(to), median(ratio), median(cpu_ratio)};
}

// Uniform on the unit sphere, radial Gaussian noise of 0.2% of the radius.
Vec3_array noisy_sphere(std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Vec3_array p(n);
  for (auto& x : p) {
    const Vec3 v(g(rng), g(rng), g(rng));
    x = (1.0 + 0.002 * g(rng)) * v.normalized();
  }
  return p;
}

// Runs body(begin, end) over [0, n) on 1 thread (plain call) or on `threads` threads.
template <class Body>
void run_range(std::size_t n, int threads, Body&& body) {
  if (threads == 1) {
    body(std::size_t(0), n);
    return;
  }
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n),
                      [&](const tbb::blocked_range<std::size_t>& r) { body(r.begin(), r.end()); });
  });
}

void row(const char* what, std::size_t n, int threads, const Timing& t) {
  if (threads == 1)
    std::printf("| %-26s | %8zu | %7d | %10.1f | %10.1f | %6.2f | %6.2f |\n", what, n, threads, t.cgal * 1e3,
                t.ours * 1e3, t.ratio, t.cpu_ratio);
  else
    std::printf("| %-26s | %8zu | %7d | %10.1f | %10.1f | %6.2f | %6s |\n", what, n, threads, t.cgal * 1e3,
                t.ours * 1e3, t.ratio, "-");
  std::fflush(stdout);
}

void bench(std::size_t n) {
  const Vec3_array pts = noisy_sphere(n, 12345);
  // Neighbours in a ball of radius r on a unit sphere ~ n * r^2 / 4.
  const double r = 2.0 * std::sqrt(target_neighbours / double(n));
  std::vector<Point> cgal_pts;
  cgal_pts.reserve(n);
  for (const Vec3& p : pts) cgal_pts.emplace_back(p.x(), p.y(), p.z());
  // Query points: every data point, or an even stride of them beyond max_queries (keeps the run short).
  const std::size_t stride = (n + max_queries - 1) / max_queries;
  std::vector<Index> queries;
  for (std::size_t i = 0; i < n; i += stride) queries.push_back(Index(i));
  const std::size_t nq = queries.size();

  // ----------------------------------------------------------------------------------- builds
  Uniform_grid grid;
  Kd_tree tree;
  const auto cgal_build = [&] {
    Cgal_tree t(cgal_pts.begin(), cgal_pts.end());
    t.build();
  };
  // Fresh objects each run, as CGAL's tree is; then our rebuild into warm buffers (moving particles).
  row("build: grid vs Kd_tree", n, 1, compare(cgal_build, [&] { Uniform_grid g(pts.data(), n, r); }));
  row("build: kd vs Kd_tree", n, 1, compare(cgal_build, [&] { Kd_tree t(pts.data(), n); }));
  grid.build(pts.data(), n, r);
  tree.build(pts.data(), n);
  row("rebuild (warm): grid", n, 1, compare(cgal_build, [&] { grid.build(pts.data(), n, r); }));
  row("rebuild (warm): kd", n, 1, compare(cgal_build, [&] { tree.build(pts.data(), n); }));
  Cgal_tree ctree(cgal_pts.begin(), cgal_pts.end());
  ctree.build();  // before any concurrent query

  // ------------------------------------------------------------------------------ ball queries
  std::vector<std::size_t> count_ours(nq), count_cgal(nq);
  std::size_t ball_gather_diff = 0;
  for (int threads : {1, 2}) {
    const auto ours = [&] {
      run_range(nq, threads, [&](std::size_t b, std::size_t e) {
        for (std::size_t j = b; j < e; ++j) {
          std::size_t c = 0;
          grid.for_each_in_ball(pts[queries[j]], r, [&](Index, double) { ++c; });
          count_ours[j] = c;
        }
      });
    };
    const auto cgal = [&] {
      run_range(nq, threads, [&](std::size_t b, std::size_t e) {
        for (std::size_t j = b; j < e; ++j) {
          std::size_t c = 0;
          // Counting output iterator: cheaper than the usual back_inserter, so this favours CGAL.
          ctree.search(boost::make_function_output_iterator(Counter{&c}), Cgal_sphere(cgal_pts[queries[j]], r, 0.0));
          count_cgal[j] = c;
        }
      });
    };
    row("ball r (grid)", n, threads, compare(cgal, ours));
    // The buffered form the WLOP sums use: indices and squared distances of the ball into a
    // caller-owned buffer (branch-free, vectorised distance pass).
    std::vector<std::size_t> count_gather(nq);
    const auto gather = [&] {
      run_range(nq, threads, [&](std::size_t b, std::size_t e) {
        ICon::internal::Ball_buffer buf;
        for (std::size_t j = b; j < e; ++j) {
          grid.gather_in_ball(pts[queries[j]], r, Uniform_grid::no_index, 0.0, buf);
          count_gather[j] = buf.size();
        }
      });
    };
    row("ball r (gather_in_ball)", n, threads, compare(cgal, gather));
    for (std::size_t j = 0; j < nq; ++j) ball_gather_diff += count_gather[j] != count_cgal[j];
  }
  std::size_t sum_ours = 0, ball_diff = 0;
  for (std::size_t j = 0; j < nq; ++j) {
    sum_ours += count_ours[j];
    ball_diff += count_ours[j] != count_cgal[j];
  }

  // ------------------------------------------------------------------------------------- kNN
  std::vector<double> d_ours(nq), d_cgal(nq);
  for (int threads : {1, 2}) {
    const auto ours = [&] {
      run_range(nq, threads, [&](std::size_t b, std::size_t e) {
        Knn_buffer buf;
        for (std::size_t j = b; j < e; ++j) {
          tree.knn(pts[queries[j]], k_nn, buf);
          d_ours[j] = buf[buf.size() - 1].squared_distance;
        }
      });
    };
    const auto cgal = [&] {
      run_range(nq, threads, [&](std::size_t b, std::size_t e) {
        for (std::size_t j = b; j < e; ++j) {
          Cgal_knn search(ctree, cgal_pts[queries[j]], unsigned(k_nn));
          double worst = 0.0;
          for (auto it = search.begin(); it != search.end(); ++it) worst = std::max(worst, it->second);
          d_cgal[j] = worst;
        }
      });
    };
    row(knn_label(" (kd-tree)").c_str(), n, threads, compare(cgal, ours));
  }
  // Spatially ordered queries (what an operator can do with indices_in_cell_order()): the same
  // order for both sides, 1 thread.
  {
    std::vector<Index> sorted;
    for (Index i : grid.indices_in_cell_order())
      if (i % stride == 0) sorted.push_back(i);
    std::size_t sink_ours = 0, sink_cgal = 0;
    row("ball r, queries sorted", n, 1,
        compare(
            [&] {
              for (Index i : sorted) {
                std::size_t c = 0;
                ctree.search(boost::make_function_output_iterator(Counter{&c}), Cgal_sphere(cgal_pts[i], r, 0.0));
                sink_cgal += c;
              }
            },
            [&] {
              for (Index i : sorted) {
                std::size_t c = 0;  // a local counter, as in the unsorted loop (kept in a register)
                grid.for_each_in_ball(pts[i], r, [&](Index, double) { ++c; });
                sink_ours += c;
              }
            }));
    // kNN over the sorted queries: plain queries, then a Knn_chain (each query bounded by the last).
    auto sorted_knn_row = [&](const char* what, auto&& ours_query) {
      double s_ours = 0.0, s_cgal = 0.0;
      row(what, n, 1,
          compare(
              [&] {
                for (Index i : sorted) {
                  Cgal_knn search(ctree, cgal_pts[i], unsigned(k_nn));
                  for (auto it = search.begin(); it != search.end(); ++it) s_cgal += it->second;
                }
              },
              [&] {
                Knn_buffer buf;
                for (Index i : sorted) {
                  ours_query(pts[i], buf);
                  for (const auto& nb : buf) s_ours += nb.squared_distance;
                }
              }));
      if (std::abs(s_ours - s_cgal) > 1e-9 * s_cgal) std::printf("    WARNING: %s: kNN sums differ\n", what);
    };
    sorted_knn_row(knn_label(", queries sorted").c_str(),
                   [&](const Vec3& q, Knn_buffer& buf) { tree.knn(q, k_nn, buf); });
    ICon::internal::Knn_chain chain;
    sorted_knn_row(knn_label(", sorted, Knn_chain").c_str(),
                   [&](const Vec3& q, Knn_buffer& buf) { chain.knn(tree, q, k_nn, buf); });
    if (sink_ours != sink_cgal) std::printf("    WARNING: sorted ball counts differ\n");
  }
  std::size_t knn_diff = 0;
  for (std::size_t j = 0; j < nq; ++j) knn_diff += d_ours[j] != d_cgal[j];
  std::printf(
      "    n=%zu: %zu queries, %.1f neighbours per ball on average; ball counts differ from "
      "CGAL on %zu queries (gather_in_ball: %zu), k-th distance on %zu; grid %s with %zu cells\n",
      n, nq, double(sum_ours) / double(nq), ball_diff, ball_gather_diff, knn_diff,
      grid.is_hashed() ? "hashed" : "dense", grid.cell_count());
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  ICon::set_huge_page_arrays(true);  // opt-in (index.md, "Memory"): the figures were measured with it
  std::vector<std::size_t> sizes;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg.rfind("k=", 0) == 0)
      k_nn = std::max<std::size_t>(1, std::size_t(std::atoll(arg.c_str() + 2)));
    else
      sizes.push_back(std::size_t(std::atoll(arg.c_str())));
  }
  if (sizes.empty()) sizes = {50000, 200000, 1000000};
  std::printf(
      "Neighbour search, noisy unit sphere, one query per point, ~%.0f neighbours per ball, "
      "k = %zu,\nat most %zu queries (even stride over the points), CGAL and ours alternated run by "
      "run, medians of %d runs\n(wall times in ms; ratio = median of per-run CGAL / ours wall times; CPU r. = "
      "the same with thread CPU times, 1 thread only)\n\n",
      target_neighbours, k_nn, max_queries, runs);
  std::printf("| %-26s | %8s | %7s | %10s | %10s | %6s | %6s |\n", "operation", "n", "threads", "CGAL ms", "ours ms",
              "ratio", "CPU r.");
  std::printf("|%s|%s|%s|%s|%s|%s|%s|\n", std::string(28, '-').c_str(), std::string(10, '-').c_str(),
              std::string(9, '-').c_str(), std::string(12, '-').c_str(), std::string(12, '-').c_str(),
              std::string(8, '-').c_str(), std::string(8, '-').c_str());
  for (std::size_t n : sizes) bench(n);
  return 0;
}
